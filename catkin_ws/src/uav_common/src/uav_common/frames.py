"""Frame conventions and conversions, in one place for the whole workspace.

Conventions (REP-103 / REP-105):
- ``world``: Gazebo's (and the simulator's physics) world frame, ENU; ground truth and model states are in it.
- ``map``: the FCU's local frame, mavros's local_position (``uav<i>/map`` with several vehicles): ENU, axes
  parallel to ``world``'s, origin (the EKF origin) on the ground below the UAV spawn point, its height that of the
  ground there relative to the ground at the world origin (:func:`local_origin`); world -> map is a translation by
  that origin (:func:`world_from_local`). With the default spawn at the world origin the two coincide.
- ``base_link``: body frame, FLU (x forward, y left, z up), origin at the centre of gravity.
- camera optical frames: x right, y down, z along the view direction.
- PX4 / MAVLink side: local NED (x north, y east, z down) and body FRD (x forward, y right, z down).

Quaternions are ``(x, y, z, w)`` tuples (ROS order) and rotate body vectors into the parent frame.
Euler angles are roll, pitch, yaw (intrinsic Z-Y-X), radians.

Plain-float math on purpose: these run inside the 240 Hz sim loop where numpy's per-call overhead on
3-vectors costs more than the arithmetic.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Optional, Sequence, Tuple


Vec3 = Tuple[float, float, float]
Quat = Tuple[float, float, float, float]

IDENTITY_QUAT: Quat = (0.0, 0.0, 0.0, 1.0)


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Quaternion (x, y, z, w) of the intrinsic Z-Y-X rotation yaw -> pitch -> roll."""
    cr, sr = math.cos(roll * 0.5), math.sin(roll * 0.5)
    cp, sp = math.cos(pitch * 0.5), math.sin(pitch * 0.5)
    cy, sy = math.cos(yaw * 0.5), math.sin(yaw * 0.5)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def euler_from_quat(q: Sequence[float]) -> Vec3:
    """(roll, pitch, yaw) in radians from a quaternion (x, y, z, w); pitch is clamped at +-90 deg."""
    x, y, z, w = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sinp = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sinp)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def quat_multiply(a: Sequence[float], b: Sequence[float]) -> Quat:
    """Hamilton product a * b (apply b first, then a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_conjugate(q: Sequence[float]) -> Quat:
    """Inverse of a unit quaternion."""
    return (-q[0], -q[1], -q[2], q[3])


def quat_normalize(q: Sequence[float]) -> Quat:
    """Unit quaternion; raises ValueError for a zero or non-finite quaternion."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f"cannot normalise quaternion {tuple(q)}")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def rotate(q: Sequence[float], v: Sequence[float]) -> Vec3:
    """Rotate vector v by unit quaternion q (body -> parent)."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 * cross(q.xyz, v); v' = v + w * t + cross(q.xyz, t)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def rotate_inverse(q: Sequence[float], v: Sequence[float]) -> Vec3:
    """Rotate vector v by the inverse of q (parent -> body)."""
    return rotate(quat_conjugate(q), v)


def yaw_of(q: Sequence[float]) -> float:
    """Heading (rad, ENU: 0 = east, counter-clockwise positive) of a quaternion."""
    return euler_from_quat(q)[2]


def wrap_pi(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# --- ENU <-> NED (positions, velocities) and FLU <-> FRD (body vectors) --------------------------------

def enu_to_ned(v: Sequence[float]) -> Vec3:
    """Local ENU vector -> local NED vector (swap x/y, negate z)."""
    return (v[1], v[0], -v[2])


def ned_to_enu(v: Sequence[float]) -> Vec3:
    """Local NED vector -> local ENU vector (the same swap is its own inverse)."""
    return (v[1], v[0], -v[2])


def flu_to_frd(v: Sequence[float]) -> Vec3:
    """Body FLU vector -> body FRD vector."""
    return (v[0], -v[1], -v[2])


def frd_to_flu(v: Sequence[float]) -> Vec3:
    """Body FRD vector -> body FLU vector."""
    return (v[0], -v[1], -v[2])


def yaw_enu_to_ned(yaw_enu: float) -> float:
    """ENU heading (0 = east, CCW) -> NED heading (0 = north, CW)."""
    return wrap_pi(math.pi / 2.0 - yaw_enu)


def yaw_ned_to_enu(yaw_ned: float) -> float:
    """NED heading (0 = north, CW) -> ENU heading (0 = east, CCW)."""
    return wrap_pi(math.pi / 2.0 - yaw_ned)


def yaw_mavros_body_to_enu(yaw: float) -> float:
    """The heading PX4 flies for a mavros setpoint_raw/local yaw in FRAME_BODY_NED (8): mavros turns the yaw
    FLU -> FRD (negates it) and PX4 takes it as an absolute NED heading, so ENU yaw y becomes pi/2 + y."""
    return yaw_ned_to_enu(-yaw)


# Rotation between the ENU/FLU (ROS) and NED/FRD (PX4) conventions of an attitude:
# q_ned_frd = Q_NED_ENU * q_enu_flu * Q_FLU_FRD.
_Q_NED_ENU: Quat = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)  # 180 deg about the (1, 1, 0)/sqrt2 axis
_Q_FLU_FRD: Quat = (1.0, 0.0, 0.0, 0.0)  # 180 deg about x


def quat_enu_flu_to_ned_frd(q: Sequence[float]) -> Quat:
    """Attitude of base_link (FLU) in map (ENU) -> attitude of body FRD in local NED."""
    return quat_normalize(quat_multiply(quat_multiply(_Q_NED_ENU, q), _Q_FLU_FRD))


def quat_ned_frd_to_enu_flu(q: Sequence[float]) -> Quat:
    """Attitude of body FRD in local NED -> attitude of base_link (FLU) in map (ENU)."""
    return quat_normalize(quat_multiply(quat_multiply(quat_conjugate(_Q_NED_ENU), q), quat_conjugate(_Q_FLU_FRD)))


# --- the thesis's yaw-rotated command frame (2.1.4: x-y parallel to the ground, turning with heading) -----

def heading_frame_to_enu(v: Sequence[float], yaw: float) -> Vec3:
    """Vector in the yaw-rotated body frame (FLU axes, level) -> local ENU."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def enu_to_heading_frame(v: Sequence[float], yaw: float) -> Vec3:
    """Local ENU vector -> the yaw-rotated body frame (FLU axes, level)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2])


# --- camera optical frame ---------------------------------------------------------------------------------

# The optical frame (z along the view, x right, y down) in the camera's body frame <camera>_link (x along the view,
# y left, z up: REP-103), the usual fixed rotation between the two.
OPTICAL_IN_CAMERA_LINK: Quat = quat_from_euler(-math.pi / 2.0, 0.0, -math.pi / 2.0)


def camera_link_quat(pitch_down_deg: float) -> Quat:
    """Orientation of a camera's body frame ``<camera>_link`` in base_link, pitched down by the given angle."""
    # base_link pitch is positive nose-down for a rotation about +y in FLU.
    return quat_from_euler(0.0, math.radians(pitch_down_deg), 0.0)


