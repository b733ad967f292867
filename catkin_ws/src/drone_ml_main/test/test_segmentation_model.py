"""Segmentation U-Net (thesis 3.1-3.2): architecture, preprocessing, metrics, checkpoints, augmentation, training."""
import json
from pathlib import Path
from typing import Iterator, List, Tuple

import cv2
import numpy as np
import pytest
import torch
from torch import nn

from drone_ml_main.segmentation.train import (AUGMENTATIONS, DatasetError, SegmentationDataset, augment_pair, evaluate,
                                              main, split_dataset, train)
from drone_ml_main.segmentation.unet import (DEFAULT_MODEL_NAME, INPUT_HEIGHT, INPUT_WIDTH, SHIPPED_MODELS, UNet,
                                             binary_mask, count_found_objects, count_parameters, dice, iou,
                                             load_checkpoint, load_model, object_recall, pixel_accuracy, predict_mask,
                                             preprocess, probability_to_mask, save_checkpoint)


H, W = INPUT_HEIGHT, INPUT_WIDTH


@pytest.fixture(scope="module", autouse=True)
def few_threads() -> Iterator[None]:
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


def _frame(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (H, W, 3), dtype=np.uint8)


def _scene(rng: np.random.Generator) -> Tuple[np.ndarray, np.ndarray]:
    """A random-coloured noisy background with one or two red rectangles, and their 0 / 255 mask."""
    # Green >= 90 keeps every background pixel from passing for red.
    background = np.array([rng.integers(20, 200), rng.integers(90, 200), rng.integers(20, 200)])
    bgr = np.clip(background + rng.normal(0, 12, (H, W, 3)), 0, 255).astype(np.uint8)
    mask = np.zeros((H, W), dtype=np.uint8)
    for _ in range(rng.integers(1, 3)):
        h, w = rng.integers(12, 40), rng.integers(12, 30)
        r, c = rng.integers(0, H - h), rng.integers(0, W - w)
        bgr[r:r + h, c:c + w] = (rng.integers(0, 40), rng.integers(0, 40), rng.integers(190, 256))
        mask[r:r + h, c:c + w] = 255
    return bgr, mask


def _write_split(root: Path, count: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    (root / "images").mkdir(parents=True)
    (root / "masks").mkdir(parents=True)
    for n in range(count):
        bgr, mask = _scene(rng)
        cv2.imwrite(str(root / "images" / f"image{n}.png"), bgr)
        cv2.imwrite(str(root / "masks" / f"mask{n}.png"), mask)


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """6 training and 2 validation pairs, 168 x 112 (small: the training tests must stay short on 2 cores)."""
    root = tmp_path_factory.mktemp("segmentation_data")
    _write_split(root / "train", 6, seed=1)
    _write_split(root / "val", 2, seed=2)
    return root


# --- architecture ----------------------------------------------------------------------------------------------

def test_unet_shapes_range_bottleneck_and_size() -> None:
    torch.manual_seed(0)
    model = UNet().eval()
    seen: List[torch.Size] = []
    hook = model.bottleneck.register_forward_hook(lambda _m, _i, out: seen.append(out.shape))
    with torch.no_grad():
        out = model(torch.rand(1, 3, H, W))
    hook.remove()
    assert out.shape == (1, 1, 168, 112)
    assert float(out.min()) >= 0.0 and float(out.max()) <= 1.0
    assert seen == [torch.Size([1, 64, 21, 14])]  # three 2 x 2 poolings: 168 x 112 -> 21 x 14
    widths = [m.out_channels for m in model.modules() if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d))]
    assert max(widths) == model.max_channels == 64
    n_params = count_parameters(model)
    print(f"UNet(base_channels=8): {n_params} parameters")
    assert n_params == 120825


def test_unet_rejects_sizes_the_poolings_cannot_halve() -> None:
    with pytest.raises(ValueError, match="multiples of 8"):
        UNet()(torch.rand(1, 3, 100, 112))
    with pytest.raises(ValueError, match="N x 3 x H x W"):
        UNet()(torch.rand(3, H, W))


