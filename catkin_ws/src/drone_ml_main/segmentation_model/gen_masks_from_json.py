#!/usr/bin/env python3
"""Thesis 3.2.1: gen_masks_from_json.py VIA_JSON IMAGES_DIR MASKS_DIR (logic: drone_ml_main.segmentation.via_masks)."""
import importlib.util
import pathlib
import sys


if importlib.util.find_spec("drone_ml_main") is None:  # run by path without a sourced workspace
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "src"))
from drone_ml_main.segmentation.via_masks import main  # noqa: E402


main()