def camera_mount_quat(pitch_down_deg: float) -> Quat:
    """Orientation of a camera *optical* frame in base_link for a camera pitched down by the given angle: the
    camera's body frame (:func:`camera_link_quat`), then :data:`OPTICAL_IN_CAMERA_LINK`."""
    return quat_normalize(quat_multiply(camera_link_quat(pitch_down_deg), OPTICAL_IN_CAMERA_LINK))


def transform_point(translation: Sequence[float], q: Sequence[float], p: Sequence[float]) -> Vec3:
    """Point p expressed in a child frame -> parent frame, given the child's pose (translation, q)."""
    r = rotate(q, p)
    return (r[0] + translation[0], r[1] + translation[1], r[2] + translation[2])


def transform_points(translation: Sequence[float], q: Sequence[float], points: Any) -> Any:
    """:func:`transform_point` for (k, 3) points (an array) at once, float64 (k, 3): the same operations in the
    same order on each coordinate, so every result is bit-for-bit what :func:`transform_point` gives for it."""
    import numpy as np

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    x, y, z, w = (float(c) for c in q)
    vx, vy, vz = pts[:, 0], pts[:, 1], pts[:, 2]
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    out = np.empty_like(pts)
    out[:, 0] = vx + w * tx + (y * tz - z * ty) + float(translation[0])
    out[:, 1] = vy + w * ty + (z * tx - x * tz) + float(translation[1])
    out[:, 2] = vz + w * tz + (x * ty - y * tx) + float(translation[2])
    return out


def geodetic_from_enu(enu: Sequence[float], lat0_deg: float, lon0_deg: float, alt0_m: float) -> Vec3:
    """Local ENU offset (m) -> (latitude deg, longitude deg, altitude m) with a local tangent-plane approximation.

    Good to millimetres over the few hundred metres a mission covers; WGS-84 radii of curvature at lat0.
    """
    a = 6378137.0
    e2 = 6.69437999014e-3
    lat0 = math.radians(lat0_deg)
    s = math.sin(lat0)
    rn = a / math.sqrt(1.0 - e2 * s * s)  # prime vertical radius
    rm = rn * (1.0 - e2) / (1.0 - e2 * s * s)  # meridian radius
    lat = lat0_deg + math.degrees(enu[1] / rm)
    lon = lon0_deg + math.degrees(enu[0] / (rn * math.cos(lat0)))
    return (lat, lon, alt0_m + enu[2])


