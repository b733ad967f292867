"""The shipped U-Net weights (segmentation_model/model/unet_weights.pt) on freshly rendered frames of unseen scenes.

The frames come from the test-split scene seeds of data-set seed 1 (segmentation.dataset.scene_seed): no training or
validation scene of the shipped data set (seed 0) is among them, nor the default test split. The full bars
(60 frames, latency) are checked by ``make eval-segmentation``.
"""
import json
from typing import Iterator, List, Tuple

import numpy as np
import pytest
import torch

from drone_ml_main.segmentation.dataset import SPLIT_SEED_BASE, generate_split
from drone_ml_main.segmentation.evaluate import evaluate_presets, load_split, quality
from drone_ml_main.segmentation.unet import DEFAULT_MODEL_PATH, DEPTH, binary_mask, load_inference_model, predict_mask


FRESH_SEED = 1
FRESH_FRAMES = 12


@pytest.fixture(scope="module", autouse=True)
def one_thread() -> Iterator[None]:
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Tuple[List[np.ndarray], List[np.ndarray], dict]:
    split_dir = tmp_path_factory.mktemp("fresh") / "test"
    manifest = generate_split(split_dir, "test", FRESH_FRAMES, seed=FRESH_SEED)
    images, masks = load_split(split_dir)
    return images, masks, manifest


def test_weights_are_shipped() -> None:
    assert DEFAULT_MODEL_PATH.is_file(), f"{DEFAULT_MODEL_PATH} is missing: run make train-segmentation"
    model, meta = load_inference_model()
    assert model.max_channels <= 64  # thesis 3.1.2: at most 64 feature maps, three poolings
    assert DEPTH == 3
    assert meta["threshold"] == 200 and meta["input_hw"] == [168, 112]


def test_fresh_frames_are_from_unseen_scenes(fresh: Tuple[List[np.ndarray], List[np.ndarray], dict]) -> None:
    _images, masks, manifest = fresh
    shipped = DEFAULT_MODEL_PATH.parent.parent / "dataset" / "manifest.json"
    seeds = set(manifest["scene_seeds"])
    assert all(s >= SPLIT_SEED_BASE["test"] for s in seeds)  # training scenes are all below SPLIT_SEED_BASE["val"]
    if shipped.is_file():
        used = json.loads(shipped.read_text())["splits"]
        assert not seeds & set().union(*(set(part["scene_seeds"]) for part in used.values()))
    assert sum(1 for m in masks if m.any()) >= FRESH_FRAMES - 2  # mostly frames with targets


def test_shipped_weights_reach_the_iou_bar(fresh: Tuple[List[np.ndarray], List[np.ndarray], dict]) -> None:
    images, masks, _manifest = fresh
    model, _meta = load_inference_model()
    predictions = [binary_mask(predict_mask(model, image)) for image in images]
    figures = quality(predictions, masks)
    assert figures["iou"] >= 0.95, figures  # pooled target IoU, the README's bar
    assert figures["iou_per_frame_mean"] >= 0.90, figures
    assert figures["objects_total"] >= 15, figures
    assert figures["target_recall"] >= 0.98, figures
    assert figures["pixel_accuracy"] >= 0.99, figures


def test_shipped_weights_hold_under_every_appearance_including_the_one_left_out_of_training() -> None:
    """Fresh test scenes of data-set seed 1 under each preset; the camera preset was never in the training set."""
    report = evaluate_presets(seed=FRESH_SEED, test_frames=FRESH_FRAMES, progress=False)
    assert report["left_out_preset"] == "camera" and "camera" not in report["trained_on_presets"], report
    for name, row in report["presets"].items():
        assert row["iou"] >= 0.95 and row["target_recall"] >= 0.98 and row["object_precision"] >= 0.95, (name, row)
