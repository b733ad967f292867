"""Thesis table 2.1 has one home, Iris_param.yaml: the simulator's cameras and the control node's thesis mount agree
with it (the simulator package does not read drone_ml_main's catalogue, so this test ties the two)."""
import math

import pytest

from drone_ml_main import params
from drone_ml_main.perception.projection import TABLE_2_1_MOUNT
from uav_common import frames
from uav_sim_bridge.cameras import DOWNWARD, FRONTAL


@pytest.mark.parametrize("name,spec", [("frontal", FRONTAL), ("downward", DOWNWARD)])
def test_the_simulated_cameras_are_table_2_1(name: str, spec) -> None:
    assert [spec.width, spec.height] == params.get_param(f"{name}_camera_size")
    assert spec.rate_hz == params.get_float(f"{name}_camera_rate")
    assert spec.hfov_deg == params.get_float(f"{name}_camera_hfov")
    assert tuple(spec.mount_xyz) == params.get_vec3(f"{name}_camera_xyz")
    assert spec.mount_pitch_down_deg == params.get_vec3(f"{name}_camera_rpy")[1]


def test_the_control_node_mount_and_rate_are_table_2_1() -> None:
    assert TABLE_2_1_MOUNT.translation == params.get_vec3("frontal_camera_xyz")
    assert TABLE_2_1_MOUNT.rotation == pytest.approx(frames.camera_mount_quat(55.0))
    assert params.get_float("actuatecomm_rate") == params.get_float("frontal_camera_rate")
    assert math.isclose(1.0 / FRONTAL.rate_hz, 0.1)
