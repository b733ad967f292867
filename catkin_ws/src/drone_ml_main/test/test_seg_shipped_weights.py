"""The shipped U-Nets (segmentation.unet.SHIPPED_MODELS: small, the default, and thesis64) on freshly rendered
frames of unseen scenes, and how a node, a launch file or a tool names one.

The frames come from the test-split scene seeds of data-set seed 1 (segmentation.dataset.scene_seed): no training or
validation scene of the shipped data set (seed 0) is among them, nor the default test split. The full bars
(60 frames, latency) are checked by ``make eval-segmentation``.
"""
import json
from typing import List, Tuple

import numpy as np
import pytest

from drone_ml_main.segmentation.dataset import SPLIT_SEED_BASE, read_weights_manifest
from drone_ml_main.segmentation.dataset_files import DEFAULT_DATASET_DIR
from drone_ml_main.segmentation.evaluate import default_report_path, evaluate_presets, quality
from drone_ml_main.segmentation.unet import (DEFAULT_MODEL_PATH, DEPTH, SHIPPED_MODELS, binary_mask, checkpoint_name,
                                             checkpoint_path, load_inference_model, predict_mask, train_command)
from seg_fresh import FRESH_FRAMES, FRESH_SEED

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_weights_are_shipped_with_the_width_their_name_says(name: str) -> None:
    shipped = SHIPPED_MODELS[name]
    assert shipped.path.is_file(), f"{shipped.path} is missing: run {train_command(shipped.path)}"
    model, meta = load_inference_model(name)
    assert (model.base_channels, model.max_channels) == (shipped.base_channels, 8 * shipped.base_channels)
    assert DEPTH == 3  # thesis 3.1.2: three poolings; thesis64 has its 64 feature maps
    assert meta["threshold"] == 200 and meta["input_hw"] == [168, 112]
    assert meta["epochs"] == 30 and meta["batch_size"] == 5 and meta["augment"] is True, meta  # table 3.1


def test_the_shipped_unets_learned_the_same_scenes_and_looks() -> None:
    """thesis64 beside small is a comparison of widths only: same data set, same table 3.1 settings."""
    manifests = {name: read_weights_manifest(shipped.path) for name, shipped in SHIPPED_MODELS.items()}
    assert all(manifests.values()), manifests
    same = [{k: v for k, v in m.items() if k != "weights"} for m in manifests.values()]
    assert all(m == same[0] for m in same), same
    metas = [load_inference_model(name)[1] for name in SHIPPED_MODELS]
    keys = ("seed", "lr", "batch_size", "epochs", "augment", "train_pairs", "val_pairs")
    assert all({k: m[k] for k in keys} == {k: metas[0][k] for k in keys} for m in metas), metas


def test_names_files_and_the_default() -> None:
    assert checkpoint_path(None) == checkpoint_path("") == checkpoint_path("small") == DEFAULT_MODEL_PATH
    assert checkpoint_path("thesis64") == SHIPPED_MODELS["thesis64"].path != DEFAULT_MODEL_PATH
    assert checkpoint_path("/tmp/mine.pt").name == "mine.pt" and checkpoint_name("/tmp/mine.pt") == "/tmp/mine.pt"
    assert checkpoint_name(SHIPPED_MODELS["thesis64"].path) == "thesis64" and checkpoint_name(None) == "small"
    assert train_command(DEFAULT_MODEL_PATH) == "make train-segmentation"
    assert train_command(SHIPPED_MODELS["thesis64"].path) == "make train-segmentation UNET=thesis64"
    assert str(default_report_path("small")) == "runs/segmentation_eval.json"
    assert str(default_report_path("thesis64")) == "runs/segmentation_eval_thesis64.json"
    assert str(default_report_path("/tmp/thesis64.pt")) == "runs/segmentation_eval_file_thesis64.json"


def test_fresh_frames_are_from_unseen_scenes(fresh: Tuple[List[np.ndarray], List[np.ndarray], dict]) -> None:
    _images, masks, manifest = fresh
    shipped = DEFAULT_DATASET_DIR / "manifest.json"  # the data set make dataset writes, where there is one
    seeds = set(manifest["scene_seeds"])
    assert all(s >= SPLIT_SEED_BASE["test"] for s in seeds)  # training scenes are all below SPLIT_SEED_BASE["val"]
    if shipped.is_file():
        used = json.loads(shipped.read_text())["splits"]
        assert not seeds & set().union(*(set(part["scene_seeds"]) for part in used.values()))
    assert sum(1 for m in masks if m.any()) >= FRESH_FRAMES - 2  # mostly frames with targets


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_shipped_weights_reach_the_iou_bar(fresh: Tuple[List[np.ndarray], List[np.ndarray], dict], name: str) -> None:
    images, masks, _manifest = fresh
    model, _meta = load_inference_model(name)
    predictions = [binary_mask(predict_mask(model, image)) for image in images]
    figures = quality(predictions, masks)
    assert figures["iou"] >= 0.95, figures  # pooled target IoU, docs/evaluation.md's bar
    assert figures["iou_per_frame_mean"] >= 0.90, figures
    assert figures["objects_total"] >= 15, figures
    assert figures["target_recall"] >= 0.98, figures
    assert figures["pixel_accuracy"] >= 0.99, figures


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_shipped_weights_hold_under_every_appearance_including_the_one_left_out_of_training(name: str) -> None:
    """Fresh test scenes of data-set seed 1 under each preset; the camera preset was never in the training set."""
    report = evaluate_presets(name, seed=FRESH_SEED, test_frames=FRESH_FRAMES, progress=False)
    assert report["left_out_preset"] == "camera" and "camera" not in report["trained_on_presets"], report
    for name, row in report["presets"].items():
        assert row["iou"] >= 0.95 and row["target_recall"] >= 0.98 and row["object_precision"] >= 0.95, (name, row)
