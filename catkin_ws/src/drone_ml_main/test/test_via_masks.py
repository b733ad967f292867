"""VIA export -> maskN.png (thesis 3.2.1, gen_masks_from_json.py): pixel-exact masks and clear errors."""
import copy
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from drone_ml_main.segmentation.via_masks import (MissingImageError, ViaMaskError, generate_masks, mask_name,
                                                  parse_via_json)


FIXTURE = Path(__file__).resolve().parent / "fixtures" / "via" / "via_export.json"
SCRIPT = Path(__file__).resolve().parents[1] / "segmentation_model" / "gen_masks_from_json.py"
H, W = 30, 40  # rows, columns of the generated images


@pytest.fixture
def images_dir(tmp_path: Path) -> Path:
    """image0..2.png, 30 x 40 BGR noise (the masks depend on the JSON only, the image gives the size)."""
    folder = tmp_path / "images"
    folder.mkdir()
    rng = np.random.default_rng(0)
    for n in range(3):
        assert cv2.imwrite(str(folder / f"image{n}.png"), rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    return folder


def _read(path: Path) -> np.ndarray:
    mask = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert mask is not None and mask.dtype == np.uint8 and mask.shape == (H, W)
    return mask


def _write_json(tmp_path: Path, data: object) -> Path:
    path = tmp_path / "export.json"
    path.write_text(json.dumps(data))
    return path


def test_masks_pixel_exact(tmp_path: Path, images_dir: Path) -> None:
    written = generate_masks(FIXTURE, images_dir, tmp_path / "masks")
    assert [p.name for p in written] == ["mask0.png", "mask1.png", "mask2.png"]

    polygon = _read(tmp_path / "masks" / "mask0.png")  # triangle (2,2) (30,2) (2,25), x = column
    assert set(np.unique(polygon)) == {0, 255}
    for row, col in [(2, 2), (2, 30), (25, 2), (5, 5), (10, 10)]:
        assert polygon[row, col] == 255, (row, col)
    for row, col in [(1, 2), (2, 31), (20, 25), (29, 39), (0, 0)]:
        assert polygon[row, col] == 0, (row, col)

    rect = _read(tmp_path / "masks" / "mask1.png")  # x 10, y 8, 6 wide, 4 high: columns 10..15, rows 8..11
    expected = np.zeros((H, W), dtype=np.uint8)
    expected[8:12, 10:16] = 255
    assert np.array_equal(rect, expected)

    assert not _read(tmp_path / "masks" / "mask2.png").any()  # listed without regions: no target


def test_project_file_wrapper_gives_same_masks(tmp_path: Path, images_dir: Path) -> None:
    export = json.loads(FIXTURE.read_text())
    project = {"_via_settings": {"ui": {}}, "_via_img_metadata": export, "_via_attributes": {}}
    generate_masks(_write_json(tmp_path, project), images_dir, tmp_path / "a")
    generate_masks(FIXTURE, images_dir, tmp_path / "b")
    for n in range(3):
        assert np.array_equal(_read(tmp_path / "a" / f"mask{n}.png"), _read(tmp_path / "b" / f"mask{n}.png"))


@pytest.mark.parametrize("attrs,reason", [
    ({"name": "polyline", "all_points_x": [1, 2], "all_points_y": [1, 2]}, "unknown region shape 'polyline'"),
    ({"name": "polygon", "all_points_x": [1, 5, 9], "all_points_y": [1, 5]}, "3 x and 2 y coordinates"),
    ({"name": "polygon", "all_points_y": [1, 5, 9]}, "lacks all_points_x"),
    ({"name": "rect", "x": 1, "y": "two", "width": 3, "height": 3}, "y must be a finite number"),
])
def test_bad_region_names_file_and_index(tmp_path: Path, images_dir: Path, attrs: dict, reason: str) -> None:
    export = json.loads(FIXTURE.read_text())
    regions = export["image1.png3456"]["regions"]
    regions.append({"shape_attributes": attrs, "region_attributes": {}})
    with pytest.raises(ViaMaskError, match=reason) as info:
        generate_masks(_write_json(tmp_path, export), images_dir, tmp_path / "masks")
    assert (info.value.filename, info.value.region_index) == ("image1.png", 1)
    assert "image1.png region 1" in str(info.value)
    assert not (tmp_path / "masks").exists()  # checked before anything is written


def test_missing_image(tmp_path: Path, images_dir: Path) -> None:
    (images_dir / "image2.png").unlink()
    with pytest.raises(MissingImageError, match="image2.png: image not found") as info:
        generate_masks(FIXTURE, images_dir, tmp_path / "masks")
    assert info.value.filename == "image2.png" and info.value.region_index is None
    assert not (tmp_path / "masks").exists()


def test_other_shapes_and_region_dicts() -> None:
    data = {"k": {"filename": "image7.png", "regions": {
        "1": {"shape_attributes": {"name": "ellipse", "cx": 5, "cy": 5, "rx": 3, "ry": 2, "theta": 0.5}},
        "0": {"shape_attributes": {"name": "circle", "cx": 20, "cy": 10, "r": 4}}}}}
    (annotation,) = parse_via_json(copy.deepcopy(data))
    assert [r.shape for r in annotation.regions] == ["circle", "ellipse"]
    assert mask_name("image7.png") == "mask7.png"
    with pytest.raises(ViaMaskError, match="imageN.png"):
        mask_name("frame.png")


def test_cli_by_path(tmp_path: Path, images_dir: Path) -> None:
    out = subprocess.run([sys.executable, str(SCRIPT), str(FIXTURE), str(images_dir), str(tmp_path / "masks")],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    assert "wrote 3 masks" in out.stdout
    assert _read(tmp_path / "masks" / "mask1.png")[9, 12] == 255

    (images_dir / "image0.png").unlink()
    out = subprocess.run([sys.executable, str(SCRIPT), str(FIXTURE), str(images_dir), str(tmp_path / "m2")],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 1 and "image0.png: image not found" in out.stderr
