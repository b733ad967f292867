"""Simulator-labelled segmentation data set (segmentation.dataset): determinism, exact masks, splits, CLI."""
from pathlib import Path
from typing import Dict

import cv2
import numpy as np
import pytest

from drone_ml_main.segmentation.dataset import (DEFAULT_COUNTS, KIND_SHARES, MANIFEST_NAME, SPLIT_SEED_BASE, SPLITS,
                                                generate_dataset, kind_schedule, main, read_manifest, scene_seed)
from drone_ml_main.segmentation.train import SegmentationDataset
from uav_common import frames
from uav_sim_bridge.cameras import FRONTAL, target_mask
from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator
from uav_sim_bridge.world import WorldConfig


# 4 + 1 + 1 frames, 3 frames per scene: two training scenes and one scene per other split (about 4 s per run).
COUNTS: Dict[str, int] = {"train": 4, "val": 1, "test": 1}
FRAMES_PER_SCENE = 3


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Texture cache shared by the runs of this file: a scene's textures are generated once (about 1 s each)."""
    return tmp_path_factory.mktemp("textures")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory, cache: Path) -> Path:
    out = tmp_path_factory.mktemp("seg_dataset") / "run_a"
    generate_dataset(out, seed=3, counts=COUNTS, frames_per_scene=FRAMES_PER_SCENE, progress=False, cache_dir=cache)
    return out


def _files(root: Path) -> Dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_layout_matches_the_training_loader(tiny: Path) -> None:
    for split, count in COUNTS.items():
        assert sorted(p.name for p in (tiny / split / "images").iterdir()) == sorted(
            f"image{n}.png" for n in range(count))
        assert sorted(p.name for p in (tiny / split / "masks").iterdir()) == sorted(
            f"mask{n}.png" for n in range(count))
        dataset = SegmentationDataset(tiny / split)
        assert dataset.num_samples == count
        assert dataset.images[0].shape == (FRONTAL.height, FRONTAL.width, 3)
    assert not list(tiny.parent.glob(".run_a.staging-*"))  # the staging folder is gone


def test_same_seed_gives_identical_bytes(tiny: Path, tmp_path: Path) -> None:
    again = tmp_path / "run_b"
    generate_dataset(again, seed=3, counts=COUNTS, frames_per_scene=FRAMES_PER_SCENE, progress=False)  # own cache
    first, second = _files(tiny), _files(again)
    assert first.keys() == second.keys()
    assert first == second  # PNGs and manifest alike


def test_masks_are_binary_and_the_targets_red(tiny: Path) -> None:
    manifest = read_manifest(tiny)
    seen_target = False
    for split in COUNTS:
        for record in manifest["splits"][split]["frames"]:
            bgr = cv2.imread(str(tiny / split / record["image"]), cv2.IMREAD_UNCHANGED)
            mask = cv2.imread(str(tiny / split / record["mask"]), cv2.IMREAD_UNCHANGED)
            assert bgr.dtype == np.uint8 and bgr.shape == (FRONTAL.height, FRONTAL.width, 3)
            assert mask.dtype == np.uint8 and mask.shape == (FRONTAL.height, FRONTAL.width)
            assert set(np.unique(mask)) <= {0, 255}
            assert int(np.count_nonzero(mask)) == record["target_pixels"] == sum(record["pixels_per_target"])
            target = mask > 0
            if target.any():
                seen_target = True
                b, g, r = (bgr[..., c].astype(int) for c in range(3))
                red = (r > g + 30) & (r > b + 30)
                assert red[target].mean() > 0.95  # the red cubes, lit or in their own shade
                assert (red & (r > 2 * g + 40))[~target].mean() < 0.005  # nothing else is that red
    assert seen_target


def test_masks_are_the_segmentation_buffer(tiny: Path, cache: Path) -> None:
    """Re-render the training frames of the first scene from the manifest: the written mask is target_mask()."""
    manifest = read_manifest(tiny)
    train = manifest["splits"]["train"]
    first_scene = train["scenes"][0]
    s_seed, scenario = first_scene["scene_seed"], first_scene["scenario"]
    sim = Simulator(SimConfig(seed=s_seed, scenario=scenario, world=WorldConfig(seed=s_seed, scenario=scenario,
                                                                                cache_dir=str(cache))))
    try:
        for record in (r for r in train["frames"] if r["scene_seed"] == s_seed):
            for i, (x, y, yaw) in enumerate(record["targets_xy_yaw"]):
                sim.world.move_target(i, x, y, yaw)
            pose = record["pose"]
            sim.set_model("iris", ModelPose(tuple(pose["position"]), frames.quat_from_euler(*pose["rpy_rad"])))
            camera = sim.render_camera(FRONTAL)
            written = cv2.imread(str(tiny / "train" / record["mask"]), cv2.IMREAD_GRAYSCALE)
            np.testing.assert_array_equal(written, target_mask(camera.segmentation, sim.world.target_body_ids))
            np.testing.assert_array_equal(cv2.imread(str(tiny / "train" / record["image"])), camera.bgr)
    finally:
        sim.close()


