"""Pixels -> local frame (thesis 4.2.1), PID_state columns and store_index (thesis 5.1.1)."""
import math

import numpy as np
import pytest

from drone_ml_main.perception.projection import pid_state_from_points, store_index, targets_local_from_cloud
from uav_common import frames


H, W = 168, 112
U0, V0 = 56, 84          # the pixel the synthetic target sits on
PITCH = math.radians(55.0)
MOUNT = np.array([0.1, 0.0, 0.0])


def cloud_with(points) -> np.ndarray:
    """All-NaN organised cloud with the given {(u, v): optical point}."""
    cloud = np.full((H, W, 3), np.nan, dtype=np.float32)
    for (u, v), p in points.items():
        cloud[v, u] = p
    return cloud


def pixel_coord(*uv) -> np.ndarray:
    pc = np.full((5, 2), -1.0)
    for i, (u, v) in enumerate(uv):
        pc[i] = (u, v)
    return pc


def expected_base_link(p_opt) -> np.ndarray:
    """Optical point -> base_link written out by hand (independent of frames.camera_mount_quat)."""
    x_right = np.array([0.0, -1.0, 0.0])
    y_down = np.array([-math.sin(PITCH), 0.0, -math.cos(PITCH)])
    z_view = np.array([math.cos(PITCH), 0.0, -math.sin(PITCH)])
    return MOUNT + p_opt[0] * x_right + p_opt[1] * y_down + p_opt[2] * z_view


def test_point_on_the_optical_axis_level_uav():
    r = 4.0
    uav = (2.0, 3.0, 3.5)
    local, cam = targets_local_from_cloud(pixel_coord((U0, V0)), cloud_with({(U0, V0): (0.0, 0.0, r)}),
                                          uav, frames.IDENTITY_QUAT)
    assert local.shape == (1, 2) and cam.shape == (1, 3)
    np.testing.assert_allclose(local[0], [2.0 + 0.1 + r * math.cos(PITCH), 3.0], atol=1e-6)
    np.testing.assert_allclose(cam[0], [0.0, 0.0, r], atol=1e-6)


def test_yawed_uav_rotates_the_target_in_the_map():
    r = 4.0
    q = frames.quat_from_euler(0.0, 0.0, math.radians(90.0))  # facing north (+y)
    local, _ = targets_local_from_cloud(pixel_coord((U0, V0)), cloud_with({(U0, V0): (0.0, 0.0, r)}),
                                        (2.0, 3.0, 3.5), q)
    np.testing.assert_allclose(local[0], [2.0, 3.0 + 0.1 + r * math.cos(PITCH)], atol=1e-6)


def test_general_point_matches_the_hand_written_mount():
    p = np.array([1.0, 0.5, 3.0])  # right and down in the image
    yaw = math.radians(30.0)
    q = frames.quat_from_euler(0.0, 0.0, yaw)
    uav = np.array([5.0, -2.0, 3.0])
    local, _ = targets_local_from_cloud(pixel_coord((10, 20)), cloud_with({(10, 20): p}), uav, q)
    base = expected_base_link(p)
    c, s = math.cos(yaw), math.sin(yaw)
    expected = uav[:2] + [c * base[0] - s * base[1], s * base[0] + c * base[1]]
    np.testing.assert_allclose(local[0], expected, atol=1e-6)
    # Right in the image is -y (right) in the body: at yaw 0 the map y decreases.
    local0, _ = targets_local_from_cloud(pixel_coord((10, 20)), cloud_with({(10, 20): (1.0, 0.0, 3.0)}),
                                         (0.0, 0.0, 3.0), frames.IDENTITY_QUAT)
    assert local0[0, 1] == pytest.approx(-1.0)


def test_pitched_uav_adds_to_the_mount_pitch():
    r = 3.0
    q = frames.quat_from_euler(0.0, math.radians(10.0), 0.0)  # nose down 10 deg
    local, _ = targets_local_from_cloud(pixel_coord((U0, V0)), cloud_with({(U0, V0): (0.0, 0.0, r)}),
                                        (0.0, 0.0, 3.5), q)
    x = 0.1 * math.cos(math.radians(10.0)) + r * math.cos(math.radians(65.0))
    np.testing.assert_allclose(local[0], [x, 0.0], atol=1e-6)


def test_nan_at_the_centroid_uses_the_window_median():
    pts = {(U0 + 1, V0): (0.0, 0.0, 4.0), (U0 - 1, V0 + 1): (0.2, 0.0, 4.2), (U0, V0 - 2): (0.1, 0.1, 4.1)}
    local, cam = targets_local_from_cloud(pixel_coord((U0 + 0.2, V0 - 0.3)), cloud_with(pts),
                                          (0.0, 0.0, 3.5), frames.IDENTITY_QUAT)
    np.testing.assert_allclose(cam[0], [0.1, 0.0, 4.1], atol=1e-6)
    assert local.shape == (1, 2)


