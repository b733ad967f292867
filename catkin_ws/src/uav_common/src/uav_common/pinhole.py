"""The pinhole camera of the simulator's depth cameras: the ray through each pixel and the organised cloud of a depth
image (REP-103 optical frame: x right, y down, z forward), the one home of that arithmetic.

The simulator builds its PointCloud2 with :func:`organised_points` from the intrinsics it publishes in camera_info
(K = [fx 0 cx; 0 fy cy; 0 0 1], float64), so a subscriber that takes the depth image (32FC1, m, NaN = no return) and
camera_info rebuilds the very same points, bit for bit: the ray grid is (pixel index - c) / f in float64, stored as
float32, and each point is that ray times the float32 depth (x, y) and the depth itself (z). Receiving the 74 KiB
depth image instead of the 221 KiB cloud of the frontal camera is the saving.
"""
from __future__ import annotations

import functools
from typing import Sequence, Tuple

import numpy as np

Intrinsics = Tuple[float, float, float, float]  # fx, fy, cx, cy (pixels; pixel centres at integer coordinates)


def intrinsics_from_k(k: Sequence[float]) -> Intrinsics:
    """(fx, fy, cx, cy) of a row-major 3x3 camera matrix (sensor_msgs/CameraInfo.K).

    :raises ValueError: not nine numbers, a skewed matrix, or a focal length that is not positive.
    """
    values = [float(x) for x in k]
    if len(values) != 9:
        raise ValueError(f"camera matrix K has {len(values)} numbers, not 9")
    fx, skew, cx, _, fy, cy = values[:6]
    if skew != 0.0 or values[3] != 0.0 or values[6:] != [0.0, 0.0, 1.0]:
        raise ValueError(f"camera matrix K {values} is not a pinhole [fx 0 cx; 0 fy cy; 0 0 1]")
    if not (fx > 0.0 and fy > 0.0):
        raise ValueError(f"camera matrix K has focal lengths fx={fx}, fy={fy}: both must be > 0")
    return fx, fy, cx, cy


@functools.lru_cache(maxsize=16)
def ray_grid(width: int, height: int, intrinsics: Intrinsics) -> Tuple[np.ndarray, np.ndarray]:
    """Per-pixel (x/z, y/z) of the optical ray through each pixel centre: two read-only (height, width) float32
    arrays (cached: shared between calls)."""
    fx, fy, cx, cy = intrinsics
    u = (np.arange(width, dtype=np.float64) - cx) / fx
    v = (np.arange(height, dtype=np.float64) - cy) / fy
    xs, ys = (a.astype(np.float32) for a in np.meshgrid(u, v))
    xs.setflags(write=False)
    ys.setflags(write=False)
    return xs, ys


def organised_points(depth_m: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """(H, W, 3) float32 points (m) in the optical frame from an (H, W) z-depth image, NaN where the depth is NaN.

    Row-major like the image: point [v, u] belongs to pixel (u, v) (an organised cloud of height H, width W).
    """
    if depth_m.ndim != 2:
        raise ValueError(f"expected an H x W depth image, got shape {depth_m.shape}")
    height, width = depth_m.shape
    xs, ys = ray_grid(width, height, tuple(float(x) for x in intrinsics))
    z = depth_m.astype(np.float32, copy=False)
    return np.stack((xs * z, ys * z, z), axis=-1)
