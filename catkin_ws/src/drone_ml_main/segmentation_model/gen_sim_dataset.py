#!/usr/bin/env python3
"""Render the simulator-labelled segmentation data set (the run: drone_ml_main.segmentation.dataset; its planner and
renderer: segmentation.sim_dataset; its writer: segmentation.dataset_files; see --help)."""
import importlib.util
import pathlib
import sys


if importlib.util.find_spec("drone_ml_main") is None:  # run by path without a sourced workspace
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "src"))
from drone_ml_main.segmentation.dataset import main  # noqa: E402


main()
