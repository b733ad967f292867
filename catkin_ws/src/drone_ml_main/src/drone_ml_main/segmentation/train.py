"""U-Net training (thesis 3.2, segmentation_model/model/train_model.py): data set, augmentation, training loop.

Data set layout (the same N pairs an image with its mask)::

    <data>/train/images/imageN.png   <data>/train/masks/maskN.png
    <data>/val/images/imageN.png     <data>/val/masks/maskN.png
    <data>/test/...                  (optional: evaluated once with the best checkpoint)

Images are the frontal camera's BGR frames (168 x 112), masks single-channel PNGs (>= 128 = target; the VIA
tool writes 255). ``--split-from`` builds train/val(/test) from a samples folder of images/ + masks/.

Training follows thesis table 3.1: Adam, binary cross-entropy on the sigmoid probabilities (from_logits False),
batch size 5, 30 epochs, the training set shuffled every epoch (a full shuffle; the thesis's tf.data buffer of 10
only approximated one). Augmentation follows thesis 3.2.2: the training
set is served once as it is and once per modification (brightness, gamma, horizontal flip, hue), 5 x its size
(44 -> 220 images in the thesis); the random amounts are drawn anew every epoch from (seed, epoch, index), so a
run is reproducible from its seed. Photometric changes touch the image only; the flip mirrors image and mask.

Per epoch the training and validation loss, pixel accuracy and IoU (target: mask value >= 200, thesis 3.1.1) are
recorded. The checkpoint with the best validation IoU is kept; curves are drawn like thesis figure 3.4.
"""
from __future__ import annotations

import argparse
import io
import os
import random
import re
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

import cv2
import numpy as np
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from torch import nn
from torch.utils.data import DataLoader, Dataset
from tqdm import tqdm

from drone_ml_main.atomic_io import atomic_write_bytes, atomic_write_json
from drone_ml_main.segmentation.dataset_files import DEFAULT_DATASET_DIR
from drone_ml_main.segmentation.manifest import read_manifest, weights_manifest, weights_manifest_path
from drone_ml_main.segmentation.unet import (DEFAULT_MODEL_NAME, DEFAULT_MODEL_PATH, SHIPPED_MODELS, TARGET_THRESHOLD,
                                             UNet, binary_mask, count_found_objects, count_parameters, load_checkpoint,
                                             probability_to_mask, save_checkpoint)


PathLike = Union[str, os.PathLike]

DEFAULT_DATA_DIR: Path = DEFAULT_DATASET_DIR
SPLITS: Tuple[str, ...] = ("train", "val", "test")

#: Served versions of every training sample, in index order (thesis 3.2.2).
AUGMENTATIONS: Tuple[str, ...] = ("original", "brightness", "gamma", "flip", "hue")
#: Largest brightness change, as a fraction of full scale (added to every channel).
BRIGHTNESS_MAX_DELTA: float = 0.2
#: Range of the gamma exponent (out = in ** gamma on [0, 1]), drawn log-uniformly.
GAMMA_RANGE: Tuple[float, float] = (0.6, 1.6)
#: Largest hue rotation, as a fraction of the hue circle (0.08 = 28.8 degrees).
HUE_MAX_DELTA: float = 0.08
#: Mask PNG value from which a pixel is target (VIA masks are 0 / 255).
MASK_PNG_THRESHOLD: int = 128

_IMAGE_NAME = re.compile(r"^image(\d+)\.png$")


# --- augmentation (numpy / OpenCV on H x W x 3 uint8 BGR frames) -------------------------------------------------

def adjust_brightness(bgr: np.ndarray, delta: float) -> np.ndarray:
    """Add ``delta`` (fraction of full scale, e.g. 0.1 = +25.5 levels) to every channel, clipped to 0..255."""
    out = bgr.astype(np.float32) + np.float32(delta * 255.0)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def adjust_gamma(bgr: np.ndarray, gamma: float) -> np.ndarray:
    """Gamma curve 255 * (v / 255) ** gamma on every channel (gamma < 1 brightens, > 1 darkens)."""
    if gamma <= 0:
        raise ValueError(f"gamma must be positive, got {gamma}")
    lut = np.clip(np.rint(255.0 * (np.arange(256) / 255.0) ** gamma), 0, 255).astype(np.uint8)
    return cv2.LUT(bgr, lut)