def enu_from_geodetic(lat_deg: float, lon_deg: float, alt_m: float,
                      lat0_deg: float, lon0_deg: float, alt0_m: float) -> Vec3:
    """Inverse of :func:`geodetic_from_enu`."""
    a = 6378137.0
    e2 = 6.69437999014e-3
    lat0 = math.radians(lat0_deg)
    s = math.sin(lat0)
    rn = a / math.sqrt(1.0 - e2 * s * s)
    rm = rn * (1.0 - e2) / (1.0 - e2 * s * s)
    north = math.radians(lat_deg - lat0_deg) * rm
    east = math.radians(lon_deg - lon0_deg) * rn * math.cos(lat0)
    return (east, north, alt_m - alt0_m)


# MAV_FRAME values of the global frames and what their altitude means.
GLOBAL_AMSL_FRAMES = (0, 5)  # GLOBAL, GLOBAL_INT: metres above mean sea level
GLOBAL_RELATIVE_FRAMES = (3, 6)  # GLOBAL_RELATIVE_ALT(_INT): metres above home
GLOBAL_TERRAIN_FRAMES = (10, 11)  # GLOBAL_TERRAIN_ALT(_INT): metres above the ground below the point


def local_from_global(frame: int, lat_deg: float, lon_deg: float, alt_m: float,
                      home_geodetic: Sequence[float], home_z: float,
                      terrain_z: Optional[Callable[[float, float], float]] = None) -> Vec3:
    """A global-frame point -> map ENU (m). home_geodetic is the map origin (lat, lon, AMSL), home_z the home
    height in map; terrain_z(x, y) the ground height, needed for the terrain frames. ValueError otherwise."""
    lat0, lon0, alt0 = home_geodetic
    e, n, u = enu_from_geodetic(lat_deg, lon_deg, alt_m, lat0, lon0, alt0)
    if frame in GLOBAL_AMSL_FRAMES:
        return (e, n, u)
    if frame in GLOBAL_RELATIVE_FRAMES:
        return (e, n, home_z + alt_m)
    if frame in GLOBAL_TERRAIN_FRAMES and terrain_z is not None:
        return (e, n, terrain_z(e, n) + alt_m)
    raise ValueError(f"frame {frame} is not a global frame this simulator resolves")


def local_origin(spawn_x: float, spawn_y: float, ground_at_spawn: float, ground_at_world_origin: float) -> Vec3:
    """The FCU's local origin (``map``'s origin, the EKF origin) in the world for a spawn at world (x, y) (m): on the
    ground below the spawn point, its height that of the ground there relative to the ground at the world origin.

    :param spawn_x: world x of the spawn point, m
    :param spawn_y: world y of the spawn point, m
    :param ground_at_spawn: terrain height (world z) below the spawn point, m
    :param ground_at_world_origin: terrain height (world z) at world (0, 0), m
    """
    return (float(spawn_x), float(spawn_y), float(ground_at_spawn - ground_at_world_origin))


def world_from_local(p: Sequence[float], origin: Sequence[float]) -> Vec3:
    """A point of the FCU's local frame (``map``) -> the world, ``origin`` being the local origin in the world
    (:func:`local_origin`; the translation of the world -> map transform: the axes are parallel)."""
    return (p[0] + origin[0], p[1] + origin[1], p[2] + origin[2])


def local_from_world(p: Sequence[float], origin: Sequence[float]) -> Vec3:
    """A world point -> the FCU's local frame (``map``): the inverse of :func:`world_from_local`."""
    return (p[0] - origin[0], p[1] - origin[1], p[2] - origin[2])


def relative_pose(frame_position: Sequence[float], frame_orientation: Sequence[float], position: Sequence[float],
                  orientation: Sequence[float]) -> Tuple[Vec3, Quat]:
    """A pose given in the parent frame -> the same pose in a child frame whose pose in the parent is
    (frame_position, frame_orientation): the inverse of :func:`transform_point` for the position (Gazebo's
    ``pose - frame_pose``, what get_model_state answers relative to another model)."""
    d = (position[0] - frame_position[0], position[1] - frame_position[1], position[2] - frame_position[2])
    return rotate_inverse(frame_orientation, d), quat_multiply(quat_conjugate(frame_orientation), orientation)


def relative_velocity(frame_orientation: Sequence[float], frame_velocity: Sequence[float],
                      velocity: Sequence[float]) -> Vec3:
    """A velocity (linear or angular) given in the parent frame, less that of a moving frame, in the axes of that
    frame (Gazebo's ``frame_rot.RotateVectorReverse(v - frame_v)``)."""
    return rotate_inverse(frame_orientation, (velocity[0] - frame_velocity[0], velocity[1] - frame_velocity[1],
                                              velocity[2] - frame_velocity[2]))
