#!/usr/bin/env python3
"""The scripts of tools/ and benchmark/ that moved into agri-uav are links to this file: it says which command
replaced the one run (agri_uav.cli.MOVED) and runs that with the arguments, for one release."""
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))  # the checkout, where agri_uav lives
from agri_uav.cli import run_moved  # noqa: E402

sys.exit(run_moved(__file__))
