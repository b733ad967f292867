"""PX4's multicopter position controller: position P -> velocity PID -> thrust vector -> attitude setpoint.

Runs at the flight controller's outer rate. What a flight mode asks of it is a :class:`Targets` (per axis a
position, velocity and acceleration target, each None when not controlled, a heading or a yaw rate, and the
speed limits of the mode). Frames: map ENU (m, m/s, m/s^2), yaw ENU (rad). Plain floats only: this runs in the
simulator's physics loop, and the order of the arithmetic is part of the golden missions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Optional, Tuple

from uav_common.frames import Quat, Vec3, quat_multiply, wrap_pi
from ..vehicle import GRAVITY, IrisParams, VehicleState
from .setpoints import OptVec3

TAKEOFF_TRIGGER_VEL = 0.2  # m/s: the smallest climb-rate limit during the smooth-takeoff ramp
XY_INT_LIMIT = 3.0  # m/s^2
Z_INT_LIMIT = 4.0  # m/s^2
ACC_EST_FILTER = 0.5  # first-order smoothing of the differentiated velocity (velocity D term)
YAW_LEAD_LIMIT = 0.5  # rad: an integrated yaw setpoint stays this close to the heading


@dataclass
class Targets:
    """A mode's request for one outer step: targets per axis (None = not controlled on that level) and limits."""

    tp: OptVec3 = (None, None, None)  # position, m
    tv: OptVec3 = (None, None, None)  # velocity (feed-forward with a position), m/s
    ta: OptVec3 = (None, None, None)  # acceleration (feed-forward), m/s^2
    yaw: Optional[float] = None  # heading, rad; None = integrate yawrate
    yawrate: float = 0.0  # rad/s
    lim_xy: float = 0.0  # m/s
    lim_up: float = 0.0  # m/s
    lim_dn: float = 0.0  # m/s
    lim_yawrate: float = 0.0  # rad/s