def test_poses_within_the_ranges(tiny: Path) -> None:
    manifest = read_manifest(tiny)
    for split in COUNTS:
        for record in manifest["splits"][split]["frames"]:
            pose = record["pose"]
            assert 1.5 <= pose["altitude_m"] <= 6.0
            roll_deg, pitch_deg, _yaw = pose["rpy_deg"]
            assert abs(roll_deg) <= 8.0 and abs(pitch_deg) <= 8.0
            assert record["kind"] in KIND_SHARES
            assert record["visible_targets"] == sum(1 for n in record["pixels_per_target"] if n > 0)


def test_splits_use_disjoint_scene_seeds(tiny: Path) -> None:
    manifest = read_manifest(tiny)
    seeds = {split: set(manifest["splits"][split]["scene_seeds"]) for split in COUNTS}
    assert len(seeds["train"]) == 2 and len(seeds["val"]) == len(seeds["test"]) == 1
    assert not seeds["train"] & seeds["val"] and not seeds["train"] & seeds["test"] and not seeds["val"] & seeds["test"]
    for split in COUNTS:
        assert {r["scene_seed"] for r in manifest["splits"][split]["frames"]} == seeds[split]
    # By construction for every data-set seed: the splits live in separate seed ranges.
    for seed in (0, 1, 999):
        assert scene_seed("train", seed, 99_999) < SPLIT_SEED_BASE["val"] <= scene_seed("val", seed, 0)
        assert scene_seed("val", seed, 99_999) < SPLIT_SEED_BASE["test"] <= scene_seed("test", seed, 0)
    with pytest.raises(ValueError):
        scene_seed("train", 1000, 0)


def test_kind_schedule_has_exact_shares() -> None:
    kinds = kind_schedule(DEFAULT_COUNTS["train"], np.random.default_rng(0))
    assert len(kinds) == DEFAULT_COUNTS["train"]
    for kind, share in KIND_SHARES.items():
        assert kinds.count(kind) == round(share * DEFAULT_COUNTS["train"])
    assert kinds.count("empty") == 30  # 10 % of the frames show no target
    assert kind_schedule(7, np.random.default_rng(1)) == kind_schedule(7, np.random.default_rng(1))
    assert sorted(kind_schedule(7, np.random.default_rng(1))) == sorted(kind_schedule(7, np.random.default_rng(2)))


def test_refuses_to_overwrite_unless_forced(tmp_path: Path, cache: Path) -> None:
    out = tmp_path / "data"
    generate_dataset(out, seed=3, counts={"train": 2}, frames_per_scene=2, progress=False, cache_dir=cache)
    before = _files(out)
    with pytest.raises(FileExistsError):
        generate_dataset(out, seed=3, counts={"train": 1}, frames_per_scene=2, progress=False, cache_dir=cache)
    with pytest.raises(SystemExit, match="not empty"):
        main(["--out", str(out), "--seed", "3", "--train", "1", "--val", "0", "--test", "0", "--quiet"])
    assert _files(out) == before
    keep = out / "notes.txt"
    keep.write_text("mine")
    main(["--out", str(out), "--seed", "3", "--train", "1", "--val", "0", "--test", "0", "--frames-per-scene", "2",
          "--force", "--quiet"])  # the CLI renders with a private cache: scene 0's textures once more
    assert sorted(p.name for p in (out / "train" / "images").iterdir()) == ["image0.png"]  # image1 went away
    assert keep.read_text() == "mine"  # --force replaces the data set only
    assert set(read_manifest(out)["splits"]) == {"train"}
    assert (out / MANIFEST_NAME).is_file()


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="unknown split"):
        generate_dataset("/nonexistent/never", counts={"training": 1}, progress=False)
    with pytest.raises(ValueError, match="seed"):
        generate_dataset("/nonexistent/never", seed=-1, counts={"train": 1}, progress=False)
    assert set(SPLITS) == set(DEFAULT_COUNTS)
