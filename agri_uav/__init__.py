"""agri-uav: the workspace's command-line tool (``agri-uav SUBCOMMAND``, see :mod:`agri_uav.cli`).

The runners of missions, golden missions, benchmarks, ablations and the RL runs on the simulator, as one importable
package, installed into the venv by ``make setup`` (an editable install: the files stay in this checkout, where
they find catkin_ws/, config and runs/). Import-light: ``tools/setup.sh`` runs :mod:`agri_uav.interface_packages`
with Debian's Python before the venv or the catkin workspace exist.
"""
from pathlib import Path

ROOT: Path = Path(__file__).resolve().parents[1]  # the checkout: catkin_ws/, tests/goldens, runs/
