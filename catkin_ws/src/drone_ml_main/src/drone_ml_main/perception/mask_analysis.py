"""Topological mask analysis (thesis 4.1): target centroids from a U-Net mask, and the contoured image (4.1.3).

The mask is binarised (pixel > ``threshold`` is the 1-component), its outer borders are found with OpenCV's
implementation of Suzuki and Abe's border following (``cv2.findContours``, ``RETR_EXTERNAL``: one border per
target, holes ignored) and each centroid comes from the border's moments (m10/m00, m01/m00).

``pixel_coord``: (max_targets, 2) float array, row i = one target, columns j = ``[u, v]`` = [column, row] of the
centroid in pixels (OpenCV's (x, y) point order; pixel centres at integer coordinates, sub-pixel values). Rows are
sorted by border area, largest first (the enumeration has no meaning downstream: targ_LOC re-enumerates targets);
free rows are ``[-1, -1]``. With more than ``max_targets`` borders the largest ones are kept.
"""
from __future__ import annotations

from typing import List, Optional, Tuple

import cv2
import numpy as np

PIXEL_COORD_FREE: float = -1.0
"""Marker of a free pixel_coord row (both coordinates)."""

CONTOUR_COLOUR_BGR: Tuple[int, int, int] = (0, 255, 0)
CENTROID_COLOUR_BGR: Tuple[int, int, int] = (0, 0, 255)


def _binary(mask_uint8: np.ndarray, threshold: int) -> np.ndarray:
    mask = np.asarray(mask_uint8)
    if mask.ndim == 3 and mask.shape[2] == 1:
        mask = mask[:, :, 0]
    if mask.ndim != 2:
        raise ValueError(f"mask must be a single-channel (H, W) image, got shape {mask.shape}")
    if mask.dtype != np.uint8:
        raise TypeError(f"mask must be uint8, got {mask.dtype}")
    _, binary = cv2.threshold(mask, int(threshold), 1, cv2.THRESH_BINARY)
    return binary


def target_contours(mask_uint8: np.ndarray, threshold: int = 200, max_targets: int = 5,
                    min_area_px: float = 4.0) -> List[Tuple[np.ndarray, Tuple[float, float]]]:
    """Outer borders of the targets with their centroids (u, v) in pixels, largest area first.

    Borders whose enclosed area (m00, px^2, the polygon through the border pixel centres: a 3 x 3 blob has 4) is
    under ``min_area_px`` are dropped as segmentation speckle; with ``min_area_px <= 0`` a zero-area border (a
    one-pixel-wide blob) gets the mean of its points as centroid.
    """
    if max_targets < 0:
        raise ValueError(f"max_targets must be >= 0, got {max_targets}")
    contours, _ = cv2.findContours(_binary(mask_uint8, threshold), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    found: List[Tuple[float, np.ndarray, Tuple[float, float]]] = []
    for contour in contours:
        m = cv2.moments(contour)
        area = float(m["m00"])
        if area < min_area_px:
            continue
        if area > 0.0:
            centroid = (m["m10"] / area, m["m01"] / area)
        else:
            pts = contour.reshape(-1, 2).astype(float)
            centroid = (float(pts[:, 0].mean()), float(pts[:, 1].mean()))
        found.append((area, contour, centroid))
    found.sort(key=lambda item: -item[0])  # stable: equal areas keep OpenCV's raster order
    return [(contour, centroid) for _, contour, centroid in found[:max_targets]]


def pixel_coord_from_mask(mask_uint8: np.ndarray, threshold: int = 200, max_targets: int = 5,
                          min_area_px: float = 4.0) -> np.ndarray:
    """pixel_coord (max_targets, 2) of a uint8 (H, W) mask: ``[u, v]`` centroids, free rows ``[-1, -1]``."""
    pixel_coord = np.full((max_targets, 2), PIXEL_COORD_FREE)
    for i, (_, centroid) in enumerate(target_contours(mask_uint8, threshold, max_targets, min_area_px)):
        pixel_coord[i] = centroid
    return pixel_coord


def valid_pixel_rows(pixel_coord: np.ndarray) -> np.ndarray:
    """Boolean mask of the pixel_coord rows that hold a centroid (not ``[-1, -1]``)."""
    pc = np.asarray(pixel_coord, dtype=float).reshape(-1, 2)
    return ~np.logical_and(pc[:, 0] == PIXEL_COORD_FREE, pc[:, 1] == PIXEL_COORD_FREE)


def contour_image(bgr: np.ndarray, mask: np.ndarray, threshold: int = 200, max_targets: int = 5,
                  min_area_px: float = 4.0, thickness: int = 1,
                  contours: Optional[List[Tuple[np.ndarray, Tuple[float, float]]]] = None) -> np.ndarray:
    """Copy of the (H, W, 3) uint8 BGR image with the target borders (green) and centroids (red) drawn (4.1.3).

    ``contours`` (from :func:`target_contours`) avoids analysing the mask twice when the caller already did.
    """
    image = np.asarray(bgr)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"bgr must be a uint8 (H, W, 3) image, got {image.dtype} {image.shape}")
    if np.asarray(mask).shape[:2] != image.shape[:2]:
        raise ValueError(f"mask shape {np.asarray(mask).shape} does not match image shape {image.shape}")
    found = contours if contours is not None else target_contours(mask, threshold, max_targets, min_area_px)
    out = image.copy()
    cv2.drawContours(out, [c for c, _ in found], -1, CONTOUR_COLOUR_BGR, thickness)
    for _, (u, v) in found:
        cv2.circle(out, (int(round(u)), int(round(v))), 2, CENTROID_COLOUR_BGR, -1)
    return out
