"""DroneState composition from mavros messages (thesis 2.4.2, figure 2.16) and position noise (thesis 6.2.1).

Sources (mavros conventions, all served by uav_sim_bridge):

- ``local_position/pose`` (PoseStamped, map ENU): position, attitude, attitude_eul (roll, pitch, yaw rad).
- ``local_position/velocity_local`` (TwistStamped, map ENU): linear_vel, m/s.
- ``imu/data`` (Imu): angular velocity, rad/s, given in base_link (FLU) and rotated here into map ENU with the
  IMU attitude, so every DroneState vector except GLOBAL_position is local-frame as figure 2.16 states.
- ``global_position/rel_alt`` (Float64): rel_alt, m above the home altitude.
- ``global_position/global`` (NavSatFix): GLOBAL_position (latitude deg, longitude deg, altitude m).

Everything here is pure: the functions build new messages and never mutate their inputs.
"""
from __future__ import annotations

import copy
import math
from typing import Optional, Tuple

import numpy as np
from geographic_msgs.msg import GeoPoint
from geometry_msgs.msg import PoseStamped, Quaternion, TwistStamped, Vector3
from sensor_msgs.msg import Imu, NavSatFix
from std_msgs.msg import Float64

from drone_ml_main.msg import DroneState
from uav_common import frames


def _quat_tuple(q: Quaternion) -> Tuple[float, float, float, float]:
    return (q.x, q.y, q.z, q.w)


def _is_unit_quaternion(q: Quaternion) -> bool:
    # An all-zero quaternion means "no orientation" (e.g. an Imu without attitude estimate).
    return abs(math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w) - 1.0) < 1e-3


def identity_quaternion() -> Quaternion:
    """The identity attitude (a default Quaternion() is all zeros, which is not a rotation)."""
    return Quaternion(0.0, 0.0, 0.0, 1.0)


def attitude_euler(q: Quaternion) -> Vector3:
    """(roll, pitch, yaw) in rad of an attitude quaternion, as a Vector3 (x = roll, y = pitch, z = yaw)."""
    roll, pitch, yaw = frames.euler_from_quat(_quat_tuple(q))
    return Vector3(roll, pitch, yaw)


def angular_velocity_local(imu: Imu, fallback_attitude: Optional[Quaternion] = None) -> Vector3:
    """Body (base_link FLU) angular velocity of an Imu message rotated into map ENU, rad/s.

    Uses the Imu's own orientation; when the Imu carries none (zero quaternion) ``fallback_attitude`` (the pose
    attitude) is used, and with neither the body rates are returned unrotated.
    """
    w = imu.angular_velocity
    if _is_unit_quaternion(imu.orientation):
        q = imu.orientation
    elif fallback_attitude is not None and _is_unit_quaternion(fallback_attitude):
        q = fallback_attitude
    else:
        return Vector3(w.x, w.y, w.z)
    x, y, z = frames.rotate(_quat_tuple(q), (w.x, w.y, w.z))
    return Vector3(x, y, z)


def compose_drone_state(pose: Optional[PoseStamped] = None,
                        velocity: Optional[TwistStamped] = None,
                        global_fix: Optional[NavSatFix] = None,
                        rel_alt: Optional[Float64] = None,
                        imu: Optional[Imu] = None) -> DroneState:
    """A new DroneState from the latest mavros messages; a missing source leaves its fields at zero.

    The attitude defaults to the identity quaternion while no pose has arrived.
    """
    state = DroneState()
    attitude = identity_quaternion()
    if pose is not None:
        p = pose.pose.position
        state.position = Vector3(p.x, p.y, p.z)
        o = pose.pose.orientation
        attitude = Quaternion(o.x, o.y, o.z, o.w)
    state.attitude = attitude
    state.attitude_eul = attitude_euler(attitude) if _is_unit_quaternion(attitude) else Vector3()
    if velocity is not None:
        v = velocity.twist.linear
        state.linear_vel = Vector3(v.x, v.y, v.z)
    if imu is not None:
        state.angular_vel = angular_velocity_local(imu, attitude if pose is not None else None)
    state.rel_alt = Float64(rel_alt.data if rel_alt is not None else 0.0)
    if global_fix is not None:
        state.GLOBAL_position = GeoPoint(global_fix.latitude, global_fix.longitude, global_fix.altitude)
    return state


class PositionNoise:
    """N(0, sigma) noise on the local x and y position (thesis 6.2.1: simulated GPS / Kalman filter failure).

    The noise is added after the FCU's estimate, to the pose read from local_position/pose, so it reaches every
    consumer of DroneState.position. z is never perturbed. sigma = 0 passes the position through exactly.
    Each draw is keyed by (seed, stamp): the pose of a given time always gets the same noise, however many poses a
    node happened to receive before it, so a lockstep mission is reproducible and two nodes see the same noise.
    """

    def __init__(self, sigma: float, seed: int = 0) -> None:
        if not math.isfinite(sigma) or sigma < 0.0:
            raise ValueError(f"position noise sigma must be a finite value >= 0 m, got {sigma!r}")
        if int(seed) != seed or seed < 0:
            raise ValueError(f"noise seed must be a non-negative integer, got {seed!r}")
        self._sigma = float(sigma)
        self._seed = int(seed)

    @property
    def sigma(self) -> float:
        """Standard deviation, m."""
        return self._sigma

    @property
    def seed(self) -> int:
        """Seed of the draws."""
        return self._seed

    def at(self, stamp_s: float) -> Tuple[float, float]:
        """The (dx, dy) draw of the pose stamped ``stamp_s`` (s; keyed to the microsecond), m."""
        if self._sigma == 0.0:
            return (0.0, 0.0)
        rng = np.random.default_rng([self._seed, int(round(stamp_s * 1e6))])
        dx, dy = rng.normal(0.0, self._sigma, 2)
        return (float(dx), float(dy))

    def apply(self, x: float, y: float, z: float, stamp_s: float) -> Tuple[float, float, float]:
        """(x + dx, y + dy, z) with the draw of ``stamp_s``; the exact input when sigma is 0."""
        if self._sigma == 0.0:
            return (x, y, z)
        dx, dy = self.at(stamp_s)
        return (x + dx, y + dy, z)

    def apply_to_pose(self, pose: PoseStamped) -> PoseStamped:
        """A copy of ``pose`` with noisy position x, y (the draw of its header stamp; orientation, header and z
        unchanged); ``pose`` itself when sigma is 0."""
        if self._sigma == 0.0:
            return pose
        noisy = copy.deepcopy(pose)
        p = noisy.pose.position
        p.x, p.y, p.z = self.apply(p.x, p.y, p.z, pose.header.stamp.to_sec())
        return noisy
