#!/usr/bin/env python3
"""Thesis 3.2.2-3.2.3: train the segmentation U-Net (logic: drone_ml_main.segmentation.train; see --help)."""
import importlib.util
import pathlib
import sys


if importlib.util.find_spec("drone_ml_main") is None:  # run by path without a sourced workspace
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "src"))
from drone_ml_main.segmentation.train import main  # noqa: E402


main()
