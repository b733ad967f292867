"""PX4's attitude and rate loops: quaternion attitude P -> body-rate PID -> torques -> mixer -> rotor speeds.

Runs on every physics step (240 Hz). Frames: attitudes are quaternions (x, y, z, w) base_link FLU -> map ENU,
rates base_link FLU (rad/s). Plain floats only, in the order the golden missions were recorded with.
"""
from __future__ import annotations

import math
from typing import Mapping, Optional

from uav_common.frames import Quat, Vec3
from ..vehicle import IrisParams, Mixer, Rotor4, VehicleState

# Rate-loop gains in angular-acceleration units (PX4's MC_*RATE_* gains are normalised to its actuator
# range, so they do not transfer): crossover ~20 rad/s, well below the 50 rad/s motor pole and 240 Hz.
RATE_P = (20.0, 20.0, 8.0)  # (rad/s^2) / (rad/s)
RATE_I = (4.0, 4.0, 2.0)  # (rad/s^2) / rad
RATE_D = (0.3, 0.3, 0.0)  # (rad/s^2) / (rad/s^2)
RATE_I_LIMIT = (10.0, 10.0, 5.0)  # rad/s^2


def _clip(v: float, lim: float) -> float:
    return lim if v > lim else (-lim if v < -lim else v)


class RateController:
    """Attitude P and body-rate PID with the mixer that turns their torques into rotor speeds.

    :param vehicle: the airframe (inertia scales the angular-acceleration gains, the mixer its rotors).
    """

    def __init__(self, vehicle: IrisParams) -> None:
        self._vp = vehicle
        self.mixer = Mixer(vehicle)
        self.restart()

    def restart(self) -> None:
        """Boot state (the mixer keeps its saturation flag, as the vehicle keeps its motors)."""
        self.w_prev: Vec3 = (0.0, 0.0, 0.0)
        self.dw: Vec3 = (0.0, 0.0, 0.0)
        self.reset()

    def reset(self) -> None:
        self.rix = self.riy = self.riz = 0.0

    def hold(self, st: VehicleState) -> None:
        """On the ground or disarmed: no integration, and no derivative kick when the loop starts again."""
        self.reset()
        self.w_prev = st.angular_velocity
        self.dw = (0.0, 0.0, 0.0)

    def configure(self, p: Mapping[str, float]) -> None:
        self.att_p = float(p["MC_ROLL_P"])
        self.rate_max = math.radians(float(p["MC_ROLLRATE_MAX"]))

    def rates_from_attitude(self, st: VehicleState, q_sp: Quat, yawrate_ff: float) -> Vec3:
        """Body-rate setpoint of the attitude P loop, with the world-z yaw-rate feed-forward."""
        qx, qy, qz, qw = st.orientation
        sx, sy, sz, sw = q_sp
        # Attitude error q_e = q^-1 * q_sp; 2 * imag(q_e) is the rotation vector for small errors.
        ex = qw * sx - qx * sw - qy * sz + qz * sy
        ey = qw * sy + qx * sz - qy * sw - qz * sx
        ez = qw * sz - qx * sy + qy * sx - qz * sw
        ew = qw * sw + qx * sx + qy * sy + qz * sz
        k = 2.0 * self.att_p if ew >= 0.0 else -2.0 * self.att_p
        rx = k * ex
        ry = k * ey
        rz = k * ez
        r = yawrate_ff
        if r != 0.0:  # world-z yaw rate expressed in the body frame
            rx += r * 2.0 * (qx * qz - qw * qy)
            ry += r * 2.0 * (qy * qz + qw * qx)
            rz += r * (1.0 - 2.0 * (qx * qx + qy * qy))
        return (rx, ry, rz)

    def run(self, dt: float, st: VehicleState, q_sp: Quat, thrust: float, yawrate_ff: float,
            rate_sp: Optional[Vec3], lim_yawrate: float) -> Rotor4:
        """One step: rotor speed commands. rate_sp (rate offboard) replaces the attitude loop's output."""
        rx, ry, rz = self.rates_from_attitude(st, q_sp, yawrate_ff) if rate_sp is None else rate_sp
        rx = _clip(rx, self.rate_max)
        ry = _clip(ry, self.rate_max)
        rz = _clip(rz, lim_yawrate)
        wx, wy, wz = st.angular_velocity
        erx = rx - wx
        ery = ry - wy
        erz = rz - wz
        if dt > 0.0:
            pwx, pwy, pwz = self.w_prev
            inv = 1.0 / dt
            self.dw = dwx, dwy, dwz = ((wx - pwx) * inv, (wy - pwy) * inv, (wz - pwz) * inv)
            if not self.mixer.saturated:  # anti-windup: freeze the integrators while the mixer clips
                lx, ly, lz = RATE_I_LIMIT
                self.rix = _clip(self.rix + RATE_I[0] * erx * dt, lx)
                self.riy = _clip(self.riy + RATE_I[1] * ery * dt, ly)
                self.riz = _clip(self.riz + RATE_I[2] * erz * dt, lz)
        else:
            dwx, dwy, dwz = self.dw
        self.w_prev = (wx, wy, wz)
        jx, jy, jz = self._vp.inertia
        tx = jx * (RATE_P[0] * erx + self.rix - RATE_D[0] * dwx)
        ty = jy * (RATE_P[1] * ery + self.riy - RATE_D[1] * dwy)
        tz = jz * (RATE_P[2] * erz + self.riz - RATE_D[2] * dwz)
        return self.mixer.mix(thrust, tx, ty, tz)
