"""Snapshot helpers: file numbering (never overwrite)."""
import cv2
import numpy as np

from drone_ml_main.nodes.take_snapshots import next_free_index, save_snapshot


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