# --- preprocessing and inference -------------------------------------------------------------------------------

def test_preprocess_keeps_bgr_and_normalises() -> None:
    bgr = _frame(1)
    x = preprocess(bgr)
    assert x.shape == (1, 3, H, W) and x.dtype == torch.float32
    assert torch.allclose(x[0, 0], torch.from_numpy(bgr[:, :, 0]).float() / 255)  # channel 0 stays blue
    assert torch.allclose(x[0, 2], torch.from_numpy(bgr[:, :, 2]).float() / 255)


@pytest.mark.parametrize("bad,reason", [
    (np.zeros((H, W, 3), dtype=np.float32), "uint8"),
    (np.zeros((H, W), dtype=np.uint8), "H x W x 3"),
    (np.zeros((H, W, 4), dtype=np.uint8), "H x W x 3"),
    (np.zeros((0, W, 3), dtype=np.uint8), "H x W x 3"),
    ([[0, 0, 0]], "numpy array"),
])
def test_preprocess_errors(bad: object, reason: str) -> None:
    with pytest.raises(ValueError, match=reason):
        preprocess(bad)  # type: ignore[arg-type]


def test_predict_mask_is_probability_times_255() -> None:
    torch.manual_seed(0)
    model = UNet().eval()
    bgr = _frame(2)
    mask = predict_mask(model, bgr)
    assert mask.shape == (H, W) and mask.dtype == np.uint8
    with torch.no_grad():
        probability = model(preprocess(bgr))[0, 0].numpy()
    assert np.array_equal(mask, probability_to_mask(probability))
    assert np.array_equal(probability_to_mask(np.array([0.0, 0.5, 200 / 255, 1.0], dtype=np.float32)),
                          [0, 127, 200, 255])


def test_binary_mask_threshold_200() -> None:
    assert binary_mask(np.array([0, 199, 200, 255], dtype=np.uint8)).tolist() == [False, False, True, True]
    assert binary_mask(np.array([100, 150], dtype=np.uint8), threshold=120).tolist() == [False, True]


# --- metrics ---------------------------------------------------------------------------------------------------

def test_pixel_metrics_exact() -> None:
    pred = np.zeros((4, 4), dtype=bool)
    true = np.zeros((4, 4), dtype=bool)
    pred[0, 0:4] = True          # 4 predicted pixels
    true[0, 1:4] = True          # 6 true pixels, 3 of them predicted
    true[1, 1:4] = True
    assert iou(pred, true) == pytest.approx(3 / 7)
    assert dice(pred, true) == pytest.approx(2 * 3 / (4 + 6))
    assert pixel_accuracy(pred, true) == pytest.approx(12 / 16)  # 1 false positive + 3 false negatives
    empty = np.zeros((2, 2), dtype=bool)
    assert iou(empty, empty) == dice(empty, empty) == pixel_accuracy(empty, empty) == 1.0
    with pytest.raises(ValueError, match="shapes differ"):
        iou(pred, true[:3])


def test_object_recall_found_missed_and_specks() -> None:
    true = np.zeros((60, 60), dtype=np.uint8)
    true[5:15, 5:15] = 255       # object A, 100 px
    true[40:50, 40:50] = 255     # object B, 100 px
    true[30:33, 5:8] = 255       # 9 px speck: below min_pixels, not an object
    pred = np.zeros((60, 60), dtype=bool)
    pred[10:20, 10:20] = True    # overlaps A only
    assert count_found_objects(pred, true) == (1, 2)
    assert object_recall(pred, true) == pytest.approx(0.5)
    assert object_recall(pred, true, min_pixels=5) == pytest.approx(1 / 3)
    assert np.isnan(object_recall(pred, np.zeros_like(true)))