def quat_from_axes(xb: Vec3, yb: Vec3, zb: Vec3) -> Quat:
    """Quaternion (x, y, z, w) of the rotation whose matrix columns are the body axes in map."""
    m00, m10, m20 = xb
    m01, m11, m21 = yb
    m02, m12, m22 = zb
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 0.5 / math.sqrt(tr + 1.0)
        return ((m21 - m12) * s, (m02 - m20) * s, (m10 - m01) * s, 0.25 / s)
    if m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        return (0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s)
    if m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        return ((m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s)
    s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
    return ((m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s)


def attitude_from_thrust(ax: float, ay: float, azt: float, yaw_sp: float, q: Quat, yaw_weight: float) -> Quat:
    """Attitude setpoint for a thrust direction and heading (PX4 bodyzToAttitude), then PX4's reduced attitude:
    the tilt first, the yaw part weighted by MC_YAW_P / MC_ROLL_P from the current attitude q."""
    tn = math.sqrt(ax * ax + ay * ay + azt * azt)
    zbx, zby, zbz = ax / tn, ay / tn, azt / tn
    cy = math.cos(yaw_sp)
    sy = math.sin(yaw_sp)
    ybx, yby, ybz = -zbz * sy, zbz * cy, zbx * sy - zby * cy  # z_b x (cos yaw, sin yaw, 0)
    n = math.sqrt(ybx * ybx + yby * yby + ybz * ybz)
    ybx /= n
    yby /= n
    ybz /= n
    xb = (yby * zbz - ybz * zby, ybz * zbx - ybx * zbz, ybx * zby - yby * zbx)
    qd = quat_from_axes(xb, (ybx, yby, ybz), (zbx, zby, zbz))
    qx, qy, qz, qw = q
    ezx = 2.0 * (qx * qz + qw * qy)
    ezy = 2.0 * (qy * qz - qw * qx)
    ezz = 1.0 - 2.0 * (qx * qx + qy * qy)
    dot = ezx * zbx + ezy * zby + ezz * zbz
    if dot > -0.999:
        crx = ezy * zbz - ezz * zby
        cry = ezz * zbx - ezx * zbz
        crz = ezx * zby - ezy * zbx
        w = 1.0 + dot
        n = math.sqrt(crx * crx + cry * cry + crz * crz + w * w)
        q_red = quat_multiply((crx / n, cry / n, crz / n, w / n), q)
        mx, my, mz, mw = quat_multiply((-q_red[0], -q_red[1], -q_red[2], q_red[3]), qd)
        if mw < 0.0:
            mz, mw = -mz, -mw
        mw = min(mw, 1.0)
        mz = max(-1.0, min(mz, 1.0))
        qd = quat_multiply(q_red, (0.0, 0.0, math.sin(yaw_weight * math.asin(mz)),
                                   math.cos(yaw_weight * math.acos(mw))))
    return qd


class PositionController:
    """Integrators, the velocity-derivative estimate and the yaw setpoint of PX4's position controller.

    :param vehicle: the airframe (its mass and thrust range set the acceleration limits).
    """

    def __init__(self, vehicle: IrisParams) -> None:
        self._vp = vehicle
        self.restart()

    def restart(self) -> None:
        """Boot state."""
        self.yaw_sp = 0.0  # rad, the heading the attitude setpoint points at
        self.vsp_z = 0.0  # m/s, the vertical velocity setpoint of the last step (the land detector reads it)
        self.reset()

    def reset(self) -> None:
        """Forget the integrators and the derivative estimate (arming, teleport, takeoff)."""
        self.ix = self.iy = self.iz = 0.0
        self.aex = self.aey = self.aez = 0.0
        self.v_prev: Optional[Vec3] = None

    def clear_integrators(self) -> None:
        self.ix = self.iy = self.iz = 0.0

    def configure(self, p: Mapping[str, float]) -> None:
        """Gains and limits from the PX4 parameters (MPC_*, MC_ROLL_P, MC_YAW_P)."""
        vp = self._vp
        self.k_xy = float(p["MPC_XY_P"])
        self.k_z = float(p["MPC_Z_P"])
        self.kv_xy = float(p["MPC_XY_VEL_P_ACC"])
        self.ki_xy = float(p["MPC_XY_VEL_I_ACC"])
        self.kd_xy = float(p["MPC_XY_VEL_D_ACC"])
        self.kv_z = float(p["MPC_Z_VEL_P_ACC"])
        self.ki_z = float(p["MPC_Z_VEL_I_ACC"])
        self.kd_z = float(p["MPC_Z_VEL_D_ACC"])
        self.tan_tilt = math.tan(math.radians(float(p["MPC_TILTMAX_AIR"])))
        self.a_max = float(p["MPC_THR_MAX"]) * vp.max_total_thrust / vp.mass
        self.a_min = min(float(p["MPC_THR_MIN"]) * vp.max_total_thrust / vp.mass, self.a_max)
        roll_p = float(p["MC_ROLL_P"])
        # PX4: yaw is weighted by MC_YAW_P / MC_ROLL_P in the reduced-attitude controller.
        self.yaw_w = min(max(float(p["MC_YAW_P"]) / roll_p, 0.0), 1.0) if roll_p > 0.0 else 0.0
        self.ramp_t = float(p["MPC_TKO_RAMP_T"])

    def run(self, t: float, dt: float, st: VehicleState, yaw: float, tg: Targets, landed: Optional[bool],
            tko_t0: float) -> Tuple[Quat, float, float]:
        """One step: (attitude setpoint, collective thrust N, yaw-rate feed-forward rad/s)."""
        self._update_derivative(dt, st.velocity)
        fax, fay, faz = (a if a is not None else 0.0 for a in tg.ta)
        lim_up = tg.lim_up
        if self.ramp_t > 0.0 and t - tko_t0 < self.ramp_t:
            # PX4 smooth takeoff: the climb-rate limit ramps up after spool-up.
            lim_up = max(TAKEOFF_TRIGGER_VEL, lim_up * (t - tko_t0) / self.ramp_t)
        ax, ay, exv, eyv, xy_vel = self._horizontal(st, tg, fax, fay)
        if landed:
            # Still on the ground during spool-up: no tilting, no horizontal integration (PX4 takeoff).
            ax = ay = 0.0
            xy_vel = False
            self.ix = self.iy = 0.0
        az, ezv, z_vel = self._vertical(st, tg, lim_up, faz)
        # Thrust limits first, then tilt: vertical thrust has priority over horizontal (PX4).
        azt = az + GRAVITY
        sat_hi = azt > self.a_max
        sat_lo = azt < self.a_min
        if sat_hi:
            azt = self.a_max
        elif sat_lo:
            azt = self.a_min
        ax, ay, sat_xy = self._limit_tilt(ax, ay, azt)
        # Integrators with anti-windup: stop integrating into a saturated direction.
        if z_vel and dt > 0.0 and not ((sat_hi and ezv > 0.0) or (sat_lo and ezv < 0.0)):
            iz = self.iz + self.ki_z * ezv * dt
            self.iz = Z_INT_LIMIT if iz > Z_INT_LIMIT else (-Z_INT_LIMIT if iz < -Z_INT_LIMIT else iz)
        if xy_vel and dt > 0.0 and not sat_xy:
            self._integrate_xy(exv, eyv, dt)
        rate = self._heading(dt, yaw, tg)
        thrust = self._vp.mass * math.sqrt(ax * ax + ay * ay + azt * azt)
        return attitude_from_thrust(ax, ay, azt, self.yaw_sp, st.orientation, self.yaw_w), thrust, rate

    def _update_derivative(self, dt: float, v: Vec3) -> None:
        """Velocity derivative for the D terms (smoothed finite difference)."""
        vx, vy, vz = v
        vp = self.v_prev
        if vp is not None and dt > 0.0:
            a = ACC_EST_FILTER
            inv = 1.0 / dt
            self.aex += a * ((vx - vp[0]) * inv - self.aex)
            self.aey += a * ((vy - vp[1]) * inv - self.aey)
            self.aez += a * ((vz - vp[2]) * inv - self.aez)
        self.v_prev = (vx, vy, vz)

    def _horizontal(self, st: VehicleState, tg: Targets, fax: float,
                    fay: float) -> Tuple[float, float, float, float, bool]:
        """P on position (+ velocity feed-forward), or velocity, or pure acceleration: (ax, ay, ex, ey, used)."""
        px, py, _ = st.position
        vx, vy, _ = st.velocity
        tpx, tpy, _ = tg.tp
        tvx, tvy, _ = tg.tv
        if tpx is None and tvx is None:
            self.ix = self.iy = 0.0
            return fax, fay, 0.0, 0.0, False
        if tpx is not None:
            vsx = self.k_xy * (tpx - px) + (tvx or 0.0)
            vsy = self.k_xy * (tpy - py) + (tvy or 0.0)  # type: ignore[operator]
        else:
            vsx, vsy = tvx, tvy  # type: ignore[assignment]
        n = math.sqrt(vsx * vsx + vsy * vsy)
        if n > tg.lim_xy:
            f = tg.lim_xy / n
            vsx *= f
            vsy *= f
        exv = vsx - vx
        eyv = vsy - vy
        ax = self.kv_xy * exv + self.ix - self.kd_xy * self.aex + fax
        ay = self.kv_xy * eyv + self.iy - self.kd_xy * self.aey + fay
        return ax, ay, exv, eyv, True

    def _vertical(self, st: VehicleState, tg: Targets, lim_up: float, faz: float) -> Tuple[float, float, bool]:
        """Vertical position P / velocity PID: (az, velocity error, used); sets vsp_z."""
        pz, vz = st.position[2], st.velocity[2]
        tpz, tvz = tg.tp[2], tg.tv[2]
        if tpz is None and tvz is None:
            self.vsp_z = 0.0
            self.iz = 0.0
            return faz, 0.0, False
        vsz = self.k_z * (tpz - pz) + (tvz or 0.0) if tpz is not None else tvz
        if vsz > lim_up:  # type: ignore[operator]
            vsz = lim_up
        elif vsz < -tg.lim_dn:  # type: ignore[operator]
            vsz = -tg.lim_dn
        ezv = vsz - vz  # type: ignore[operator]
        self.vsp_z = vsz  # type: ignore[assignment]
        return self.kv_z * ezv + self.iz - self.kd_z * self.aez + faz, ezv, True

    def _limit_tilt(self, ax: float, ay: float, azt: float) -> Tuple[float, float, bool]:
        """Scale the horizontal acceleration into the tilt limit and the thrust left over by the vertical."""
        ah_max = azt * self.tan_tilt
        room = self.a_max * self.a_max - azt * azt
        ah_room = math.sqrt(room) if room > 0.0 else 0.0
        if ah_room < ah_max:
            ah_max = ah_room
        ah = math.sqrt(ax * ax + ay * ay)
        sat_xy = ah > ah_max
        if sat_xy:
            f = ah_max / ah
            ax *= f
            ay *= f
        return ax, ay, sat_xy

    def _integrate_xy(self, exv: float, eyv: float, dt: float) -> None:
        ix = self.ix + self.ki_xy * exv * dt
        iy = self.iy + self.ki_xy * eyv * dt
        n = math.sqrt(ix * ix + iy * iy)
        if n > XY_INT_LIMIT:
            ix *= XY_INT_LIMIT / n
            iy *= XY_INT_LIMIT / n
        self.ix, self.iy = ix, iy

    def _heading(self, dt: float, yaw: float, tg: Targets) -> float:
        """Absolute yaw, or the yaw rate integrated into a setpoint that stays near the heading; the rate."""
        if tg.yaw is not None:
            self.yaw_sp = tg.yaw
        else:
            ysp = self.yaw_sp + tg.yawrate * dt
            err = wrap_pi(ysp - yaw)
            if err > YAW_LEAD_LIMIT:
                ysp = yaw + YAW_LEAD_LIMIT
            elif err < -YAW_LEAD_LIMIT:
                ysp = yaw - YAW_LEAD_LIMIT
            self.yaw_sp = wrap_pi(ysp)
        return tg.yawrate
