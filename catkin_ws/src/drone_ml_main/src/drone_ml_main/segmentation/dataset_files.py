"""The simulator-labelled data set on disk: its layout, the split writer and the staged replacement of a data set.
Needs no simulator (the planner and renderer that fill it are :mod:`drone_ml_main.segmentation.sim_dataset`)::

    <out>/train/images/imageN.png  <out>/train/masks/maskN.png   (N = 0, 1, ...)
    <out>/val/...                  <out>/test/...
    <out>/manifest.json

Images are the BGR frames exactly as the camera gives them (168 rows x 112 columns); masks are 255 where a pixel shows
a target cube and 0 elsewhere (shadows, trees and terrain are 0). The layout is the one
:mod:`drone_ml_main.segmentation.train` reads; the manifest's name and format and its readers are
:mod:`drone_ml_main.segmentation.manifest`'s.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Dict, List, Sequence, Tuple, Union

import cv2
import numpy as np

from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.segmentation.manifest import MANIFEST_NAME


PathLike = Union[str, os.PathLike]

SPLITS: Tuple[str, ...] = ("train", "val", "test")
# where `make dataset` writes the data set and training reads it: a run output, under runs/ (ignored by git), never
# in the source tree (relative: to the folder the command runs in, the checkout for the Make targets)
DEFAULT_DATASET_DIR: Path = Path("runs") / "segmentation_dataset"
IMAGES_DIR: str = "images"
MASKS_DIR: str = "masks"


def image_path(n: int) -> str:
    """Frame ``n``'s image, relative to its split's folder."""
    return f"{IMAGES_DIR}/image{n}.png"


def mask_path(n: int) -> str:
    """Frame ``n``'s mask, relative to its split's folder."""
    return f"{MASKS_DIR}/mask{n}.png"


def write_png(path: Path, image: np.ndarray) -> None:
    """Write ``image`` as a PNG; OSError when OpenCV cannot (it only returns False)."""
    if not cv2.imwrite(str(path), image):
        raise OSError(f"OpenCV could not write {path}")


class SplitWriter:
    """Writes the frames of one split into ``split_dir``/images and /masks and collects the split's manifest."""

    def __init__(self, split_dir: PathLike) -> None:
        """:param split_dir: the split's folder (created with its images/ and masks/)."""
        self.root = Path(split_dir)
        (self.root / IMAGES_DIR).mkdir(parents=True, exist_ok=True)
        (self.root / MASKS_DIR).mkdir(parents=True, exist_ok=True)
        self.scenes: List[Dict[str, object]] = []
        self.frames: List[Dict[str, object]] = []

    def add_scene(self, scene: Dict[str, object]) -> None:
        """Record a scene of the split (its ``scene_seed`` and what the renderer says about it)."""
        self.scenes.append(scene)

    def add_frame(self, n: int, bgr: np.ndarray, mask: np.ndarray, fields: Dict[str, object]) -> None:
        """Write frame ``n``'s image and mask and record it: index, file names, then ``fields`` in their order."""
        write_png(self.root / image_path(n), bgr)
        write_png(self.root / mask_path(n), mask)
        self.frames.append({"index": n, "image": image_path(n), "mask": mask_path(n), **fields})

    def manifest(self, count: int) -> Dict[str, object]:
        """The split's part of the manifest: frame count, scene seeds, scenes and frames."""
        return {"count": count, "scene_seeds": [s["scene_seed"] for s in self.scenes], "scenes": self.scenes,
                "frames": self.frames}


def split_summary(frames_: Sequence[Dict[str, object]]) -> Dict[str, object]:
    """Frames per kind, frames without a target, the visible-targets histogram and the rejected draws kept."""
    kinds: Dict[str, int] = {}
    for f in frames_:
        kinds[str(f["kind"])] = kinds.get(str(f["kind"]), 0) + 1
    visible = [int(f["visible_targets"]) for f in frames_]
    return {"kinds": dict(sorted(kinds.items())),
            "frames_without_target": sum(1 for v in visible if v == 0),
            "visible_targets_histogram": {str(n): visible.count(n) for n in range(max(visible, default=0) + 1)},
            "rejected_draws_kept": sum(1 for f in frames_ if not f["accepted"])}


def is_nonempty(path: Path) -> bool:
    """Whether ``path`` is a file or a folder with something in it."""
    return path.exists() and (not path.is_dir() or any(path.iterdir()))


def check_out_dir(out: Path, force: bool) -> None:
    """FileExistsError when ``out`` is a file, or a non-empty folder and not ``force``."""
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out} exists and is not a folder")
    if is_nonempty(out) and not force:
        raise FileExistsError(f"{out} is not empty; pass --force to replace its data set, or pick another --out")


def publish(staging: Path, out: Path, manifest: Dict[str, object], force: bool) -> None:
    """Move the staged splits of ``manifest`` into ``out``, the manifest last, so that an interrupted run leaves no
    half data set. ``force``: ``out``'s train/, val/, test/ and manifest.json are replaced first (anything else in it
    is left alone)."""
    out.mkdir(parents=True, exist_ok=True)
    for split in SPLITS:
        if force and (out / split).exists():
            shutil.rmtree(out / split)
    if force:
        (out / MANIFEST_NAME).unlink(missing_ok=True)
    for split in manifest["splits"]:  # type: ignore[union-attr]
        os.replace(staging / split, out / split)
    atomic_write_json(out / MANIFEST_NAME, manifest, indent=1)
