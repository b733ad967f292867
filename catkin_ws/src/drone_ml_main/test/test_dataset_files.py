"""The segmentation data set's writer (segmentation.dataset_files), which needs no simulator: the split layout the
training loader reads, the split's manifest, the summary, and the staged replacement of a data set."""
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from drone_ml_main.segmentation import dataset_files as files
from drone_ml_main.segmentation.manifest import MANIFEST_NAME, read_manifest
from drone_ml_main.segmentation.train import SegmentationDataset


def _frame(value: int):
    bgr = np.full((168, 112, 3), value, np.uint8)
    mask = np.zeros((168, 112), np.uint8)
    mask[10:30, 20:40] = 255
    return bgr, mask


def test_a_split_is_written_in_the_training_layout(tmp_path: Path) -> None:
    writer = files.SplitWriter(tmp_path / "train")
    writer.add_scene({"scene_seed": 41, "scenario": "scattered"})
    for n in range(3):
        writer.add_frame(n, *_frame(10 * n), {"scene_seed": 41, "kind": "empty" if n else "scene",
                                              "visible_targets": n, "accepted": n != 2})
    part = writer.manifest(3)
    assert part["count"] == 3 and part["scene_seeds"] == [41] and len(part["frames"]) == 3
    assert list(part["frames"][1]) == ["index", "image", "mask", "scene_seed", "kind", "visible_targets", "accepted"]
    assert part["frames"][2]["image"] == "images/image2.png" and part["frames"][2]["mask"] == "masks/mask2.png"
    assert cv2.imread(str(tmp_path / "train" / "images" / "image2.png"))[0, 0].tolist() == [20, 20, 20]
    loaded = SegmentationDataset(str(tmp_path / "train"))
    assert loaded.num_samples == 3
    summary = files.split_summary(part["frames"])
    assert summary == {"kinds": {"empty": 2, "scene": 1}, "frames_without_target": 1,
                       "visible_targets_histogram": {"0": 1, "1": 1, "2": 1}, "rejected_draws_kept": 1}


def test_publish_replaces_only_the_data_set(tmp_path: Path) -> None:
    out, staging = tmp_path / "out", tmp_path / "staging"
    (out / "val").mkdir(parents=True)
    (out / "val" / "old.png").write_bytes(b"old")
    (out / "notes.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="not empty"):
        files.check_out_dir(out, force=False)
    files.check_out_dir(out, force=True)
    files.SplitWriter(staging / "train").add_frame(0, *_frame(1), {})
    files.publish(staging, out, {"format": "x", "splits": {"train": {}}}, force=True)
    assert not (out / "val").exists() and (out / "notes.txt").read_text() == "mine"
    assert (out / "train" / "images" / "image0.png").is_file() and not (staging / "train").exists()
    assert read_manifest(out) == {"format": "x", "splits": {"train": {}}}
    assert json.loads((out / MANIFEST_NAME).read_text())["format"] == "x"
    (tmp_path / "a_file").write_text("")
    with pytest.raises(FileExistsError, match="not a folder"):
        files.check_out_dir(tmp_path / "a_file", force=True)