def test_target_without_any_return_is_left_out_and_order_is_kept():
    cloud = cloud_with({(10, 10): (0.0, 0.0, 5.0), (90, 150): (0.5, 0.0, 2.0)})
    local, cam = targets_local_from_cloud(pixel_coord((90, 150), (50, 50), (10, 10)), cloud,
                                          (0.0, 0.0, 3.5), frames.IDENTITY_QUAT)
    assert local.shape == (2, 2)
    np.testing.assert_allclose(cam[:, 2], [2.0, 5.0], atol=1e-6)


def test_no_valid_centroid_gives_empty_arrays():
    local, cam = targets_local_from_cloud(np.full((5, 2), -1.0), cloud_with({}), (0, 0, 3), frames.IDENTITY_QUAT)
    assert local.shape == (0, 2) and cam.shape == (0, 3)


def test_pid_state_columns_are_y_cam_x_cam_distance():
    pid = pid_state_from_points([[1.0, 2.0, 2.0], [-0.5, 1.6, 0.0]])
    np.testing.assert_allclose(pid, [[2.0, 1.0, 3.0], [1.6, -0.5, math.hypot(0.5, 1.6)]])
    assert pid_state_from_points(np.zeros((0, 3))).shape == (0, 3)


def test_target_under_the_uav_reads_camera_x_targ():
    # camera_x_targ = 1.6 m is PID_state(x) of a target straight under the camera ~2.8 m down.
    depth = 1.6 / math.cos(PITCH)
    p_opt = np.array([0.0, depth * math.cos(PITCH), depth * math.sin(PITCH)])
    np.testing.assert_allclose(expected_base_link(p_opt) - MOUNT, [0.0, 0.0, -depth], atol=1e-9)
    assert pid_state_from_points([p_opt])[0, 0] == pytest.approx(1.6)


def test_store_index_maps_targ_LOC_rows_to_pid_state_rows():
    targ_LOC = np.array([[5.0, 1.0], [9.0, 4.0], [15.0, -6.0], [0.0, 0.0], [0.0, 0.0]])
    seen = np.array([[15.4, -5.5], [5.3, 0.8]])
    np.testing.assert_array_equal(store_index(targ_LOC, seen), [1, -1, 0, -1, -1])
    np.testing.assert_array_equal(store_index(targ_LOC, np.zeros((0, 2))), [-1] * 5)
    # Over the tolerance: not the same target.
    np.testing.assert_array_equal(store_index(targ_LOC, [[7.0, 1.0]]), [-1] * 5)
    np.testing.assert_array_equal(store_index(targ_LOC, [[7.0, 1.0]], tolerance=2.5), [0, -1, -1, -1, -1])


def test_store_index_is_one_to_one():
    targ_LOC = np.array([[5.0, 1.0], [6.5, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    seen = np.array([[5.1, 1.0]])  # under tolerance of both rows: only the nearest gets it
    np.testing.assert_array_equal(store_index(targ_LOC, seen), [0, -1, -1, -1, -1])


def test_camera_mount_from_tf_is_the_table_2_1_mount_the_simulator_publishes():
    from geometry_msgs.msg import Transform

    from drone_ml_main.perception.projection import TABLE_2_1_MOUNT, CameraMount, optical_to_map

    q = frames.camera_mount_quat(55.0)
    tf = Transform()
    tf.translation.x = 0.1
    tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = q
    assert CameraMount.from_transform(tf) == TABLE_2_1_MOUNT
    ahead = np.array([[0.0, 0.0, 4.0]])  # 4 m along the optical axis
    level = CameraMount.pitched((0.1, 0.0, 0.0), 0.0)
    p55 = optical_to_map(ahead, (0.0, 0.0, 3.0), frames.IDENTITY_QUAT)[0]
    p0 = optical_to_map(ahead, (0.0, 0.0, 3.0), frames.IDENTITY_QUAT, mount=level)[0]
    assert p55 == pytest.approx([0.1 + 4.0 * math.cos(math.radians(55)), 0.0, 3.0 - 4.0 * math.sin(math.radians(55))])
    assert p0 == pytest.approx([4.1, 0.0, 3.0])


def test_control_node_mount_sources():
    from drone_ml_main.control.camera_mount import camera_mount
    from drone_ml_main.perception.projection import TABLE_2_1_MOUNT

    assert camera_mount("table_2_1", "any", 0.1) is TABLE_2_1_MOUNT
    with pytest.raises(ValueError, match="'tf' or 'table_2_1'"):
        camera_mount("urdf", "any", 0.1)
