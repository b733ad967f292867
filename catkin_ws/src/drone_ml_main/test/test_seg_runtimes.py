"""The U-Net on ONNX Runtime (segmentation.runtimes) against torch, the reference: the same target pixels on fresh
frames of unseen scenes for both shipped U-Nets, the uint8 masks at most one level apart, and clear refusals."""
from typing import List, Tuple

import numpy as np
import pytest

from drone_ml_main.segmentation.runtimes import RUNTIMES, OnnxUNet, UnetRuntimeError
from drone_ml_main.segmentation.unet import (SHIPPED_MODELS, TARGET_THRESHOLD, binary_mask, load_inference_model,
                                             predict_mask)

pytest.importorskip("onnxruntime", reason="onnxruntime is in requirements.txt: make setup installs it")
pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def frames(fresh: Tuple[List[np.ndarray], List[np.ndarray], dict]) -> List[np.ndarray]:
    """The fresh frames of unseen scenes (conftest.py), images only."""
    return fresh[0]


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_onnxruntime_finds_the_target_pixels_torch_finds(frames: List[np.ndarray], name: str) -> None:
    reference = load_inference_model(name, runtime="torch")[0]
    onnx = load_inference_model(name, runtime="onnxruntime")[0]
    assert isinstance(onnx, OnnxUNet) and onnx.base_channels == reference.base_channels
    targets = 0
    for k, frame in enumerate(frames):
        want, got = predict_mask(reference, frame), predict_mask(onnx, frame)
        assert got.dtype == np.uint8 and got.shape == want.shape
        level = int(np.abs(want.astype(int) - got.astype(int)).max())
        assert level <= 1, f"{name} frame {k}: masks {level} levels apart (float32 rounding moves at most one)"
        differ = int((binary_mask(want, TARGET_THRESHOLD) != binary_mask(got, TARGET_THRESHOLD)).sum())
        assert differ == 0, f"{name} frame {k}: {differ} target pixels differ between torch and onnxruntime"
        targets += int(binary_mask(want).sum())
    assert targets > 0, "no target pixel in the fresh frames: the comparison would show nothing"


def test_an_unknown_runtime_or_input_is_refused() -> None:
    assert RUNTIMES == ("torch", "onnxruntime")
    with pytest.raises(UnetRuntimeError, match="unknown unet runtime 'tensorrt'.*torch, onnxruntime"):
        load_inference_model("small", runtime="tensorrt")
    onnx = load_inference_model("small", runtime="onnxruntime")[0]
    with pytest.raises(ValueError, match="H x W x 3"):
        predict_mask(onnx, np.zeros((168, 112), dtype=np.uint8))
    with pytest.raises(ValueError):
        predict_mask(onnx, np.zeros((170, 112, 3), dtype=np.uint8))  # not a multiple of 8: UNet.check_input's rule


def test_the_evaluation_compares_the_runtimes_on_the_same_frames(frames: List[np.ndarray]) -> None:
    from drone_ml_main.segmentation.evaluate import compare_runtimes

    report = compare_runtimes("small", frames[:3], rounds=1, calls=5)
    assert report["frames"] == 3 and set(report["ms_per_frame"]) == set(RUNTIMES)
    assert report["agreement_with_torch"]["torch"] == {"target_pixels_differing": 0, "frames_differing": 0,
                                                       "max_mask_level_difference": 0}
    assert report["agreement_with_torch"]["onnxruntime"]["target_pixels_differing"] == 0
    assert report["speedup_over_torch"]["torch"] == 1.0 and report["ms_per_frame"]["onnxruntime"] > 0


def test_a_mission_runs_the_u_net_on_the_mission_runtime_unless_told() -> None:
    """mission.launch's unet_runtime default and the nodes' ~unet_runtime default are runtimes.MISSION_RUNTIME."""
    import xml.etree.ElementTree as ET

    from drone_ml_main.params import PACKAGE_DIR
    from drone_ml_main.segmentation.runtimes import MISSION_RUNTIME

    launch = ET.parse(PACKAGE_DIR / "launch" / "mission.launch").getroot()
    default = [a.get("default") for a in launch.iter("arg") if a.get("name") == "unet_runtime"]
    assert default == [MISSION_RUNTIME] and MISSION_RUNTIME in RUNTIMES