def shift_hue(bgr: np.ndarray, delta: float) -> np.ndarray:
    """Rotate the hue by ``delta`` (fraction of the hue circle), keeping saturation and value."""
    # Float HSV keeps the hue in degrees; uint8 HSV would quantise it to 2-degree steps.
    hsv = cv2.cvtColor(bgr.astype(np.float32) / 255.0, cv2.COLOR_BGR2HSV)
    hsv[:, :, 0] = np.mod(hsv[:, :, 0] + np.float32(delta * 360.0), 360.0)
    out = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR) * 255.0
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def hflip(bgr: np.ndarray, mask: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Mirror image and mask left-right together (new contiguous arrays)."""
    return np.ascontiguousarray(bgr[:, ::-1]), np.ascontiguousarray(mask[:, ::-1])


def augment_pair(bgr: np.ndarray, mask: np.ndarray, kind: str,
                 rng: np.random.Generator) -> Tuple[np.ndarray, np.ndarray]:
    """One AUGMENTATIONS version of an (image, mask) pair; random amounts come from ``rng``.

    Only the flip changes the mask; the photometric versions return it unchanged. The inputs are not modified.
    """
    if kind == "original":
        return bgr.copy(), mask.copy()
    if kind == "brightness":
        return adjust_brightness(bgr, rng.uniform(-BRIGHTNESS_MAX_DELTA, BRIGHTNESS_MAX_DELTA)), mask.copy()
    if kind == "gamma":
        gamma = float(np.exp(rng.uniform(np.log(GAMMA_RANGE[0]), np.log(GAMMA_RANGE[1]))))
        return adjust_gamma(bgr, gamma), mask.copy()
    if kind == "flip":
        return hflip(bgr, mask)
    if kind == "hue":
        return shift_hue(bgr, rng.uniform(-HUE_MAX_DELTA, HUE_MAX_DELTA)), mask.copy()
    raise ValueError(f"unknown augmentation {kind!r}; expected one of {AUGMENTATIONS}")


# --- data set ------------------------------------------------------------------------------------------------------

class DatasetError(ValueError):
    """A data set folder that cannot be used for training (missing masks, size mismatches, ...)."""


def find_pairs(split_dir: PathLike) -> List[Tuple[int, Path, Path]]:
    """(N, imageN.png, maskN.png) of ``split_dir``/images and /masks, sorted by N.

    Raises DatasetError when a folder is missing, holds no imageN.png, or an image has no mask.
    """
    root = Path(split_dir)
    images_dir, masks_dir = root / "images", root / "masks"
    for folder in (images_dir, masks_dir):
        if not folder.is_dir():
            raise DatasetError(f"{folder} does not exist (expected {root}/images/imageN.png and "
                               f"{root}/masks/maskN.png)")
    indices = sorted(int(m.group(1)) for m in (_IMAGE_NAME.match(p.name) for p in images_dir.iterdir()) if m)
    if not indices:
        raise DatasetError(f"no imageN.png in {images_dir}")
    pairs = [(n, images_dir / f"image{n}.png", masks_dir / f"mask{n}.png") for n in indices]
    missing = [image.name for _n, image, mask in pairs if not mask.is_file()]
    if missing:
        raise DatasetError(f"{len(missing)} image(s) in {images_dir} have no mask in {masks_dir}: "
                           f"{', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''} "
                           f"(generate them with segmentation_model/gen_masks_from_json.py)")
    return pairs


class SegmentationDataset(Dataset):
    """Image / mask pairs of one split folder, loaded into memory and checked once.

    :param root_split_dir: folder with images/imageN.png and masks/maskN.png (e.g. <data>/train).
    :param augment: serve every sample once per AUGMENTATIONS entry (length 5 x N) instead of once.
    :param seed: seed of the augmentation amounts (with the epoch from set_epoch and the item index).

    Items: (image, mask) float32 tensors, 3 x H x W BGR in [0, 1] and 1 x H x W in {0, 1}.
    Item i is sample i % N in version AUGMENTATIONS[i // N].
    Raises DatasetError for an image without mask, an unreadable file, an image and mask of different sizes, or
    images of different sizes (a batch needs one size).
    """

    def __init__(self, root_split_dir: PathLike, augment: bool = False, seed: int = 0) -> None:
        self.root = Path(root_split_dir)
        self.augment = bool(augment)
        self.seed = int(seed)
        self.epoch = 0
        self.indices: List[int] = []
        self.images: List[np.ndarray] = []
        self.masks: List[np.ndarray] = []
        for n, image_path, mask_path in find_pairs(self.root):
            image = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
            mask = cv2.imread(str(mask_path), cv2.IMREAD_GRAYSCALE)
            if image is None or mask is None:
                raise DatasetError(f"OpenCV cannot read {image_path if image is None else mask_path}")
            if image.shape[:2] != mask.shape:
                raise DatasetError(f"{image_path.name} is {image.shape[0]} x {image.shape[1]} but {mask_path.name} "
                                   f"is {mask.shape[0]} x {mask.shape[1]} (rows x columns)")
            if self.images and image.shape != self.images[0].shape:
                raise DatasetError(f"{image_path.name} is {image.shape[0]} x {image.shape[1]}, the first image is "
                                   f"{self.images[0].shape[0]} x {self.images[0].shape[1]}; all must have one size")
            self.indices.append(n)
            self.images.append(image)
            self.masks.append(mask >= MASK_PNG_THRESHOLD)

    @property
    def num_samples(self) -> int:
        """Number of image / mask pairs on disk (without augmentation)."""
        return len(self.images)

    def set_epoch(self, epoch: int) -> None:
        """Draw fresh augmentation amounts for ``epoch`` (call before iterating; deterministic per epoch)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return self.num_samples * (len(AUGMENTATIONS) if self.augment else 1)

    def sample(self, index: int) -> Tuple[np.ndarray, np.ndarray]:
        """Item ``index`` as numpy: (H x W x 3 uint8 BGR, H x W bool mask)."""
        if not 0 <= index < len(self):
            raise IndexError(f"index {index} out of range for {len(self)} items")
        i, version = index % self.num_samples, index // self.num_samples
        if not self.augment:
            return self.images[i].copy(), self.masks[i].copy()
        rng = np.random.default_rng([self.seed, self.epoch, index])
        return augment_pair(self.images[i], self.masks[i], AUGMENTATIONS[version], rng)

    def __getitem__(self, index: int) -> Tuple[torch.Tensor, torch.Tensor]:
        bgr, mask = self.sample(index)
        image = torch.from_numpy(np.ascontiguousarray(bgr.transpose(2, 0, 1))).float().div_(255.0)
        return image, torch.from_numpy(mask).float().unsqueeze(0)


def split_dataset(samples_dir: PathLike, data_dir: PathLike, val_fraction: float = 0.2,
                  test_fraction: float = 0.0, seed: int = 0) -> Dict[str, List[int]]:
    """Copy the pairs of ``samples_dir``/images + /masks into ``data_dir``/train, /val (and /test).

    The split is a seeded random permutation: round(N * val_fraction) pairs go to val (thesis: 11 of 55),
    round(N * test_fraction) to test, the rest to train. Names keep their N.
    :return: the N of each split. Raises FileExistsError when a target split already holds images.
    """
    if not (0.0 < val_fraction < 1.0 and 0.0 <= test_fraction < 1.0 and val_fraction + test_fraction < 1.0):
        raise ValueError(f"need 0 < val_fraction, 0 <= test_fraction and a sum below 1, "
                         f"got {val_fraction}, {test_fraction}")
    pairs = find_pairs(samples_dir)
    n_val, n_test = round(len(pairs) * val_fraction), round(len(pairs) * test_fraction)
    if len(pairs) - n_val - n_test < 1 or n_val < 1:
        raise DatasetError(f"{len(pairs)} pairs in {samples_dir} are too few for a train / val split")
    order = np.random.default_rng(seed).permutation(len(pairs))
    chosen = {"val": order[:n_val], "test": order[n_val:n_val + n_test], "train": order[n_val + n_test:]}
    root = Path(data_dir)
    for split in SPLITS:
        images = root / split / "images"
        if images.is_dir() and any(_IMAGE_NAME.match(p.name) for p in images.iterdir()):
            raise FileExistsError(f"{images} already holds images; move them away or pick another --data folder")
    result: Dict[str, List[int]] = {}
    for split, rows in chosen.items():
        if len(rows) == 0:
            continue
        (root / split / "images").mkdir(parents=True, exist_ok=True)
        (root / split / "masks").mkdir(parents=True, exist_ok=True)
        result[split] = sorted(pairs[r][0] for r in rows)
        for n in result[split]:
            shutil.copy2(Path(samples_dir) / "images" / f"image{n}.png", root / split / "images" / f"image{n}.png")
            shutil.copy2(Path(samples_dir) / "masks" / f"mask{n}.png", root / split / "masks" / f"mask{n}.png")
    return result


# --- training ------------------------------------------------------------------------------------------------------

@dataclass
class TrainingHistory:
    """Per-epoch figures (lists indexed by epoch - 1) and the kept checkpoint.

    Loss: mean binary cross-entropy per pixel. Accuracy: fraction of right pixel labels. IoU: pooled over the
    split (all target intersections / all unions). Training figures are those of the epoch's own batches
    (augmented, weights changing), validation figures are computed after the epoch.
    """

    epoch: List[int] = field(default_factory=list)
    train_loss: List[float] = field(default_factory=list)
    train_accuracy: List[float] = field(default_factory=list)
    train_iou: List[float] = field(default_factory=list)
    val_loss: List[float] = field(default_factory=list)
    val_accuracy: List[float] = field(default_factory=list)
    val_iou: List[float] = field(default_factory=list)
    best_epoch: int = 0
    best_val_iou: float = float("-inf")
    best_val_loss: float = float("inf")
    test: Optional[Dict[str, float]] = None

    def to_dict(self) -> Dict[str, object]:
        """JSON-ready copy; NaN / infinite figures (no epoch yet, no test object) become None."""
        def clean(value: object) -> object:
            if isinstance(value, float) and not np.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            if isinstance(value, list):
                return [clean(v) for v in value]
            return value

        return clean(asdict(self))  # type: ignore[return-value]


class _Tally:
    """Running sums for loss, pixel accuracy, IoU, Dice and object recall over batches."""

    def __init__(self) -> None:
        self.loss_sum = 0.0
        self.pixels = self.correct = self.intersection = self.union = self.pred_sum = self.true_sum = 0
        self.objects_found = self.objects_total = 0

    def add(self, probability: torch.Tensor, target: torch.Tensor, loss: float, objects: bool = False) -> None:
        # Same rule as predict_mask + binary_mask: uint8 mask = probability * 255 truncated, target when >= 200.
        pred = binary_mask(probability_to_mask(probability.detach().cpu().numpy()))
        true = target.detach().cpu().numpy() >= 0.5
        self.loss_sum += loss * true.size
        self.pixels += true.size
        self.correct += int(np.count_nonzero(pred == true))
        self.intersection += int(np.count_nonzero(pred & true))
        self.union += int(np.count_nonzero(pred | true))
        self.pred_sum += int(np.count_nonzero(pred))
        self.true_sum += int(np.count_nonzero(true))
        if objects:
            for p, t in zip(pred[:, 0], true[:, 0]):
                found, total = count_found_objects(p, t)
                self.objects_found += found
                self.objects_total += total

    def result(self) -> Dict[str, float]:
        both = self.pred_sum + self.true_sum
        return {
            "loss": self.loss_sum / self.pixels,
            "accuracy": self.correct / self.pixels,
            "iou": 1.0 if self.union == 0 else self.intersection / self.union,
            "dice": 1.0 if both == 0 else 2.0 * self.intersection / both,
            "object_recall": float("nan") if self.objects_total == 0 else self.objects_found / self.objects_total,
        }


def seed_everything(seed: int) -> None:
    """Seed Python's, numpy's and torch's global generators."""
    random.seed(seed)
    np.random.seed(seed % 2 ** 32)
    torch.manual_seed(seed)


def evaluate(model: nn.Module, dataset: Dataset, batch_size: int = 5) -> Dict[str, float]:
    """Loss, accuracy, IoU, Dice and object recall (see segmentation.object_recall) of ``model`` on ``dataset``.

    The model is put in eval mode. Object recall is pooled: all found objects / all true objects (NaN if none).
    """
    model.eval()
    loss_fn = nn.BCELoss()
    tally = _Tally()
    with torch.inference_mode():
        for images, masks in DataLoader(dataset, batch_size=batch_size, shuffle=False):
            probability = model(images)
            tally.add(probability, masks, float(loss_fn(probability, masks)), objects=True)
    return tally.result()


def plot_history(history: TrainingHistory, path: PathLike) -> Path:
    """Save loss, accuracy and IoU vs epoch (training solid, validation dashed, as thesis figure 3.4) as a PNG."""
    fig = Figure(figsize=(15, 4.5), dpi=100)
    FigureCanvasAgg(fig)
    panels = (("loss", "Binary cross-entropy loss", "loss"), ("accuracy", "Pixel accuracy", "accuracy"),
              ("iou", f"IoU (mask >= {TARGET_THRESHOLD})", "IoU"))
    for k, (key, title, label) in enumerate(panels):
        ax = fig.add_subplot(1, 3, k + 1)
        ax.plot(history.epoch, getattr(history, f"train_{key}"), "-", label=f"training {label}")
        ax.plot(history.epoch, getattr(history, f"val_{key}"), "--", label=f"validation {label}")
        if history.best_epoch:
            ax.axvline(history.best_epoch, color="grey", linestyle=":", label=f"kept (epoch {history.best_epoch})")
        ax.set_title(f"({'abc'[k]}) {title}")
        ax.set_xlabel("epoch")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("U-Net training")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return atomic_write_bytes(path, buffer.getvalue())


def default_side_paths(out_path: PathLike) -> Tuple[Path, Path]:
    """History JSON and curves PNG next to the checkpoint: <stem>_history.json, <stem>_curves.png."""
    out = Path(out_path)
    return out.with_name(f"{out.stem}_history.json"), out.with_name(f"{out.stem}_curves.png")


def train(data_dir: PathLike = DEFAULT_DATA_DIR, out_path: PathLike = DEFAULT_MODEL_PATH, epochs: int = 30,
          batch_size: int = 5, lr: float = 1e-3, seed: int = 0,
          base_channels: int = SHIPPED_MODELS[DEFAULT_MODEL_NAME].base_channels, augment: bool = True,
          history_path: Optional[PathLike] = None, figure_path: Optional[PathLike] = None,
          progress: bool = True) -> TrainingHistory:
    """Train a UNet on ``data_dir``/train, keep the best validation-IoU checkpoint at ``out_path``.

    The kept epoch is the one with the highest validation IoU, ties going to the lower validation loss.

    :param data_dir: data set root with train/ and val/ (test/ optional), see the module doc.
    :param out_path: checkpoint file, written atomically whenever validation IoU improves.
    :param epochs: passes over the (augmented) training set (thesis: 30).
    :param batch_size: samples per Adam step (thesis: 5).
    :param lr: Adam learning rate (Keras default, the thesis's "adam": 1e-3).
    :param seed: seeds weights, shuffling and augmentation; the same seed and data give the same run.
    :param base_channels: UNet first-stage width (8 -> 8-16-32-64 feature maps, the thesis's); the default is the
        shipped default U-Net's, whose file is ``out_path``'s default.
    :param augment: serve the thesis's augmented versions of the training set (5 x its size).
    :param history_path, figure_path: JSON history and curves PNG (default: next to out_path, see
        default_side_paths); both rewritten atomically after every epoch.
    :param progress: show tqdm bars.
    """
    if epochs < 1 or batch_size < 1 or lr <= 0:
        raise ValueError(f"need epochs >= 1, batch_size >= 1, lr > 0; got {epochs}, {batch_size}, {lr}")
    data = Path(data_dir)
    default_history, default_figure = default_side_paths(out_path)
    history_file = Path(history_path) if history_path is not None else default_history
    figure_file = Path(figure_path) if figure_path is not None else default_figure

    seed_everything(seed)
    train_set = SegmentationDataset(data / "train", augment=augment, seed=seed)
    val_set = SegmentationDataset(data / "val", augment=False)
    if val_set.images[0].shape != train_set.images[0].shape:
        raise DatasetError(f"validation images are {val_set.images[0].shape[:2]}, training images "
                           f"{train_set.images[0].shape[:2]}")
    model = UNet(base_channels=base_channels)
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    loss_fn = nn.BCELoss()
    # A dedicated generator makes the per-epoch shuffle depend on the seed only.
    loader = DataLoader(train_set, batch_size=batch_size, shuffle=True,
                        generator=torch.Generator().manual_seed(seed))
    history = TrainingHistory()
    if progress:
        tqdm.write(f"U-Net {count_parameters(model)} parameters; {train_set.num_samples} training pairs "
                   f"({len(train_set)} with augmentation), {val_set.num_samples} validation pairs")
    epoch_bar = tqdm(range(1, epochs + 1), desc="epochs", unit="epoch", disable=not progress)
    for epoch in epoch_bar:
        train_set.set_epoch(epoch)
        train_metrics = _train_epoch(model, loader, optimizer, loss_fn, f"epoch {epoch}", progress)
        val_metrics = evaluate(model, val_set, batch_size)
        history.epoch.append(epoch)
        for split, metrics in (("train", train_metrics), ("val", val_metrics)):
            for key in ("loss", "accuracy", "iou"):
                getattr(history, f"{split}_{key}").append(float(metrics[key]))
        # Early epochs often tie at IoU 0 (nothing above 200 yet): the lower validation loss breaks the tie.
        if (val_metrics["iou"], -val_metrics["loss"]) > (history.best_val_iou, -history.best_val_loss):
            history.best_epoch = epoch
            history.best_val_iou, history.best_val_loss = float(val_metrics["iou"]), float(val_metrics["loss"])
            save_checkpoint(model, out_path, meta={
                "epoch": epoch, "val_loss": val_metrics["loss"], "val_accuracy": val_metrics["accuracy"],
                "val_iou": val_metrics["iou"], "seed": seed, "lr": lr, "batch_size": batch_size, "epochs": epochs,
                "augment": augment, "train_pairs": train_set.num_samples, "val_pairs": val_set.num_samples,
                "input_hw": list(train_set.images[0].shape[:2]), "threshold": TARGET_THRESHOLD,
                "data_dir": str(data), "torch": str(torch.__version__)})
        epoch_bar.set_postfix(loss=f"{train_metrics['loss']:.4f}", val_loss=f"{val_metrics['loss']:.4f}",
                              val_iou=f"{val_metrics['iou']:.3f}", best=history.best_epoch)
        atomic_write_json(history_file, history.to_dict(), allow_nan=False)
        plot_history(history, figure_file)

    _write_weights_manifest(data, out_path)
    if (data / "test").is_dir():
        best, _meta = load_checkpoint(out_path)
        history.test = {k: float(v) for k, v in evaluate(best, SegmentationDataset(data / "test"), batch_size).items()}
        atomic_write_json(history_file, history.to_dict(), allow_nan=False)
    return history


def _write_weights_manifest(data: Path, out_path: PathLike) -> Optional[Path]:
    """<stem>_manifest.json next to the weights: the scene seeds and appearances they were trained on (a data set
    without a manifest, e.g. a VIA-annotated one, gets none)."""
    manifest = read_manifest(data)
    if manifest is None:
        return None
    return atomic_write_json(weights_manifest_path(out_path), weights_manifest(manifest, out_path), indent=1)


def _train_epoch(model: nn.Module, loader: DataLoader, optimizer: torch.optim.Optimizer, loss_fn: nn.Module,
                 desc: str, progress: bool) -> Dict[str, float]:
    """One pass of Adam steps over ``loader``; the epoch's training loss, accuracy and IoU."""
    model.train()
    tally = _Tally()
    for images, masks in tqdm(loader, desc=desc, unit="batch", leave=False, disable=not progress):
        optimizer.zero_grad(set_to_none=True)
        probability = model(images)
        loss = loss_fn(probability, masks)
        loss.backward()
        optimizer.step()
        tally.add(probability, masks, loss.item())
    return tally.result()


def thesis_table_3_1() -> Dict[str, object]:
    """Table 3.1 from Iris_param.yaml; ValueError for an optimizer, loss or output this trainer does not implement
    (Adam on the binary cross-entropy of sigmoid probabilities, as the thesis)."""
    from drone_ml_main import params

    table = {k: params.get_param(k) for k in ("unet_buffer_size", "unet_epochs", "unet_batch_size", "unet_optimizer",
                                              "unet_loss", "unet_from_logits")}
    if (table["unet_optimizer"], table["unet_loss"], table["unet_from_logits"]) != ("adam", "binary_crossentropy",
                                                                                    False):
        raise ValueError(f"table 3.1 asks for {table['unet_optimizer']} / {table['unet_loss']} / from_logits="
                         f"{table['unet_from_logits']}; train.py implements adam / binary_crossentropy / False")
    return table


def main(argv: Optional[Sequence[str]] = None) -> None:
    """CLI of segmentation_model/model/train_model.py (see --help)."""
    parser = argparse.ArgumentParser(
        prog="train_model.py",
        description="Train the target segmentation U-Net (thesis 3.2; Adam, binary cross-entropy, batch 5, "
                    "30 epochs, brightness / gamma / flip / hue augmentation).")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA_DIR,
                        help="data set root with train/ and val/ (test/ optional), each images/imageN.png + "
                             "masks/maskN.png (default: %(default)s)")
    parser.add_argument("--unet", choices=tuple(SHIPPED_MODELS), default=DEFAULT_MODEL_NAME,
                        help="the shipped U-Net to train: its file, width and thread count are the defaults of "
                             "--out, --base-channels and --threads (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=None,
                        help="checkpoint of the best validation IoU (default: the --unet's shipped file)")
    table_3_1 = thesis_table_3_1()
    parser.add_argument("--epochs", type=int, default=table_3_1["unet_epochs"],
                        help="default: %(default)s (thesis table 3.1, Iris_param.yaml)")
    parser.add_argument("--batch-size", type=int, default=table_3_1["unet_batch_size"],
                        help="default: %(default)s (thesis table 3.1, Iris_param.yaml)")
    parser.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of weights, shuffle, augmentation (default: 0)")
    parser.add_argument("--threads", type=int, default=None,
                        help="torch CPU threads (default: the --unet's, with which the shipped file was trained)")
    parser.add_argument("--base-channels", type=int, default=None,
                        help="first-stage feature maps; x2 per stage, 4 -> max 32, 8 -> max 64 (default: the --unet's)")
    parser.add_argument("--no-augment", action="store_true", help="train on the original images only")
    parser.add_argument("--history", type=Path, default=None, help="JSON history (default: <out stem>_history.json)")
    parser.add_argument("--figure", type=Path, default=None, help="curves PNG (default: <out stem>_curves.png)")
    parser.add_argument("--split-from", type=Path, default=None, metavar="SAMPLES_DIR",
                        help="first copy SAMPLES_DIR/images + masks into DATA/train and DATA/val (refuses to "
                             "overwrite existing images)")
    parser.add_argument("--val-fraction", type=float, default=0.2,
                        help="with --split-from: share of pairs for val (default: %(default)s, thesis 11 of 55)")
    parser.add_argument("--test-fraction", type=float, default=0.0,
                        help="with --split-from: share of pairs for test (default: %(default)s)")
    args = parser.parse_args(argv)
    shipped = SHIPPED_MODELS[args.unet]
    args.out = args.out if args.out is not None else shipped.path
    args.base_channels = args.base_channels if args.base_channels is not None else shipped.base_channels
    args.threads = args.threads if args.threads is not None else shipped.train_threads
    if args.threads < 1:
        parser.error("--threads must be >= 1")
    torch.set_num_threads(args.threads)
    try:
        if args.split_from is not None:
            counts = split_dataset(args.split_from, args.data, args.val_fraction, args.test_fraction, args.seed)
            print("split " + ", ".join(f"{k}: {len(v)}" for k, v in counts.items()) + f" into {args.data}")
        history = train(args.data, args.out, epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
                        seed=args.seed, base_channels=args.base_channels, augment=not args.no_augment,
                        history_path=args.history, figure_path=args.figure)
    except (DatasetError, FileExistsError, ValueError) as exc:
        raise SystemExit(f"train_model: error: {exc}") from exc
    history_file, figure_file = default_side_paths(args.out)
    print(f"best validation IoU {history.best_val_iou:.4f} at epoch {history.best_epoch}; weights: {args.out}; "
          f"history: {args.history or history_file}; curves: {args.figure or figure_file}")
    if history.test is not None:
        print("test: " + ", ".join(f"{k} {v:.4f}" for k, v in history.test.items()))