def test_object_recall_centroid_inside_predicted_contour() -> None:
    true = np.zeros((40, 40), dtype=bool)
    true[10:30, 10:30] = True
    true[12:28, 12:28] = False   # a ring: its centroid (19.5, 19.5) is in the hole
    pred = np.zeros((40, 40), dtype=bool)
    pred[18:22, 18:22] = True    # inside the hole: no shared pixel, but the centroid is inside
    assert not (pred & true).any()
    assert object_recall(pred, true) == 1.0
    far = np.zeros((40, 40), dtype=bool)
    far[0:3, 0:3] = True
    assert object_recall(far, true) == 0.0


# --- checkpoints -----------------------------------------------------------------------------------------------

def test_checkpoint_round_trip_identical_outputs(tmp_path: Path) -> None:
    torch.manual_seed(3)
    model = UNet(base_channels=4).eval()
    path = save_checkpoint(model, tmp_path / "sub" / "w.pt", meta={"epoch": 7, "val_iou": 0.5})
    assert sorted(p.name for p in path.parent.iterdir()) == ["w.pt"]  # no temporary file left
    loaded, meta = load_checkpoint(path)
    assert meta == {"epoch": 7, "val_iou": 0.5} and loaded.base_channels == 4 and not loaded.training
    bgr = _frame(4)
    assert np.array_equal(predict_mask(model, bgr), predict_mask(load_model(path), bgr))
    x = preprocess(bgr)
    with torch.no_grad():
        assert torch.equal(model(x), loaded(x))


