"""numpy <-> sensor_msgs Image / PointCloud2 (uav_common.sensor_messages): bgr8 / rgb8, row padding, list data,
clear errors for anything else, organised clouds."""
import numpy as np
import pytest
from sensor_msgs.msg import Image

from uav_common.sensor_messages import (bgr_image, cloud_to_array, image_to_bgr, image_to_mono8, mono8_image,
                                        organised_cloud)


def _frame(h=4, w=5, seed=0):
    return np.random.default_rng(seed).integers(0, 256, size=(h, w, 3), dtype=np.uint8)


def test_image_round_trip():
    bgr = _frame(6, 7, seed=3)
    msg = bgr_image(bgr, 0.0, "depth_camera_frontal")
    assert (msg.encoding, msg.height, msg.width, msg.step) == ("bgr8", 6, 7, 21)
    out = image_to_bgr(msg)
    assert out.dtype == np.uint8 and out.shape == (6, 7, 3)
    assert np.array_equal(out, bgr)


def test_image_with_row_padding_and_list_data():
    bgr = _frame(3, 2, seed=4)
    rows = [list(bgr[r].reshape(-1)) + [0, 0] for r in range(3)]  # step = 2 * 3 + 2
    msg = Image(height=3, width=2, encoding="bgr8", step=8, data=[v for row in rows for v in row])
    assert np.array_equal(image_to_bgr(msg), bgr)


def test_rgb8_converted_to_bgr():
    bgr = _frame(2, 2, seed=5)
    msg = Image(height=2, width=2, encoding="rgb8", step=6, data=bgr[:, :, ::-1].tobytes())
    assert np.array_equal(image_to_bgr(msg), bgr)


def test_wrong_encoding_error():
    msg = Image(height=2, width=2, encoding="32FC1", step=8, data=bytes(16))
    with pytest.raises(ValueError, match="unsupported image encoding '32FC1'"):
        image_to_bgr(msg)


@pytest.mark.parametrize("height,width,step,size,reason", [
    (2, 2, 6, 11, "needs 12"),
    (2, 2, 5, 12, "shorter than"),
    (0, 2, 6, 0, "empty image"),
])
def test_wrong_size_error(height, width, step, size, reason):
    msg = Image(height=height, width=width, encoding="bgr8", step=step, data=bytes(size))
    with pytest.raises(ValueError, match=reason):
        image_to_bgr(msg)


def test_mono8_with_row_padding_and_its_errors():
    mask = np.array([[1, 2, 3], [4, 5, 6]], dtype=np.uint8)
    padded = Image(height=2, width=3, encoding="mono8", step=4, data=list(b"\x01\x02\x03\x00\x04\x05\x06\x00"))
    np.testing.assert_array_equal(image_to_mono8(padded), mask)
    with pytest.raises(ValueError, match="expected mono8"):
        image_to_mono8(bgr_image(np.zeros((2, 2, 3), dtype=np.uint8), 0.0, "cam"))
    with pytest.raises(ValueError, match="needs 8"):
        image_to_mono8(Image(height=2, width=3, encoding="mono8", step=4, data=bytes(7)))


def test_bgr_image_rejects_bad_arrays():
    with pytest.raises(ValueError):
        bgr_image(np.zeros((2, 2), dtype=np.uint8), 0.0, "cam")
    with pytest.raises(ValueError):
        bgr_image(np.zeros((2, 2, 3), dtype=np.float32), 0.0, "cam")


def test_mono8_and_cloud_round_trip():
    mask = np.arange(6, dtype=np.uint8).reshape(2, 3)
    msg = mono8_image(mask, 2.5, "cam")
    assert (msg.encoding, msg.step, msg.header.stamp.to_sec()) == ("mono8", 3, 2.5)
    np.testing.assert_array_equal(image_to_mono8(msg), mask)
    pts = np.random.default_rng(1).normal(size=(2, 3, 3)).astype(np.float32)
    pts[0, 1] = np.nan
    back = cloud_to_array(organised_cloud(pts, 1.0, "cam"))
    np.testing.assert_array_equal(back, pts)
