"""Segmentation masks from a VGG Image Annotator (VIA) export (thesis 3.2.1, gen_masks_from_json.py).

Reads the annotations of ``imageN.png`` frames and writes ``maskN.png`` for each of them: a single-channel uint8
PNG of the image's size, 255 inside any annotated region and 0 elsewhere. An image listed without regions gets an
all-zero mask (a frame with no target).

Accepted JSON layouts (VIA 2.x; VIA 1.x region dicts too):
    export:  {key: {"filename": "image0.png", "size": 1234, "regions": [region, ...], ...}, ...}
    project: {"_via_settings": ..., "_via_img_metadata": {<export layout>}, ...}
Region shapes (``region["shape_attributes"]``, pixel coordinates, x to the right, y down):
    polygon: all_points_x, all_points_y (equal-length lists, >= 3 points)
    rect:    x, y, width, height (covers columns [x, x + width) and rows [y, y + height))
    circle:  cx, cy, r
    ellipse: cx, cy, rx, ry, theta (radians, optional, default 0)

Every point that places a region (polygon vertices, rect corners, circle and ellipse centres) must lie in the
image, within EDGE_TOLERANCE pixels of its border, and a radius must not exceed the image diagonal: a region
elsewhere comes from another image or a broken export, and is refused with its image and region index rather
than clipped away unnoticed (and huge coordinates would overflow OpenCV's 32-bit pixel positions).

Everything is checked before the first mask is written, so a bad export never leaves a half-written masks folder.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import cv2
import numpy as np


PathLike = Union[str, os.PathLike]

MASK_VALUE: int = 255
#: Pixels a placing point may lie beyond the image border: VIA rounds canvas clicks to whole pixels, so a click
#: on the border can land just outside.
EDGE_TOLERANCE: float = 1.0
_IMAGE_NAME = re.compile(r"^image(\d+)\.[A-Za-z0-9]+$")
_REQUIRED_KEYS: Dict[str, Tuple[str, ...]] = {
    "polygon": ("all_points_x", "all_points_y"),
    "rect": ("x", "y", "width", "height"),
    "circle": ("cx", "cy", "r"),
    "ellipse": ("cx", "cy", "rx", "ry"),
}


class ViaMaskError(ValueError):
    """An annotation that cannot be turned into a mask.

    :param message: what is wrong.
    :param filename: image file name in the export, when the problem belongs to one image.
    :param region_index: index of the region in that image's region list, when it belongs to one region.
    """

    def __init__(self, message: str, filename: Optional[str] = None, region_index: Optional[int] = None) -> None:
        where = ""
        if filename is not None:
            where = f"{filename}: " if region_index is None else f"{filename} region {region_index}: "
        super().__init__(where + message)
        self.filename = filename
        self.region_index = region_index


class MissingImageError(ViaMaskError):
    """An image named in the export is not in the images folder."""


@dataclass(frozen=True)
class Region:
    """One annotated region, already validated: ``shape`` and its float parameters (see the module doc)."""

    shape: str
    params: Mapping[str, Any]


@dataclass
class ImageAnnotation:
    """The regions of one image of the export."""

    filename: str
    regions: List[Region] = field(default_factory=list)


def mask_name(image_filename: str) -> str:
    """``imageN.<ext>`` -> ``maskN.png``; ViaMaskError for other names (training pairs images and masks by N)."""
    match = _IMAGE_NAME.match(Path(image_filename).name)
    if match is None:
        raise ViaMaskError("image names must be imageN.png (N = snapshot number) so the mask can be named maskN.png",
                           filename=image_filename)
    return f"mask{match.group(1)}.png"


def _number(value: Any, what: str, filename: str, index: int) -> float:
    # bool is an int subclass in Python; a true/false coordinate is an export bug, not 1/0.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ViaMaskError(f"{what} must be a finite number, got {_short(value)}", filename, index)
    try:
        number = float(value)  # a JSON integer of hundreds of digits does not fit a float
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ViaMaskError(f"{what} must be a finite number, got {_short(value)}", filename, index)
    return number


def _short(value: Any, limit: int = 40) -> str:
    """repr(value), cut to ``limit`` characters so one bad value does not flood the error line."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def parse_region(region: Any, filename: str, index: int) -> Region:
    """Validate one VIA region dict; ViaMaskError naming ``filename`` and ``index`` when it cannot be read."""
    if not isinstance(region, dict) or not isinstance(region.get("shape_attributes"), dict):
        raise ViaMaskError("region has no shape_attributes object", filename, index)
    attrs = region["shape_attributes"]
    shape = attrs.get("name")
    if shape not in _REQUIRED_KEYS:
        raise ViaMaskError(f"unknown region shape {shape!r}; supported: {', '.join(_REQUIRED_KEYS)}",
                           filename, index)
    missing = [k for k in _REQUIRED_KEYS[shape] if k not in attrs]
    if missing:
        raise ViaMaskError(f"{shape} region lacks {', '.join(missing)}", filename, index)
    if shape == "polygon":
        xs, ys = attrs["all_points_x"], attrs["all_points_y"]
        if not isinstance(xs, list) or not isinstance(ys, list):
            raise ViaMaskError("polygon all_points_x and all_points_y must be lists", filename, index)
        if len(xs) != len(ys):
            raise ViaMaskError(f"polygon has {len(xs)} x and {len(ys)} y coordinates", filename, index)
        if len(xs) < 3:
            raise ViaMaskError(f"polygon needs at least 3 points, got {len(xs)}", filename, index)
        points = [(_number(x, f"all_points_x[{i}]", filename, index), _number(y, f"all_points_y[{i}]", filename, index))
                  for i, (x, y) in enumerate(zip(xs, ys))]
        return Region("polygon", {"points": points})
    params = {k: _number(attrs[k], k, filename, index) for k in _REQUIRED_KEYS[shape]}
    if shape == "ellipse":
        params["theta"] = _number(attrs.get("theta", 0.0), "theta", filename, index)
    sizes = {"rect": ("width", "height"), "circle": ("r",), "ellipse": ("rx", "ry")}[shape]
    negative = [k for k in sizes if params[k] < 0]
    if negative:
        raise ViaMaskError(f"{shape} {', '.join(negative)} must not be negative", filename, index)
    return Region(shape, params)


