"""Conversions between simulator data and mavros / geometry_msgs messages (no master needed; unit-tested directly).

Images and point clouds are in :mod:`uav_common.sensor_messages`.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Optional, Sequence, Tuple

from geometry_msgs.msg import Point, Pose, Quaternion, TransformStamped, Twist, Vector3
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Imu
from std_msgs.msg import Header

from uav_common.sensor_messages import header
from uav_sim_bridge.cameras import CameraSpec, intrinsics
from uav_sim_bridge.fcu.setpoints import (ATT_IGNORE_ATTITUDE, ATT_IGNORE_PITCH_RATE, ATT_IGNORE_ROLL_RATE,
                                          ATT_IGNORE_YAW_RATE, AttitudeSetpoint, Setpoint, SetpointError, SetpointFrame,
                                          attitude_setpoint_from_target, setpoint_from_global_target,
                                          setpoint_from_position_target)


def vector3(v: Sequence[float]) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def point(v: Sequence[float]) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def quaternion(q: Sequence[float]) -> Quaternion:
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def pose(position: Sequence[float], orientation: Sequence[float]) -> Pose:
    return Pose(position=point(position), orientation=quaternion(orientation))


def twist(linear: Sequence[float], angular: Sequence[float]) -> Twist:
    return Twist(linear=vector3(linear), angular=vector3(angular))


def transform(parent: str, child: str, translation: Sequence[float], rotation: Sequence[float],
              stamp_s: float = 0.0) -> TransformStamped:
    """The tf of frame ``child`` in frame ``parent``.

    :param translation: child's origin in parent, m.
    :param rotation: child -> parent quaternion (x, y, z, w).
    :param stamp_s: header stamp, s (0 for a static transform).
    """
    msg = TransformStamped(header=header(stamp_s, parent), child_frame_id=child)
    msg.transform.translation = vector3(translation)
    msg.transform.rotation = quaternion(rotation)
    return msg


def camera_info(spec: CameraSpec, stamp_s: float, frame_id: str) -> CameraInfo:
    """Pinhole CameraInfo consistent with the rendered images (no distortion)."""
    fx, fy, cx, cy = intrinsics(spec)
    info = CameraInfo(header=header(stamp_s, frame_id), height=spec.height, width=spec.width,
                      distortion_model="plumb_bob")
    info.D = [0.0, 0.0, 0.0, 0.0, 0.0]
    info.K = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    info.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.P = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return info


# 1-sigma errors behind the covariances of the state estimate topics (imu/data, local_position/odom,
# global_position/local). The simulated estimate is exact but for ~gps_noise_sigma, yet a filter fusing these topics
# (robot_localization, a planner) reads all-zero covariances as "unknown" (sensor_msgs/Imu), so they carry small
# realistic figures: the gyro's and accelerometer's are mavros's imu plugin defaults (MPU6000 datasheet); attitude,
# position and velocity are of the order PX4's EKF2 reports in steady flight with a good GPS fix (mavros's own
# orientation default, 1 rad, is a placeholder). Nothing in drone_ml_main reads them.
IMU_ACCEL_STDEV = 0.0003  # m/s^2
IMU_GYRO_STDEV = math.radians(0.02)  # rad/s
ATTITUDE_STDEV = math.radians(1.0)  # rad, each axis
POSITION_STDEV = 0.1  # m, each axis; the horizontal one grows to ~gps_noise_sigma
VELOCITY_STDEV = 0.05  # m/s, each axis


def diagonal_covariance(stdevs: Sequence[float]) -> Tuple[float, ...]:
    """Row-major n x n covariance matrix (n = len(stdevs)) with the variances stdevs**2 on its diagonal.

    :param stdevs: 1-sigma error of each axis, in the message's units.
    """
    n = len(stdevs)
    return tuple(float(stdevs[i]) ** 2 if i == j else 0.0 for i in range(n) for j in range(n))


def imu(stamp_s: float, frame_id: str, orientation: Sequence[float], angular_velocity: Sequence[float],
        linear_acceleration: Sequence[float]) -> Imu:
    """sensor_msgs/Imu with the estimate covariances.

    :param stamp_s: header stamp, s.
    :param frame_id: the body frame (base_link).
    :param orientation: body -> map quaternion (x, y, z, w).
    :param angular_velocity: body rates (FLU), rad/s.
    :param linear_acceleration: specific force (FLU), m/s^2.
    """
    return Imu(header=header(stamp_s, frame_id), orientation=quaternion(orientation),
               orientation_covariance=diagonal_covariance((ATTITUDE_STDEV,) * 3),
               angular_velocity=vector3(angular_velocity),
               angular_velocity_covariance=diagonal_covariance((IMU_GYRO_STDEV,) * 3),
               linear_acceleration=vector3(linear_acceleration),
               linear_acceleration_covariance=diagonal_covariance((IMU_ACCEL_STDEV,) * 3))


@lru_cache(maxsize=8)
def estimate_covariances(gps_noise_sigma: float) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
    """(pose, twist) covariances (6 x 6, row-major) of an odometry estimate whose horizontal position carries
    ``gps_noise_sigma`` (m, 1 sigma) of GPS error.

    :param gps_noise_sigma: the simulator's horizontal GPS noise, m.
    """
    horizontal = max(POSITION_STDEV, gps_noise_sigma)
    pose_ = diagonal_covariance((horizontal, horizontal, POSITION_STDEV) + (ATTITUDE_STDEV,) * 3)
    return pose_, diagonal_covariance((VELOCITY_STDEV,) * 3 + (IMU_GYRO_STDEV,) * 3)


def odometry(stamp_s: float, position: Sequence[float], orientation: Sequence[float], linear: Sequence[float],
             angular: Sequence[float], gps_noise_sigma: Optional[float] = None, frame_id: str = "map",
             child_frame_id: str = "base_link") -> Odometry:
    """nav_msgs/Odometry of base_link in map (or of ``child_frame_id`` in ``frame_id``).

    :param stamp_s: header stamp, s.
    :param position: map position, m.
    :param orientation: base_link -> map quaternion (x, y, z, w).
    :param linear: velocity, m/s (in base_link for local_position/odom, in map for global_position/local).
    :param angular: angular velocity, rad/s, in the frame of ``linear``.
    :param gps_noise_sigma: an estimate's horizontal GPS noise (m): its covariances are filled in; None for the
        ground truth, which is exact (zero covariances).
    """
    odom = Odometry(header=header(stamp_s, frame_id), child_frame_id=child_frame_id)
    odom.pose.pose = pose(position, orientation)
    odom.twist.twist = twist(linear, angular)
    if gps_noise_sigma is not None:
        odom.pose.covariance, odom.twist.covariance = estimate_covariances(float(gps_noise_sigma))
    return odom


def _finite(values: Sequence[float], what: str) -> None:
    if not all(math.isfinite(float(v)) for v in values):
        raise SetpointError(f"{what} contains NaN or inf: {tuple(values)}")


def setpoint_from_raw(msg) -> Setpoint:
    """Setpoint from mavros_msgs/PositionTarget as mavros and PX4 together take it; SetpointError on bad input.
    mavros passes type_mask and coordinate_frame on unchanged; a FRAME_BODY_NED yaw reaches PX4 negated, as an
    absolute NED heading (frames.yaw_mavros_body_to_enu)."""
    from uav_common import frames

    yaw = msg.yaw
    if msg.coordinate_frame == SetpointFrame.BODY and math.isfinite(yaw):
        yaw = frames.yaw_mavros_body_to_enu(yaw)
    return setpoint_from_position_target(
        msg.type_mask, msg.coordinate_frame,
        (msg.position.x, msg.position.y, msg.position.z),
        (msg.velocity.x, msg.velocity.y, msg.velocity.z),
        (msg.acceleration_or_force.x, msg.acceleration_or_force.y, msg.acceleration_or_force.z),
        yaw, msg.yaw_rate)


def setpoint_from_pose(msg) -> Setpoint:
    """Setpoint from geometry_msgs/PoseStamped (mavros/setpoint_position/local: position + yaw, map ENU)."""
    from uav_common import frames

    p_ = msg.pose.position
    o = msg.pose.orientation
    _finite((p_.x, p_.y, p_.z, o.x, o.y, o.z, o.w), "pose setpoint")
    q = (o.x, o.y, o.z, o.w)
    yaw: Optional[float] = None
    if any(abs(c) > 1e-9 for c in q):
        yaw = frames.yaw_of(frames.quat_normalize(q))
    else:
        yaw = 0.0  # an all-zero quaternion (unset) means heading east, as mavros would send it
    return setpoint_from_position_target(MASK_POSITION_YAW, SetpointFrame.LOCAL.value, (p_.x, p_.y, p_.z),
                                         (0, 0, 0), (0, 0, 0), yaw, 0.0)


def setpoint_from_twist(msg) -> Setpoint:
    """Setpoint from geometry_msgs/Twist (mavros/setpoint_velocity/cmd_vel_unstamped: map ENU velocity, yaw rate)."""
    lin, ang = msg.linear, msg.angular
    mask = 1 | 2 | 4 | 64 | 128 | 256 | 1024  # velocity + yaw rate
    return setpoint_from_position_target(mask, SetpointFrame.LOCAL.value, (0, 0, 0), (lin.x, lin.y, lin.z),
                                         (0, 0, 0), 0.0, ang.z)


def stamp_seconds(msg_header: Optional[Header]) -> float:
    """Stamp of a header in seconds (0.0 when unset)."""
    if msg_header is None:
        return 0.0
    return msg_header.stamp.to_sec()


# PositionTarget masks of mavros's fixed-kind setpoint topics (and of the simulator's own test pilots).
MASK_POSITION_YAW = 8 | 16 | 32 | 64 | 128 | 256 | 2048  # setpoint_position/*: position + yaw
MASK_ACCEL = 1 | 2 | 4 | 8 | 16 | 32 | 1024 | 2048  # setpoint_accel/accel: acceleration only
MASK_VELOCITY_YAW_RATE = 1 | 2 | 4 | 64 | 128 | 256 | 1024  # setpoint_raw/local: velocity + yaw rate


def attitude_from_target(msg) -> AttitudeSetpoint:
    """AttitudeSetpoint from mavros_msgs/AttitudeTarget (setpoint_raw/attitude; base_link -> map, FLU rates)."""
    o, b = msg.orientation, msg.body_rate
    return attitude_setpoint_from_target(msg.type_mask, (o.x, o.y, o.z, o.w), (b.x, b.y, b.z), msg.thrust)


def attitude_from_pose(msg, thrust: float) -> AttitudeSetpoint:
    """setpoint_attitude/attitude (PoseStamped orientation) with setpoint_attitude/thrust: attitude, no rates."""
    o = msg.pose.orientation
    mask = ATT_IGNORE_ROLL_RATE | ATT_IGNORE_PITCH_RATE | ATT_IGNORE_YAW_RATE
    return attitude_setpoint_from_target(mask, (o.x, o.y, o.z, o.w), (0.0, 0.0, 0.0), thrust)


def rates_from_twist(msg, thrust: float) -> AttitudeSetpoint:
    """setpoint_attitude/cmd_vel (TwistStamped angular = body rates, FLU) with setpoint_attitude/thrust."""
    w = msg.twist.angular
    return attitude_setpoint_from_target(ATT_IGNORE_ATTITUDE, (0.0, 0.0, 0.0, 1.0), (w.x, w.y, w.z), thrust)


def setpoint_from_accel(msg) -> Setpoint:
    """setpoint_accel/accel (Vector3Stamped, map ENU acceleration; mavros's send_force is not supported)."""
    v = msg.vector
    return setpoint_from_position_target(MASK_ACCEL, SetpointFrame.LOCAL.value, (0, 0, 0), (0, 0, 0),
                                         (v.x, v.y, v.z), 0.0, 0.0)


def setpoint_from_global_raw(msg, to_local) -> Setpoint:
    """setpoint_raw/global (GlobalPositionTarget: lat/lon, altitude by coordinate_frame, ENU velocity)."""
    return setpoint_from_global_target(
        msg.type_mask, msg.coordinate_frame, msg.latitude, msg.longitude, msg.altitude,
        (msg.velocity.x, msg.velocity.y, msg.velocity.z),
        (msg.acceleration_or_force.x, msg.acceleration_or_force.y, msg.acceleration_or_force.z),
        msg.yaw, msg.yaw_rate, to_local)


def setpoint_from_geopose(msg, to_local) -> Setpoint:
    """setpoint_position/global (GeoPoseStamped): mavros sends it as GLOBAL_INT, altitude AMSL, and the yaw."""
    from uav_common import frames

    g, o = msg.pose.position, msg.pose.orientation
    q = (o.x, o.y, o.z, o.w)
    _finite(q, "geopose orientation")
    yaw = frames.yaw_of(frames.quat_normalize(q)) if any(abs(c) > 1e-9 for c in q) else 0.0
    return setpoint_from_global_target(MASK_POSITION_YAW, 5, g.latitude, g.longitude, g.altitude, (0, 0, 0),
                                       (0, 0, 0), yaw, 0.0, to_local)
