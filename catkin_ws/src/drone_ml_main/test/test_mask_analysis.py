"""Topological mask analysis (thesis 4.1): pixel_coord centroids, [-1, -1] fill, more than 5 blobs, contours."""
import cv2
import numpy as np
import pytest

from drone_ml_main.perception.mask_analysis import (contour_image, pixel_coord_from_mask, target_contours,
                                                    valid_pixel_rows)


H, W = 168, 112  # frontal camera, table 2.1


def blank() -> np.ndarray:
    return np.zeros((H, W), dtype=np.uint8)


def test_centroids_of_drawn_blobs_are_column_row():
    mask = blank()
    mask[20:31, 10:41] = 255                  # 31 x 11 rectangle: centre u = 25, v = 25
    cv2.circle(mask, (80, 120), 9, 255, -1)   # disk centred at u = 80, v = 120
    pc = pixel_coord_from_mask(mask)
    assert pc.shape == (5, 2)
    np.testing.assert_allclose(pc[0], [25.0, 25.0], atol=0.5)   # the larger blob first
    np.testing.assert_allclose(pc[1], [80.0, 120.0], atol=0.5)
    np.testing.assert_array_equal(pc[2:], -1.0)
    assert valid_pixel_rows(pc).tolist() == [True, True, False, False, False]


def test_empty_mask_gives_all_free_rows():
    np.testing.assert_array_equal(pixel_coord_from_mask(blank()), np.full((5, 2), -1.0))


def test_threshold_and_speckle():
    mask = blank()
    mask[10:20, 10:20] = 150     # under the 200 threshold: background
    mask[50:60, 50:60] = 255
    mask[100, 100] = 255         # single pixel: under min_area_px
    pc = pixel_coord_from_mask(mask)
    np.testing.assert_allclose(pc[0], [54.5, 54.5], atol=0.5)
    assert valid_pixel_rows(pc).sum() == 1
    assert valid_pixel_rows(pixel_coord_from_mask(mask, threshold=100)).sum() == 2


def test_more_than_five_blobs_keeps_the_five_largest():
    mask = blank()
    sizes = [3, 9, 5, 11, 7, 4, 8]  # half-sides; blobs on a column, well apart
    for i, s in enumerate(sizes):
        v = 12 + 22 * i
        mask[v - s // 2: v + s // 2 + 1, 20:20 + 2 * s] = 255
    pc = pixel_coord_from_mask(mask)
    assert valid_pixel_rows(pc).all()
    kept_rows = sorted(int(round((v - 12) / 22)) for v in pc[:, 1])
    assert kept_rows == sorted(np.argsort(sizes)[-5:].tolist())
    areas = [cv2.contourArea(c) for c, _ in target_contours(mask)]
    assert areas == sorted(areas, reverse=True)


def test_hole_in_a_blob_is_one_target():
    mask = blank()
    mask[40:80, 30:70] = 255
    mask[55:65, 45:55] = 0
    pc = pixel_coord_from_mask(mask)
    assert valid_pixel_rows(pc).sum() == 1
    np.testing.assert_allclose(pc[0], [49.5, 59.5], atol=0.5)


def test_contour_image_draws_on_a_copy():
    bgr = np.full((H, W, 3), 40, dtype=np.uint8)
    mask = blank()
    mask[60:90, 30:60] = 255
    out = contour_image(bgr, mask)
    assert out.shape == bgr.shape and out.dtype == np.uint8
    assert np.all(bgr == 40)
    assert tuple(out[60, 45]) == (0, 255, 0)   # border pixel in green
    assert tuple(out[75, 45]) == (0, 0, 255)   # centroid (44.5, 74.5) rounds here, in red


def test_bad_masks_rejected():
    with pytest.raises(TypeError):
        pixel_coord_from_mask(np.zeros((H, W), dtype=np.float32))
    with pytest.raises(ValueError):
        pixel_coord_from_mask(np.zeros((H, W, 3), dtype=np.uint8))
    with pytest.raises(ValueError):
        contour_image(np.zeros((H, W, 3), dtype=np.uint8), np.zeros((10, 10), dtype=np.uint8))


def test_small_blobs_and_one_pixel_wide_lines():
    mask = blank()
    mask[5:8, 5:8] = 255      # 3 x 3: border polygon area 4 px^2, kept by the default min_area_px
    mask[100, 30:36] = 255    # one pixel wide: zero area, kept only with min_area_px <= 0
    pc = pixel_coord_from_mask(mask)
    assert valid_pixel_rows(pc).sum() == 1
    np.testing.assert_allclose(pc[0], [6.0, 6.0])
    pc0 = pixel_coord_from_mask(mask, min_area_px=0.0)
    assert valid_pixel_rows(pc0).sum() == 2
    np.testing.assert_allclose(pc0[1], [32.5, 100.0])
