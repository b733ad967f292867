"""uav_common.pinhole: camera matrices read strictly, the ray grid cached read-only, points from depth."""
import math

import numpy as np
import pytest

from uav_common import pinhole


def test_a_pinhole_camera_matrix_gives_its_intrinsics_and_anything_else_is_refused() -> None:
    assert pinhole.intrinsics_from_k([50.0, 0, 56.0, 0, 50.0, 83.0, 0, 0, 1]) == (50.0, 50.0, 56.0, 83.0)
    for bad, why in (([1.0] * 8, "not 9"), ([50.0, 1.0, 56.0, 0, 50.0, 83.0, 0, 0, 1], "not a pinhole"),
                     ([0.0, 0, 56.0, 0, 50.0, 83.0, 0, 0, 1], "must be > 0")):
        with pytest.raises(ValueError, match=why):
            pinhole.intrinsics_from_k(bad)


def test_points_are_the_ray_through_each_pixel_times_its_depth() -> None:
    depth = np.full((4, 6), 2.0, dtype=np.float32)
    depth[1, 2] = np.nan
    points = pinhole.organised_points(depth, (3.0, 3.0, 3.0, 1.0))
    assert points.shape == (4, 6, 3) and points.dtype == np.float32
    assert points[0, 0].tolist() == pytest.approx([2.0 * (0 - 3.0) / 3.0, 2.0 * (0 - 1.0) / 3.0, 2.0])
    assert points[1, 3].tolist() == pytest.approx([0.0, 0.0, 2.0])  # the principal point looks straight ahead
    assert all(math.isnan(c) for c in points[1, 2])
    xs, _ys = pinhole.ray_grid(6, 4, (3.0, 3.0, 3.0, 1.0))
    assert not xs.flags.writeable, "the cached grid is shared: it must not be writable"
    with pytest.raises(ValueError, match="H x W depth"):
        pinhole.organised_points(np.zeros((4, 6, 1), dtype=np.float32), (3.0, 3.0, 3.0, 1.0))
