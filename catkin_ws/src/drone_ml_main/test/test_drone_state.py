"""DroneState composition from mavros messages (thesis 2.4.2)."""
import math

import pytest
from geometry_msgs.msg import PoseStamped, Quaternion, TwistStamped
from sensor_msgs.msg import Imu, NavSatFix
from std_msgs.msg import Float64

from drone_ml_main.control.drone_state import angular_velocity_local, attitude_euler, compose_drone_state
from drone_ml_main.msg import DroneState
from uav_common import frames


def _quat(roll, pitch, yaw):
    return Quaternion(*frames.quat_from_euler(roll, pitch, yaw))


def _pose(x, y, z, q):
    pose = PoseStamped()
    pose.header.frame_id = "map"
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
    pose.pose.orientation = q
    return pose


def _imu(wx, wy, wz, q=None):
    imu = Imu()
    imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = wx, wy, wz
    if q is not None:
        imu.orientation = q
    return imu


def test_euler_identity():
    e = attitude_euler(Quaternion(0, 0, 0, 1))
    assert (e.x, e.y, e.z) == pytest.approx((0.0, 0.0, 0.0))


def test_euler_yaw_90_deg():
    s = math.sqrt(0.5)
    e = attitude_euler(Quaternion(0.0, 0.0, s, s))  # 90 deg about +z (ENU: facing north)
    assert (e.x, e.y, e.z) == pytest.approx((0.0, 0.0, math.pi / 2))


def test_euler_pitched():
    pitch = math.radians(20.0)
    e = attitude_euler(Quaternion(0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2)))
    assert (e.x, e.y, e.z) == pytest.approx((0.0, pitch, 0.0))


def test_euler_combined_roundtrip():
    rpy = (math.radians(-10.0), math.radians(25.0), math.radians(-135.0))
    e = attitude_euler(_quat(*rpy))
    assert (e.x, e.y, e.z) == pytest.approx(rpy)


def test_full_composition_frames():
    q = _quat(0.0, 0.0, math.pi / 2)
    pose = _pose(1.5, -2.0, 3.25, q)
    twist = TwistStamped()
    twist.twist.linear.x, twist.twist.linear.y, twist.twist.linear.z = 0.3, -0.4, 0.1
    fix = NavSatFix(latitude=45.0703, longitude=7.6869, altitude=239.5)
    state = compose_drone_state(pose, twist, fix, Float64(3.2), _imu(0.0, 0.0, 0.5, q))
    assert isinstance(state, DroneState)
    # local ENU values are copied as they come, the global one is in geodetic coordinates
    assert (state.position.x, state.position.y, state.position.z) == (1.5, -2.0, 3.25)
    assert state.attitude == q
    assert state.attitude_eul.z == pytest.approx(math.pi / 2)
    assert (state.linear_vel.x, state.linear_vel.y, state.linear_vel.z) == (0.3, -0.4, 0.1)
    assert state.rel_alt.data == 3.2
    assert (state.GLOBAL_position.latitude, state.GLOBAL_position.longitude,
            state.GLOBAL_position.altitude) == (45.0703, 7.6869, 239.5)
    assert (state.angular_vel.x, state.angular_vel.y, state.angular_vel.z) == pytest.approx((0.0, 0.0, 0.5))


def test_rel_alt_independent_of_global_altitude():
    fix = NavSatFix(latitude=1.0, longitude=2.0, altitude=500.0)
    state = compose_drone_state(global_fix=fix, rel_alt=Float64(2.5))
    assert state.rel_alt.data == 2.5
    assert state.GLOBAL_position.altitude == 500.0
    assert state.position.z == 0.0


def test_angular_velocity_rotated_into_local_frame():
    # body roll rate with the UAV facing north (yaw 90 deg) is a rotation about local +y
    q = _quat(0.0, 0.0, math.pi / 2)
    w = angular_velocity_local(_imu(1.0, 0.0, 0.0, q))
    assert (w.x, w.y, w.z) == pytest.approx((0.0, 1.0, 0.0))
    # yaw rate is the same in both frames when level
    w = angular_velocity_local(_imu(0.0, 0.0, -0.3, q))
    assert (w.x, w.y, w.z) == pytest.approx((0.0, 0.0, -0.3))


def test_angular_velocity_falls_back_to_pose_attitude():
    q = _quat(0.0, 0.0, math.pi / 2)
    state = compose_drone_state(pose=_pose(0, 0, 0, q), imu=_imu(1.0, 0.0, 0.0))  # Imu without orientation
    assert (state.angular_vel.x, state.angular_vel.y, state.angular_vel.z) == pytest.approx((0.0, 1.0, 0.0))
    w = angular_velocity_local(_imu(1.0, 2.0, 3.0))  # no attitude at all: body rates unrotated
    assert (w.x, w.y, w.z) == (1.0, 2.0, 3.0)


def test_empty_composition_defaults():
    state = compose_drone_state()
    assert (state.attitude.x, state.attitude.y, state.attitude.z, state.attitude.w) == (0, 0, 0, 1)
    assert (state.attitude_eul.x, state.attitude_eul.y, state.attitude_eul.z) == (0, 0, 0)
    assert state.rel_alt.data == 0.0


def test_inputs_not_mutated():
    q = _quat(0.1, 0.2, 0.3)
    pose = _pose(1.0, 2.0, 3.0, q)
    state = compose_drone_state(pose=pose)
    state.position.x = 42.0
    state.attitude.w = 0.0
    assert pose.pose.position.x == 1.0
    assert pose.pose.orientation.w == q.w