def parse_via_json(data: Any) -> List[ImageAnnotation]:
    """The per-image annotations of a loaded VIA export or project (see the module doc for the layouts)."""
    if isinstance(data, dict) and "_via_img_metadata" in data:
        data = data["_via_img_metadata"]
    if not isinstance(data, dict):
        raise ViaMaskError("VIA JSON must be an object of image entries (or a project with _via_img_metadata)")
    annotations: List[ImageAnnotation] = []
    seen: Dict[str, str] = {}
    for key, entry in data.items():
        if not isinstance(entry, dict) or not isinstance(entry.get("filename"), str) or not entry["filename"]:
            raise ViaMaskError(f"entry {key!r} has no filename")
        filename = entry["filename"]
        if filename in seen:
            raise ViaMaskError(f"listed twice (entries {seen[filename]!r} and {key!r})", filename)
        seen[filename] = key
        regions = entry.get("regions", [])
        if isinstance(regions, dict):  # VIA 1.x: {"0": region, "1": region, ...}
            regions = [regions[k] for k in sorted(regions, key=lambda k: int(k) if str(k).isdigit() else k)]
        if not isinstance(regions, list):
            raise ViaMaskError("regions must be a list", filename)
        annotations.append(ImageAnnotation(filename, [parse_region(r, filename, i) for i, r in enumerate(regions)]))
    return annotations


