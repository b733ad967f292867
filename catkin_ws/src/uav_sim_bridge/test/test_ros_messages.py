"""Messages the bridge builds: camera_info against the rendered image, covariances of the state estimate topics."""
import math

import numpy as np
import pytest

from uav_sim_bridge import ros_messages as rm
from uav_sim_bridge.cameras import DOWNWARD, FRONTAL, intrinsics


def _matrix(cov, n):
    m = np.array(cov, dtype=float).reshape(n, n)
    assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0.0), f"not positive definite:\n{m}"
    return m


def test_diagonal_covariance_is_row_major_variances():
    assert rm.diagonal_covariance((1.0, 2.0, 3.0)) == (1.0, 0, 0, 0, 4.0, 0, 0, 0, 9.0)
    assert len(rm.diagonal_covariance((0.1,) * 6)) == 36


@pytest.mark.parametrize("spec", (FRONTAL, DOWNWARD), ids=lambda s: s.name)
def test_camera_info_matches_the_camera(spec):
    info = rm.camera_info(spec, 1.5, f"{spec.name}_optical_frame")
    fx, fy, cx, cy = intrinsics(spec)
    assert (info.width, info.height) == (spec.width, spec.height)
    assert tuple(info.K) == (fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0)
    assert info.header.frame_id == f"{spec.name}_optical_frame" and info.header.stamp.to_sec() == 1.5


def test_imu_carries_small_known_covariances():
    msg = rm.imu(2.0, "base_link", (0.0, 0.0, 0.0, 1.0), (0.1, 0.2, 0.3), (0.0, 0.0, 9.81))
    for cov, stdev in ((msg.orientation_covariance, rm.ATTITUDE_STDEV),
                       (msg.angular_velocity_covariance, rm.IMU_GYRO_STDEV),
                       (msg.linear_acceleration_covariance, rm.IMU_ACCEL_STDEV)):
        assert np.allclose(np.diag(_matrix(cov, 3)), stdev ** 2)
    assert rm.ATTITUDE_STDEV < math.radians(5.0) and rm.IMU_GYRO_STDEV < 0.01 and rm.IMU_ACCEL_STDEV < 0.1
    assert (msg.angular_velocity.z, msg.linear_acceleration.z, msg.header.frame_id) == (0.3, 9.81, "base_link")


@pytest.mark.parametrize("gps_noise, horizontal", [(0.0, rm.POSITION_STDEV), (0.7, 0.7)])
def test_odometry_estimate_covariances(gps_noise, horizontal):
    odom = rm.odometry(3.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0), (0.5, 0.0, 0.0), (0.0, 0.0, 0.1), gps_noise)
    pose = np.diag(_matrix(odom.pose.covariance, 6))
    assert np.allclose(pose, [horizontal ** 2, horizontal ** 2, rm.POSITION_STDEV ** 2] + [rm.ATTITUDE_STDEV ** 2] * 3)
    twist = np.diag(_matrix(odom.twist.covariance, 6))
    assert np.allclose(twist, [rm.VELOCITY_STDEV ** 2] * 3 + [rm.IMU_GYRO_STDEV ** 2] * 3)
    assert (odom.header.frame_id, odom.child_frame_id, odom.pose.pose.position.z) == ("map", "base_link", 3.0)


def test_ground_truth_odometry_is_exact():
    odom = rm.odometry(3.0, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0), (0.5, 0.0, 0.0), (0.0, 0.0, 0.1))
    assert not any(odom.pose.covariance) and not any(odom.twist.covariance)
    assert odom.twist.twist.linear.x == 0.5 and odom.twist.twist.angular.z == 0.1
