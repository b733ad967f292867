"""Snapshot helpers: file numbering (never overwrite) and Image <-> BGR conversion."""
import cv2
import numpy as np
import pytest
from sensor_msgs.msg import Image

from drone_ml_main.snapshots import bgr_to_image_msg, image_msg_to_bgr, next_free_index, save_snapshot


def _frame(h=4, w=5, seed=0):
    return np.random.default_rng(seed).integers(0, 256, size=(h, w, 3), dtype=np.uint8)


def test_next_free_index_empty_and_missing(tmp_path):
    assert next_free_index(tmp_path) == 0
    assert next_free_index(tmp_path / "not_there") == 0


def test_next_free_index_after_highest(tmp_path):
    for name in ["image0.png", "image3.png", "image12.png", "image7.jpg", "mask20.png", "image.png",
                 "imageX.png", "image5.png.bak"]:
        (tmp_path / name).write_bytes(b"x")
    assert next_free_index(tmp_path) == 13


def test_save_snapshot_never_overwrites(tmp_path):
    (tmp_path / "image0.png").write_bytes(b"keep me")
    first = save_snapshot(_frame(seed=1), tmp_path)
    second = save_snapshot(_frame(seed=2), tmp_path)
    assert (first.name, second.name) == ("image1.png", "image2.png")
    assert (tmp_path / "image0.png").read_bytes() == b"keep me"
    assert np.array_equal(cv2.imread(str(first)), _frame(seed=1))
    assert np.array_equal(cv2.imread(str(second)), _frame(seed=2))


def test_save_snapshot_creates_folder(tmp_path):
    path = save_snapshot(_frame(), tmp_path / "samples" / "images")
    assert path == tmp_path / "samples" / "images" / "image0.png"


def test_image_round_trip():
    bgr = _frame(6, 7, seed=3)
    msg = bgr_to_image_msg(bgr, "depth_camera_frontal")
    assert (msg.encoding, msg.height, msg.width, msg.step) == ("bgr8", 6, 7, 21)
    out = image_msg_to_bgr(msg)
    assert out.dtype == np.uint8 and out.shape == (6, 7, 3)
    assert np.array_equal(out, bgr)


def test_image_with_row_padding_and_list_data():
    bgr = _frame(3, 2, seed=4)
    rows = [list(bgr[r].reshape(-1)) + [0, 0] for r in range(3)]  # step = 2 * 3 + 2
    msg = Image(height=3, width=2, encoding="bgr8", step=8, data=[v for row in rows for v in row])
    assert np.array_equal(image_msg_to_bgr(msg), bgr)


def test_rgb8_converted_to_bgr():
    bgr = _frame(2, 2, seed=5)
    msg = Image(height=2, width=2, encoding="rgb8", step=6, data=bgr[:, :, ::-1].tobytes())
    assert np.array_equal(image_msg_to_bgr(msg), bgr)


def test_wrong_encoding_error():
    msg = Image(height=2, width=2, encoding="32FC1", step=8, data=bytes(16))
    with pytest.raises(ValueError, match="unsupported image encoding '32FC1'"):
        image_msg_to_bgr(msg)


@pytest.mark.parametrize("height,width,step,size,reason", [
    (2, 2, 6, 11, "needs 12"),
    (2, 2, 5, 12, "shorter than"),
    (0, 2, 6, 0, "empty image"),
])
def test_wrong_size_error(height, width, step, size, reason):
    msg = Image(height=height, width=width, encoding="bgr8", step=step, data=bytes(size))
    with pytest.raises(ValueError, match=reason):
        image_msg_to_bgr(msg)


def test_bgr_to_image_msg_rejects_bad_arrays():
    with pytest.raises(ValueError):
        bgr_to_image_msg(np.zeros((2, 2), dtype=np.uint8))
    with pytest.raises(ValueError):
        bgr_to_image_msg(np.zeros((2, 2, 3), dtype=np.float32))
