"""Bad input files get one clear error naming the file and what is wrong: U-Net weights (truncated, garbage,
damaged, non-finite, unreadable, a folder), the parameter catalogue (yaml syntax, duplicate, unknown or missing
keys, values of the wrong kind), VIA exports (regions off the image, absurd coordinates, undecodable files)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from drone_ml_main import params
from drone_ml_main.segmentation.unet import CheckpointError, UNet, load_checkpoint, load_model, save_checkpoint
from drone_ml_main.segmentation.via_masks import EDGE_TOLERANCE, ViaMaskError, generate_masks


SCRIPT = Path(__file__).resolve().parents[1] / "segmentation_model" / "gen_masks_from_json.py"
H, W = 30, 40  # rows, columns of the VIA test images


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text and "Traceback" not in text, text
    return text


# --- U-Net weights --------------------------------------------------------------------------------------------

@pytest.fixture
def weights(tmp_path: Path) -> Path:
    torch.manual_seed(0)
    return save_checkpoint(UNet(base_channels=2), tmp_path / "good.pt")


@pytest.mark.parametrize("cut", [0.5, 0.9, 10])
def test_truncated_weights_name_the_file(tmp_path: Path, weights: Path, cut: float) -> None:
    data = weights.read_bytes()
    size = int(len(data) * cut) if cut < 1 else int(cut)
    bad = tmp_path / "truncated.pt"
    bad.write_bytes(data[:size])
    with pytest.raises(CheckpointError, match="corrupt or truncated U-Net weights") as info:
        load_model(bad)
    assert str(bad) in _one_line(info.value) and "make train-segmentation" in str(info.value)
    assert info.value.__cause__ is None and info.value.__suppress_context__  # the torch error is summarised


@pytest.mark.parametrize("content", [b"", b"not a checkpoint\n", bytes(range(256)) * 8])
def test_garbage_weights_name_the_file(tmp_path: Path, content: bytes) -> None:
    bad = tmp_path / "garbage.pt"
    bad.write_bytes(content)
    with pytest.raises(ValueError, match="garbage.pt: corrupt or truncated") as info:
        load_checkpoint(bad)
    assert isinstance(info.value, CheckpointError)
    _one_line(info.value)


def test_damaged_checkpoint_contents(tmp_path: Path, weights: Path) -> None:
    payload = torch.load(weights, weights_only=True)
    payload["config"]["base_channels"] = 8  # weights of a 2-channel net for an 8-channel one
    torch.save(payload, tmp_path / "shapes.pt")
    with pytest.raises(CheckpointError, match=r"shapes.pt: damaged U-Net checkpoint \(RuntimeError: .*size mismatch"):
        load_model(tmp_path / "shapes.pt")
    payload["config"] = {"channels": 2}
    torch.save(payload, tmp_path / "config.pt")
    with pytest.raises(CheckpointError, match="config.pt: damaged U-Net checkpoint .*channels"):
        load_model(tmp_path / "config.pt")


def test_non_finite_weights_refused(tmp_path: Path, weights: Path) -> None:
    payload = torch.load(weights, weights_only=True)
    first = next(iter(payload["state_dict"]))
    payload["state_dict"][first].view(-1)[0] = float("nan")
    torch.save(payload, tmp_path / "nan.pt")
    with pytest.raises(CheckpointError, match="nan.pt: the U-Net weights hold NaN or infinite values"):
        load_model(tmp_path / "nan.pt")
    assert load_model(weights).base_channels == 2  # the good file still loads


def test_unreadable_weights_are_named_as_unreadable_not_corrupt(tmp_path: Path, weights: Path) -> None:
    weights.chmod(0)
    # root reads any file: the load runs as nobody then (who cannot even enter pytest's tmp folder: also unreadable)
    as_nobody = (lambda: os.setuid(65534)) if os.geteuid() == 0 else None
    code = ("import sys\nfrom drone_ml_main.segmentation.unet import load_model\ntry:\n    load_model(sys.argv[1])\n"
            "except ValueError as exc:\n    print(type(exc).__name__, exc)\n")
    out = subprocess.run([sys.executable, "-c", code, str(weights)], capture_output=True, text=True, timeout=120,
                         preexec_fn=as_nobody, env=dict(os.environ, HOME=str(tmp_path)))
    assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
    assert out.stdout.strip() == f"CheckpointError {weights}: cannot read the U-Net weights file (Permission denied)"


def test_a_folder_is_no_weights_file(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError) as info:
        load_model(tmp_path)
    assert _one_line(info.value) == f"{tmp_path} is a folder, not a U-Net weights file"
    with pytest.raises(FileNotFoundError, match=f"no U-Net weights at {tmp_path}/none.pt: train the segmentation"):
        load_model(tmp_path / "none.pt")


# --- parameter catalogue ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("text,where,what", [
    ("cct: 7.0\nstart_point: [0, 0\nyaw_lim: 15\n", "line 3 column 8", "expected ',' or ']'"),
    ("cct: 7.0\n  yaw_lim: 15.0\n", "line 2 column 10", "mapping values are not allowed"),
    ("cct: 7.0\nyaw_lim: 15.0\ncct: 8.0\n", "line 3 column 1", "key 'cct' given twice (first on line 1)"),
    ("reward:\n  constant: 1\n  constant: 2\n", "line 3 column 3", "key 'constant' given twice"),
    ("cct: !!python/object/apply:os.system [echo]\n", "line 1 column 6", "could not determine a constructor"),
])
def test_yaml_errors_name_file_and_line(tmp_path: Path, text: str, where: str, what: str) -> None:
    f = tmp_path / "Iris_param.yaml"
    f.write_text(text)
    with pytest.raises(params.ParamFileError) as info:
        params.load_params(f)
    message = _one_line(info.value)
    assert message.startswith(f"parameter file {f} {where}: invalid yaml: "), message
    assert what in message and isinstance(info.value, ValueError)


@pytest.mark.parametrize("content,what", [
    (b"- 1\n- 2\n", "is not a yaml mapping of name: value (got list)"),
    (b"", "is not a yaml mapping of name: value (got NoneType)"),
    (b"cct: \xff\xfe\n", ": not UTF-8 text (byte 5"),
])
def test_catalogue_that_is_no_mapping(tmp_path: Path, content: bytes, what: str) -> None:
    f = tmp_path / "p.yaml"
    f.write_bytes(content)
    with pytest.raises(params.ParamFileError, match="mapping|UTF-8") as info:
        params.load_params(f)
    assert _one_line(info.value).startswith(f"parameter file {f}") and what in str(info.value)


def test_unknown_key_names_the_catalogue_file(tmp_path: Path) -> None:
    with pytest.raises(KeyError) as info:
        params.get_param("linvel_cnst")
    message = _one_line(info.value)
    assert message.startswith(f"unknown drone_ml_main parameter 'linvel_cnst' (not in {params.DEFAULT_PARAM_PATH}); "
                              "did you mean 'linvel_const', "), message
    f = tmp_path / "mine.yaml"
    f.write_text("cct: 9.5\n")
    with pytest.raises(params.UnknownParamError, match=f"'yaw_lim' \\(not in {f}\\)$"):
        params.get_float("yaw_lim", params.load_params(f))
    with pytest.raises(params.UnknownParamError, match=r"'cct' \(not in the given parameter dict\)"):
        params.get_param("cct", {"other": 1})


def test_shipped_catalogue_has_no_duplicate_key() -> None:
    catalogue = params.load_params()  # the duplicate check runs on the real file too
    assert catalogue.source == params.DEFAULT_PARAM_PATH and catalogue["cct"] == 7.0


def _line(f: Path, key: str) -> int:
    return next(n for n, line in enumerate(f.read_text().splitlines(), 1) if line.startswith(f"{key}:"))


def _catalogue(tmp_path: Path, edit) -> Path:
    f = tmp_path / "Iris_param.yaml"
    f.write_text(edit(params.DEFAULT_PARAM_PATH.read_text(encoding="utf-8")), encoding="utf-8")
    return f


@pytest.mark.parametrize("old,new,what", [
    ("\ncct: 7.0 ", "\n#cct: 7.0 ", "missing 'cct' (every key of Iris_param.yaml is required)"),
    ("yaw_lim: 15.0", "yaw_lim: true", "'yaw_lim' is True, expected a number > 0"),
    ("p_alt: 3.0", "p_alt: -3.0", "'p_alt' is -3.0, expected a number >= 0"),
    ("nst_eval: 10 ", "nst_eval: 2.5 ", "'nst_eval' is 2.5, expected an integer >= 1"),
    ("start_point: [0.0, 0.0, 2.5]", "start_point: [0.0, 2.5]", "'start_point' is [0.0, 2.5], expected a list of 3"),
    ("frontal_camera_size: [112, 168]", "frontal_camera_size: [112, -1]", "expected [width, height], integers >= 1"),
    ("unet_from_logits: false", "unet_from_logits: 0", "'unet_from_logits' is 0, expected true or false"),
    ("agent: dqn ", "agent: '' ", "'agent' is '', expected a non-empty string"),
    ("  constant: 250.0", "  constant: many", "'reward_all_target_reached' is {'constant': 'many'"),
    ("x_min: -2.0 ", "x_min: 30.0 ", "'x_min' (30.0) is not below 'x_max' (22.0)"),
])
def test_catalogue_with_a_missing_key_or_a_bad_value(tmp_path: Path, old: str, new: str, what: str) -> None:
    f = _catalogue(tmp_path, lambda text: text.replace(old, new))
    with pytest.raises(params.ParamFileError) as info:
        params.check_catalogue(params.load_params(f))
    message = _one_line(info.value)
    assert message.startswith(f"parameter file {f}: ") and what in message, message


def test_every_problem_of_a_catalogue_in_one_line(tmp_path: Path) -> None:
    f = _catalogue(tmp_path, lambda text: text.replace("\ncct: 7.0 ", "\n#").replace("h_avg_des: 3.5", "h_avg_des: x"))
    with pytest.raises(params.ParamFileError) as info:
        params.check_catalogue(params.load_params(f))
    assert _one_line(info.value) == (f"parameter file {f}: missing 'cct' (every key of Iris_param.yaml is required); "
                                     f"line {_line(f, 'h_avg_des')}: 'h_avg_des' is 'x', expected a number > 0")


@pytest.fixture
def fresh_catalogue():
    params._default_catalogue.cache_clear()
    yield
    params._default_catalogue.cache_clear()  # monkeypatch has put the package path back by now


def test_a_broken_package_catalogue_stops_its_first_reader(tmp_path: Path, monkeypatch, fresh_catalogue) -> None:
    """The nodes read it through get_param at start-up: a ValueError there is their one-line exit 2."""
    f = _catalogue(tmp_path, lambda text: text.replace("cct: 7.0", "cct: seven"))
    monkeypatch.setattr(params, "DEFAULT_PARAM_PATH", f)
    with pytest.raises(params.ParamFileError, match=f"^parameter file {f}: line {_line(f, 'cct')}: 'cct' is 'seven', "):
        params.get_param("yaw_lim")  # any key: the whole catalogue is checked on its first read


def test_the_schema_is_the_shipped_catalogue() -> None:
    catalogue = params.load_params()
    assert set(params.SCHEMA) == set(catalogue)
    params.check_catalogue(catalogue)


# --- VIA exports ------------------------------------------------------------------------------------------------

@pytest.fixture
def images_dir(tmp_path: Path) -> Path:
    folder = tmp_path / "images"
    folder.mkdir()
    assert cv2.imwrite(str(folder / "image0.png"), np.zeros((H, W, 3), dtype=np.uint8))
    return folder


def _export(tmp_path: Path, *shapes: dict) -> Path:
    regions = [{"shape_attributes": s, "region_attributes": {}} for s in shapes]
    path = tmp_path / "export.json"
    path.write_text(json.dumps({"image0.png1": {"filename": "image0.png", "size": 1, "regions": regions}}))
    return path


GOOD = {"name": "rect", "x": 2, "y": 2, "width": 5, "height": 5}


@pytest.mark.parametrize("shape,reason", [
    ({"name": "polygon", "all_points_x": [1, 1e300, 5], "all_points_y": [1, 5, 9]},
     r"polygon point 1 \(1e\+300, 5\) is outside the 40 x 30 image"),
    ({"name": "polygon", "all_points_x": [1, 3, 5], "all_points_y": [1, -50, 9]}, r"polygon point 1 \(3, -50\)"),
    ({"name": "rect", "x": 10, "y": 10, "width": 1e12, "height": 3}, r"rect corner \(1e\+12, 13\) is outside"),
    ({"name": "rect", "x": -9e15, "y": 0, "width": 3, "height": 3}, r"rect corner \(-9e\+15, 0\) is outside"),
    ({"name": "circle", "cx": 5e9, "cy": 5, "r": 2}, r"circle centre \(5e\+09, 5\) is outside"),
    ({"name": "circle", "cx": 5, "cy": 5, "r": 1e9}, "circle radius 1e\\+09 exceeds the diagonal"),
    ({"name": "ellipse", "cx": 5, "cy": 5, "rx": 2, "ry": 1e20, "theta": 0.3}, "ellipse radius 1e\\+20 exceeds"),
])
def test_region_off_the_image_refused(tmp_path: Path, images_dir: Path, shape: dict, reason: str) -> None:
    export = _export(tmp_path, GOOD, shape)
    with pytest.raises(ViaMaskError, match=reason) as info:
        generate_masks(export, images_dir, tmp_path / "masks")
    assert (info.value.filename, info.value.region_index) == ("image0.png", 1)
    assert _one_line(info.value).startswith("image0.png region 1: ")
    assert not (tmp_path / "masks").exists()  # nothing written


def test_region_on_the_border_is_kept(tmp_path: Path, images_dir: Path) -> None:
    edge = EDGE_TOLERANCE
    shapes = [{"name": "polygon", "all_points_x": [-edge, W + edge, W], "all_points_y": [0, 0, H + edge]},
              {"name": "rect", "x": 0, "y": 0, "width": W, "height": H},
              {"name": "circle", "cx": W, "cy": H, "r": 45}]  # reaches beyond the image: clipped
    (path,) = generate_masks(_export(tmp_path, *shapes), images_dir, tmp_path / "masks")
    assert (cv2.imread(str(path), cv2.IMREAD_UNCHANGED) == 255).all()


@pytest.mark.parametrize("value", ["10" + "0" * 400, "true", "null"])
def test_absurd_coordinate_values_refused(tmp_path: Path, images_dir: Path, value: str) -> None:
    # a JSON integer of 400 digits overflows a float: it must be an error, not an OverflowError traceback
    path = tmp_path / "export.json"
    path.write_text('{"k": {"filename": "image0.png", "regions": [{"shape_attributes": '
                    '{"name": "circle", "cx": %s, "cy": 3, "r": 2}}]}}' % value)
    with pytest.raises(ViaMaskError, match=r"image0.png region 0: cx must be a finite number, got "):
        generate_masks(path, images_dir, tmp_path / "masks")


def test_undecodable_export_files(tmp_path: Path, images_dir: Path) -> None:
    latin = tmp_path / "latin.json"
    latin.write_bytes(b'{"k": {"filename": "image0.png", "note": "\xe9t\xe9"}}')
    with pytest.raises(ViaMaskError, match="latin.json is not UTF-8 text"):
        generate_masks(latin, images_dir, tmp_path / "masks")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(ViaMaskError, match="deep.json nests JSON too deeply"):
        generate_masks(deep, images_dir, tmp_path / "masks")


def test_cli_refusal_is_one_line_naming_export_image_and_region(tmp_path: Path, images_dir: Path) -> None:
    export = _export(tmp_path, {"name": "polygon", "all_points_x": [1, 2, 3e30], "all_points_y": [1, 2, 3]})
    out = subprocess.run([sys.executable, str(SCRIPT), str(export), str(images_dir), str(tmp_path / "masks")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and "Traceback" not in out.stderr, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"gen_masks_from_json: error: {export}: image0.png region 0: "), lines
    assert "polygon point 2 (3e+30, 3) is outside the 40 x 30 image" in lines[0]
