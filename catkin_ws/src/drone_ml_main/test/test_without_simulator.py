"""The thesis package runs without the simulator: every runtime module imports with uav_sim_bridge and pybullet
hidden, as on the thesis's own stack (Gazebo + PX4 SITL + mavros) or a real drone. Only the simulator-labelled
data set generator (its planner and renderer, segmentation.sim_dataset, and the run that drives them) and the
segmentation evaluation that renders missing test scenes need the simulator; training, the data set's writer
(segmentation.dataset_files) and the data-set / weights manifests (segmentation.manifest) do not."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import drone_ml_main


NEEDS_SIMULATOR = {"drone_ml_main.segmentation.dataset", "drone_ml_main.segmentation.sim_dataset",
                   "drone_ml_main.segmentation.evaluate"}

# Prelude of every probe: importing uav_sim_bridge or pybullet (or anything under them) raises, as without them.
HIDE_SIMULATOR = r"""
import importlib, importlib.abc, sys

class Hidden(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("uav_sim_bridge", "pybullet"):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden: the simulator is not installed)")
        return None

sys.meta_path.insert(0, Hidden())
"""

PROBE = HIDE_SIMULATOR + r"""
import json, pkgutil
import drone_ml_main
failed = {}
for info in pkgutil.walk_packages(drone_ml_main.__path__, "drone_ml_main."):
    try:
        importlib.import_module(info.name)
    except Exception as exc:
        failed[info.name] = f"{type(exc).__name__}: {exc}"
print(json.dumps(failed))
"""


def _run_without_the_simulator(script: str, *args: str) -> dict:
    """The JSON object ``script`` prints last, run in a fresh interpreter with the simulator hidden."""
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=300, env=env,
                         cwd=str(Path(drone_ml_main.__file__).resolve().parents[2]))
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _import_everything_without_the_simulator() -> dict:
    return _run_without_the_simulator(PROBE)


def test_runtime_modules_import_without_uav_sim_bridge_or_pybullet() -> None:
    failed = _import_everything_without_the_simulator()
    unexpected = {name: why for name, why in failed.items() if name not in NEEDS_SIMULATOR}
    assert not unexpected, f"modules that need the simulator but should not: {unexpected}"
    # the probe really hides the simulator: the data set generator, which renders scenes, cannot import
    assert set(failed) == NEEDS_SIMULATOR, f"expected exactly {NEEDS_SIMULATOR} to need it, got {sorted(failed)}"
    assert all("hidden" in why for why in failed.values()), failed


# Writes a data set with the generator's own writer (segmentation.dataset_files) into argv[1] and trains one epoch of a
# small U-Net on it (manifest.json included): the weights manifest is written after the weights, so a simulator import
# there would crash once training is done.
TRAIN_PROBE = HIDE_SIMULATOR + r"""
import json
from pathlib import Path
import numpy as np, torch
from drone_ml_main.segmentation import dataset_files, manifest, train

torch.set_num_threads(1)
root = Path(sys.argv[1])
rng = np.random.default_rng(0)
for split, count in (("train", 4), ("val", 2)):
    writer = dataset_files.SplitWriter(root / split)
    for n in range(count):
        mask = np.zeros((168, 112), np.uint8)
        mask[40:80, 30:70] = 255
        writer.add_frame(n, rng.integers(0, 256, (168, 112, 3), np.uint8), mask, {"kind": "cluster"})
looks = [a for a in manifest.APPEARANCE_NAMES if a != manifest.LEFT_OUT_APPEARANCE]
(root / manifest.MANIFEST_NAME).write_text(json.dumps({
    "format": manifest.MANIFEST_FORMAT, "seed": 7, "appearances": looks,
    "splits": {"train": {"scene_seeds": [11, 12]}, "val": {"scene_seeds": [21]}}}))
weights = root / "w.pt"
train.train(root, weights, epochs=1, batch_size=2, base_channels=8, augment=False, progress=False)
print(json.dumps({"weights_saved": weights.is_file(), "looks": looks,
                  "written": manifest.read_weights_manifest(weights),
                  "path": manifest.weights_manifest_path(weights).name,
                  "no_manifest": manifest.read_weights_manifest(root / "none.pt"),
                  "data": manifest.read_manifest(root),
                  "records": writer.frames,
                  "loaded": sorted(m for m in sys.modules if m.split(".")[0] in ("uav_sim_bridge", "pybullet"))}))
"""


def test_training_writes_the_weights_manifest_without_the_simulator(tmp_path: Path) -> None:
    got = _run_without_the_simulator(TRAIN_PROBE, str(tmp_path / "data"))
    assert got["loaded"] == [], got["loaded"]
    assert got["weights_saved"]
    assert got["path"] == "w_manifest.json"
    assert got["no_manifest"] is None
    assert got["data"]["seed"] == 7 and got["data"]["appearances"] == got["looks"]
    # the writer's records name the files the training loader read
    assert got["records"] == [{"index": n, "image": f"images/image{n}.png", "mask": f"masks/mask{n}.png",
                               "kind": "cluster"} for n in range(2)]
    written = got["written"]
    assert written is not None, "training wrote no weights manifest"
    assert written["weights"] == "w.pt" and written["dataset_seed"] == 7
    assert written["appearances"] == got["looks"]
    assert written["unseen_appearances"] == ["camera"] and written["left_out_appearance"] == "camera"
    assert written["scene_seeds"] == {"train": [11, 12], "val": [21]}


def test_manifest_presets_are_the_simulators() -> None:
    # the manifest module names the presets without importing the simulator: the two lists must not drift apart
    from drone_ml_main.segmentation import dataset, manifest, sim_dataset
    from uav_sim_bridge.world.appearance import APPEARANCES

    assert manifest.APPEARANCE_NAMES == tuple(APPEARANCES)
    assert manifest.LEFT_OUT_APPEARANCE in APPEARANCES
    assert sim_dataset.TRAINING_APPEARANCES == tuple(a for a in APPEARANCES if a != manifest.LEFT_OUT_APPEARANCE)
    assert dataset.TRAINING_APPEARANCES == sim_dataset.TRAINING_APPEARANCES
    # the old import path still works and is the same function
    assert dataset.read_weights_manifest is manifest.read_weights_manifest
    assert dataset.weights_manifest is manifest.weights_manifest and dataset.MANIFEST_NAME == manifest.MANIFEST_NAME