def test_checkpoint_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="make train-segmentation"):
        load_model(tmp_path / "missing.pt")
    with pytest.raises(ValueError, match="JSON-like"):
        save_checkpoint(UNet(), tmp_path / "w.pt", meta={"when": object()})
    torch.save({"weights": torch.zeros(1)}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a drone_ml_main U-Net checkpoint"):
        load_model(tmp_path / "other.pt")


# --- augmentation and data set ---------------------------------------------------------------------------------

def test_augmentation_keeps_masks_aligned_and_binary() -> None:
    bgr, mask255 = _scene(np.random.default_rng(5))
    mask = mask255 > 0
    red = lambda img: (img[:, :, 2] > 150) & (img[:, :, 0] < 60) & (img[:, :, 1] < 60)  # noqa: E731
    assert np.array_equal(red(bgr), mask)
    for kind in AUGMENTATIONS:
        out_bgr, out_mask = augment_pair(bgr, mask, kind, np.random.default_rng(0))
        assert out_bgr.dtype == np.uint8 and out_bgr.shape == bgr.shape
        assert out_mask.dtype == bool and out_mask.shape == mask.shape
        if kind == "flip":
            assert np.array_equal(out_mask, mask[:, ::-1]) and np.array_equal(out_bgr, bgr[:, ::-1])
            assert np.array_equal(red(out_bgr), out_mask)   # the target moved with its mask
        else:
            assert np.array_equal(out_mask, mask)          # photometric: mask untouched
    assert not np.array_equal(augment_pair(bgr, mask, "brightness", np.random.default_rng(0))[0], bgr)
    assert not np.array_equal(augment_pair(bgr, mask, "hue", np.random.default_rng(0))[0], bgr)


def test_dataset_items_deterministic_and_binary(dataset_dir: Path) -> None:
    data = SegmentationDataset(dataset_dir / "train", augment=True, seed=0)
    assert data.num_samples == 6 and len(data) == 6 * len(AUGMENTATIONS)
    brightness = 6 * AUGMENTATIONS.index("brightness") + 3
    image, mask = data[brightness]
    assert image.shape == (3, H, W) and mask.shape == (1, H, W)
    assert 0.0 <= float(image.min()) and float(image.max()) <= 1.0
    assert set(torch.unique(mask).tolist()) <= {0.0, 1.0}
    assert torch.equal(SegmentationDataset(dataset_dir / "train", True, seed=0)[brightness][0], image)
    data.set_epoch(1)
    assert not torch.equal(data[brightness][0], image)  # fresh amounts every epoch
    flipped_image, flipped_mask = data[6 * AUGMENTATIONS.index("flip") + 3]
    assert torch.equal(flipped_mask, data[3][1].flip(-1)) and torch.equal(flipped_image, data[3][0].flip(-1))
    assert len(SegmentationDataset(dataset_dir / "val", augment=False)) == 2


def test_dataset_errors(tmp_path: Path) -> None:
    _write_split(tmp_path / "s", 2, seed=3)
    (tmp_path / "s" / "masks" / "mask1.png").unlink()
    with pytest.raises(DatasetError, match="image1.png"):
        SegmentationDataset(tmp_path / "s", augment=False)
    cv2.imwrite(str(tmp_path / "s" / "masks" / "mask1.png"), np.zeros((H, W - 8), dtype=np.uint8))
    with pytest.raises(DatasetError, match="168 x 112 but mask1.png is 168 x 104"):
        SegmentationDataset(tmp_path / "s", augment=False)
    with pytest.raises(DatasetError, match="does not exist"):
        SegmentationDataset(tmp_path / "nothing", augment=False)


def test_split_dataset(tmp_path: Path) -> None:
    _write_split(tmp_path / "samples", 10, seed=4)
    splits = split_dataset(tmp_path / "samples", tmp_path / "data", val_fraction=0.2, seed=0)
    assert len(splits["train"]) == 8 and len(splits["val"]) == 2 and "test" not in splits
    assert sorted(splits["train"] + splits["val"]) == list(range(10))
    assert len(SegmentationDataset(tmp_path / "data" / "val")) == 2
    with pytest.raises(FileExistsError):
        split_dataset(tmp_path / "samples", tmp_path / "data")


# --- training --------------------------------------------------------------------------------------------------

def test_training_smoke(dataset_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "model" / "unet_weights.pt"
    history = train(dataset_dir, out, epochs=3, batch_size=5, seed=0, progress=False)
    assert history.epoch == [1, 2, 3]
    assert history.train_loss[-1] < history.train_loss[0]
    assert history.val_loss[-1] < history.val_loss[0]
    assert 1 <= history.best_epoch <= 3 and history.best_val_iou == max(history.val_iou)
    tied = [e for e, v in zip(history.epoch, history.val_iou) if v == history.best_val_iou]
    assert history.best_val_loss == min(history.val_loss[e - 1] for e in tied)  # ties: lower loss wins

    # The kept checkpoint is the best epoch's model: it reproduces that epoch's validation figures.
    model, meta = load_checkpoint(out)
    assert meta["epoch"] == history.best_epoch and meta["batch_size"] == 5
    assert model.base_channels == SHIPPED_MODELS[DEFAULT_MODEL_NAME].base_channels  # the default file's width
    again = evaluate(model, SegmentationDataset(dataset_dir / "val"))
    assert again["iou"] == pytest.approx(history.val_iou[history.best_epoch - 1], abs=1e-9)
    assert again["loss"] == pytest.approx(history.val_loss[history.best_epoch - 1], rel=1e-5)

    saved = json.loads((tmp_path / "model" / "unet_weights_history.json").read_text())
    assert saved["train_loss"] == history.train_loss and saved["best_epoch"] == history.best_epoch
    curves = cv2.imread(str(tmp_path / "model" / "unet_weights_curves.png"))
    assert curves is not None and curves.shape[0] > 100


def test_training_reproducible_from_seed_via_cli(dataset_dir: Path, tmp_path: Path) -> None:
    first = train(dataset_dir, tmp_path / "a.pt", epochs=1, seed=5, base_channels=8, progress=False)
    main(["--data", str(dataset_dir), "--out", str(tmp_path / "b.pt"), "--epochs", "1", "--seed", "5",
          "--base-channels", "8", "--threads", str(torch.get_num_threads())])
    second = json.loads((tmp_path / "b_history.json").read_text())
    assert second["train_loss"] == first.train_loss and second["val_iou"] == first.val_iou
    x = preprocess(_frame(6))
    with torch.no_grad():
        assert torch.equal(load_model(tmp_path / "a.pt")(x), load_model(tmp_path / "b.pt")(x))
