"""Manifests of the simulator-labelled data set and of the U-Net weights trained on it; needs no simulator.

``<data>/manifest.json`` (written by :mod:`drone_ml_main.segmentation.dataset`) records how a data set was rendered;
``<stem>_manifest.json`` next to a weights file records which scene seeds and appearance presets those weights have
seen. Training, evaluation and the shipped-weights checks read and write them; they live here, apart from the
renderer, so that training runs on a machine without pybullet or uav_sim_bridge.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Dict, Optional, Tuple, Union

from uav_common.appearances import APPEARANCE_NAMES


PathLike = Union[str, os.PathLike]

MANIFEST_NAME: str = "manifest.json"
MANIFEST_FORMAT: str = "drone_ml_main.seg_dataset/1"

#: Thesis settings: one look. The shipped weights train on every preset but LEFT_OUT_APPEARANCE, which
#: make eval-segmentation then measures as a look the U-Net has never seen.
DEFAULT_APPEARANCES: Tuple[str, ...] = ("default",)
LEFT_OUT_APPEARANCE: str = "camera"


def _read_json(path: Path) -> Optional[Dict[str, object]]:
    """The JSON object in ``path``, None when there is no such file."""
    if not path.is_file():
        return None
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def read_manifest(data_dir: PathLike) -> Optional[Dict[str, object]]:
    """The manifest of a generated data set, None when ``data_dir`` has none (e.g. a VIA-annotated set)."""
    return _read_json(Path(data_dir) / MANIFEST_NAME)


def weights_manifest_path(weights: PathLike) -> Path:
    """The manifest next to a weights file: <stem>_manifest.json."""
    w = Path(weights)
    return w.with_name(f"{w.stem}_manifest.json")


def weights_manifest(data_manifest: Dict[str, object], weights: PathLike) -> Dict[str, object]:
    """What a U-Net trained on a data set has seen: its scene seeds per split and its appearance presets.

    :param data_manifest: the data set's manifest (read_manifest). :param weights: the weights file it describes.
    """
    splits: Dict[str, Dict[str, object]] = data_manifest.get("splits", {})  # type: ignore[assignment]
    looks = list(data_manifest.get("appearances", DEFAULT_APPEARANCES))  # type: ignore[arg-type]
    unseen = [a for a in APPEARANCE_NAMES if a not in looks]
    return {"weights": Path(weights).name, "dataset_format": data_manifest.get("format"),
            "dataset_seed": data_manifest.get("seed"), "appearances": looks, "unseen_appearances": unseen,
            "left_out_appearance": unseen[0] if len(unseen) == 1 else None,
            "scene_seeds": {split: list(part.get("scene_seeds", [])) for split, part in splits.items()}}


def read_weights_manifest(weights: PathLike) -> Optional[Dict[str, object]]:
    """The manifest shipped with ``weights`` (weights_manifest), None when there is none."""
    return _read_json(weights_manifest_path(weights))
