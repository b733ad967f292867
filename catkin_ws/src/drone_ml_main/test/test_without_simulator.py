"""The thesis package runs without the simulator: every runtime module imports with uav_sim_bridge and pybullet
hidden, as on the thesis's own stack (Gazebo + PX4 SITL + mavros) or a real drone. Only the simulator-labelled
data set generator and the segmentation evaluation that renders missing test scenes need the simulator."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import drone_ml_main


NEEDS_SIMULATOR = {"drone_ml_main.segmentation.dataset", "drone_ml_main.segmentation.evaluate"}

PROBE = r"""
import importlib, importlib.abc, json, pkgutil, sys

class Hidden(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("uav_sim_bridge", "pybullet"):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden: the simulator is not installed)")
        return None

sys.meta_path.insert(0, Hidden())
import drone_ml_main
failed = {}
for info in pkgutil.walk_packages(drone_ml_main.__path__, "drone_ml_main."):
    try:
        importlib.import_module(info.name)
    except Exception as exc:
        failed[info.name] = f"{type(exc).__name__}: {exc}"
print(json.dumps(failed))
"""


def _import_everything_without_the_simulator() -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=300, env=env,
                         cwd=str(Path(drone_ml_main.__file__).resolve().parents[2]))
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_runtime_modules_import_without_uav_sim_bridge_or_pybullet() -> None:
    failed = _import_everything_without_the_simulator()
    unexpected = {name: why for name, why in failed.items() if name not in NEEDS_SIMULATOR}
    assert not unexpected, f"modules that need the simulator but should not: {unexpected}"
    # the probe really hides the simulator: the data set generator, which renders scenes, cannot import
    assert set(failed) == NEEDS_SIMULATOR, f"expected exactly {NEEDS_SIMULATOR} to need it, got {sorted(failed)}"
    assert all("hidden" in why for why in failed.values()), failed