def load_via_json(path: PathLike) -> List[ImageAnnotation]:
    """parse_via_json of a file; ViaMaskError (with the path) for a file that is not JSON (or not UTF-8)."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            data = json.load(f)
    except json.JSONDecodeError as exc:
        raise ViaMaskError(f"{path} is not valid JSON: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ViaMaskError(f"{path} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except RecursionError:
        raise ViaMaskError(f"{path} nests JSON too deeply to be a VIA export") from None
    return parse_via_json(data)


def _outside(region: Region, height: int, width: int) -> Optional[str]:
    """Why ``region`` does not lie on an H x W image (see the module doc), or None when it does."""
    p, tol = region.params, EDGE_TOLERANCE

    def off(x: float, y: float) -> bool:
        return not (-tol <= x <= width + tol and -tol <= y <= height + tol)

    image = f"the {width} x {height} image"
    if region.shape == "polygon":
        for i, (x, y) in enumerate(p["points"]):
            if off(x, y):
                return f"polygon point {i} ({x:g}, {y:g}) is outside {image}"
        return None
    if region.shape == "rect":
        corner = (p["x"] + p["width"], p["y"] + p["height"])
        for x, y in ((p["x"], p["y"]), corner):
            if off(x, y):
                return f"rect corner ({x:g}, {y:g}) is outside {image}"
        return None
    if off(p["cx"], p["cy"]):
        return f"{region.shape} centre ({p['cx']:g}, {p['cy']:g}) is outside {image}"
    radii = [p["r"]] if region.shape == "circle" else [p["rx"], p["ry"]]
    if max(radii) > math.hypot(width, height):
        return f"{region.shape} radius {max(radii):g} exceeds the diagonal of {image}"
    return None


def rasterize(regions: Sequence[Region], height: int, width: int, filename: Optional[str] = None) -> np.ndarray:
    """An H x W uint8 mask, MASK_VALUE (255) inside any of ``regions``, 0 elsewhere; parts outside are clipped.

    :param filename: the image the regions belong to, named by the ViaMaskError raised for a region that does
        not lie on the image (see the module doc).
    """
    for index, region in enumerate(regions):
        reason = _outside(region, height, width)
        if reason is not None:
            raise ViaMaskError(reason, filename, index)
    mask = np.zeros((height, width), dtype=np.uint8)
    for region in regions:
        p = region.params
        if region.shape == "polygon":
            pts = np.round(np.asarray(p["points"], dtype=np.float64)).astype(np.int32).reshape(-1, 1, 2)
            cv2.fillPoly(mask, [pts], MASK_VALUE)
        elif region.shape == "rect":
            x0, y0 = int(round(p["x"])), int(round(p["y"]))
            x1, y1 = int(round(p["x"] + p["width"])), int(round(p["y"] + p["height"]))
            mask[max(y0, 0):max(y1, 0), max(x0, 0):max(x1, 0)] = MASK_VALUE
        elif region.shape == "circle":
            center = (int(round(p["cx"])), int(round(p["cy"])))
            cv2.circle(mask, center, int(round(p["r"])), MASK_VALUE, thickness=cv2.FILLED)
        else:  # ellipse
            center = (int(round(p["cx"])), int(round(p["cy"])))
            axes = (int(round(p["rx"])), int(round(p["ry"])))
            cv2.ellipse(mask, center, axes, math.degrees(p["theta"]), 0, 360, MASK_VALUE, thickness=cv2.FILLED)
    return mask


def generate_masks(via_json: PathLike, images_dir: PathLike, masks_dir: PathLike) -> List[Path]:
    """Write maskN.png in ``masks_dir`` (created if needed) for every imageN.png annotated in ``via_json``.

    :return: the written mask paths, in export order.
    Raises ViaMaskError for an unreadable region or image name or a region that does not lie on its image, and
    MissingImageError for an image the export names that ``images_dir`` lacks (or OpenCV cannot read); nothing
    is written then.
    """
    images = Path(images_dir)
    plan: List[Tuple[Path, np.ndarray]] = []
    for annotation in load_via_json(via_json):
        name = mask_name(annotation.filename)
        image_path = images / annotation.filename
        if not image_path.is_file():
            raise MissingImageError(f"image not found in {images}", annotation.filename)
        image = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise MissingImageError(f"OpenCV cannot read {image_path}", annotation.filename)
        mask = rasterize(annotation.regions, image.shape[0], image.shape[1], annotation.filename)
        plan.append((Path(masks_dir) / name, mask))
    if plan:
        Path(masks_dir).mkdir(parents=True, exist_ok=True)
    for path, mask in plan:
        if not cv2.imwrite(str(path), mask):
            raise OSError(f"could not write {path}")
    return [path for path, _ in plan]


def main(argv: Optional[Sequence[str]] = None) -> None:
    """CLI: ``gen_masks_from_json.py VIA_JSON IMAGES_DIR MASKS_DIR``."""
    parser = argparse.ArgumentParser(
        prog="gen_masks_from_json.py",
        description="Write maskN.png (255 = target) for every imageN.png annotated in a VGG Image Annotator "
                    "JSON export (thesis 3.2.1).")
    parser.add_argument("via_json", metavar="VIA_JSON", help="VIA 2.x JSON export or project file")
    parser.add_argument("images_dir", metavar="IMAGES_DIR", help="folder of the annotated imageN.png files")
    parser.add_argument("masks_dir", metavar="MASKS_DIR", help="output folder for maskN.png (created if missing)")
    args = parser.parse_args(argv)
    try:
        written = generate_masks(args.via_json, args.images_dir, args.masks_dir)
    except ViaMaskError as exc:
        # A region or image error names the image; say which export it is in, too.
        where = f"{args.via_json}: " if exc.filename is not None else ""
        sys.exit(f"gen_masks_from_json: error: {where}{exc}")
    except OSError as exc:
        sys.exit(f"gen_masks_from_json: error: {exc}")
    print(f"wrote {len(written)} masks to {args.masks_dir}")
