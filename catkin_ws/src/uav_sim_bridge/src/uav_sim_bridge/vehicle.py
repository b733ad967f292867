"""3DR Iris quadrotor model: parameters, motor lag, rotor wrench and the inverse mixer.

Frames and units: body vectors are ``base_link`` FLU (x forward, y left, z up), SI units throughout
(kg, m, s, N, N m, rad/s). Rotor order is the PX4 quad-X motor order, which is also the Gazebo Iris
rotor order: 0 front-right, 1 rear-left, 2 front-left, 3 rear-right.

Spin directions follow the PX4 Iris: rotors 0 and 1 turn counter-clockwise seen from above, rotors 2 and
3 clockwise. A rotor's drag reaction on the body is opposite to its spin, so a counter-clockwise rotor
yaws the body clockwise (negative z torque in FLU): to yaw left the clockwise pair speeds up.

Everything called per physics step (MotorModel.step, rotor_wrench, Mixer.mix) uses plain floats and
tuples: at 240 Hz inside a Python loop numpy's per-call overhead on 4-vectors costs more than the maths.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

Vec3 = Tuple[float, float, float]
Quat = Tuple[float, float, float, float]
Rotor4 = Tuple[float, float, float, float]

GRAVITY = 9.81  # m/s^2, the value the whole simulator uses


@dataclass(frozen=True)
class IrisParams:
    """Physical parameters of the Iris (values from the PX4 SITL Gazebo Iris model unless noted).

    Attributes:
        mass: kg.
        inertia: principal moments (Ixx, Iyy, Izz) about the FLU axes at the centre of gravity, kg m^2.
        body_size: collision box (length x, width y, height z), m.
        rotor_positions: rotor hub (x, y) in FLU relative to the centre of gravity, m, PX4 motor order.
        rotor_directions: +1 counter-clockwise seen from above, -1 clockwise.
        thrust_coefficient: k_f, thrust = k_f * omega^2 (N / (rad/s)^2).
        moment_constant: rotor drag moment per newton of thrust, m (yaw torque = 0.06 * thrust).
        max_rotor_speed: rad/s.
        idle_rotor_speed: rad/s the motors keep while armed, like PX4's armed idle output. Its thrust
            (4 x 0.13 N) is far below the weight, so an armed idle vehicle stays on the ground.
        motor_time_constant: first-order rotor-speed lag, s. 0.02 s sits between the Gazebo Iris
            spin-up (0.0125 s) and spin-down (0.025 s) constants; one symmetric constant keeps the
            motor a single linear first-order system, which the rate-loop tuning assumes.
        linear_drag: per body axis (x, y, z) force = -c * body velocity, N s/m. In-plane 0.25: the Gazebo
            Iris rotor drag (8.06e-5 N s/m per rad/s of rotor speed) at hover speed (~794 rad/s) on four
            rotors gives 0.26 N s/m. Vertical 0.15: the body and rotor disks resist axial flow less than
            in-plane rotor drag; the value only shapes the climb/descent transient.
        rest_height: height of the centre of gravity above the ground when the vehicle stands on its
            landing gear, m (half the body box height: the box sits on the ground).
    """

    mass: float = 1.5
    inertia: Vec3 = (0.029125, 0.029125, 0.055225)
    body_size: Vec3 = (0.47, 0.47, 0.11)
    rotor_positions: Tuple[Tuple[float, float], ...] = ((0.13, -0.22), (-0.13, 0.20), (0.13, 0.22), (-0.13, -0.20))
    rotor_directions: Tuple[int, ...] = (1, 1, -1, -1)
    thrust_coefficient: float = 5.84e-06
    moment_constant: float = 0.06
    max_rotor_speed: float = 1100.0
    idle_rotor_speed: float = 150.0
    motor_time_constant: float = 0.02
    linear_drag: Vec3 = (0.25, 0.25, 0.15)
    rest_height: float = 0.055

    @property
    def max_rotor_thrust(self) -> float:
        """Thrust of one rotor at max_rotor_speed, N."""
        return self.thrust_coefficient * self.max_rotor_speed ** 2

    @property
    def max_total_thrust(self) -> float:
        """Collective thrust with all rotors at max_rotor_speed, N."""
        return 4.0 * self.max_rotor_thrust

    @property
    def hover_thrust(self) -> float:
        """Collective thrust that balances the weight, N."""
        return self.mass * GRAVITY

    @property
    def hover_rotor_speed(self) -> float:
        """Equal rotor speed that balances the weight, rad/s."""
        return math.sqrt(self.hover_thrust / (4.0 * self.thrust_coefficient))


IRIS = IrisParams()


class MotorModel:
    """First-order lag on the four rotor speeds (rad/s), clamped to [0, max_rotor_speed]."""

    def __init__(self, params: IrisParams = IRIS, speeds: Optional[Sequence[float]] = None) -> None:
        self._tau = params.motor_time_constant
        self._max = params.max_rotor_speed
        self._dt_cached = -1.0
        self._alpha = 1.0
        self.speeds: Rotor4 = (0.0, 0.0, 0.0, 0.0)
        self.reset(speeds)

    def reset(self, speeds: Optional[Sequence[float]] = None) -> None:
        """Set the rotor speeds directly (default: stopped)."""
        if speeds is None:
            self.speeds = (0.0, 0.0, 0.0, 0.0)
        else:
            m = self._max
            self.speeds = tuple(min(max(float(s), 0.0), m) for s in speeds)  # type: ignore[assignment]

    def step(self, commands: Sequence[float], dt: float) -> Rotor4:
        """Advance the rotors by dt seconds towards the commanded speeds; returns the new speeds."""
        if dt != self._dt_cached:
            # Exact discretisation of the lag, so the response does not depend on the step size.
            self._dt_cached = dt
            self._alpha = 1.0 - math.exp(-dt / self._tau) if self._tau > 0.0 else 1.0
        a = self._alpha
        m = self._max
        s0, s1, s2, s3 = self.speeds
        c0, c1, c2, c3 = commands
        # Clamp the command (not only the state) so an out-of-range command cannot overshoot.
        c0 = 0.0 if c0 < 0.0 else (m if c0 > m else c0)
        c1 = 0.0 if c1 < 0.0 else (m if c1 > m else c1)
        c2 = 0.0 if c2 < 0.0 else (m if c2 > m else c2)
        c3 = 0.0 if c3 < 0.0 else (m if c3 > m else c3)
        self.speeds = (s0 + a * (c0 - s0), s1 + a * (c1 - s1), s2 + a * (c2 - s2), s3 + a * (c3 - s3))
        return self.speeds


def rotor_thrusts(omegas: Sequence[float], params: IrisParams = IRIS) -> Rotor4:
    """Per-rotor thrust (N, along body +z) for the four rotor speeds (rad/s)."""
    kf = params.thrust_coefficient
    w0, w1, w2, w3 = omegas
    return (kf * w0 * w0, kf * w1 * w1, kf * w2 * w2, kf * w3 * w3)


def rotor_wrench(omegas: Sequence[float], params: IrisParams = IRIS) -> Tuple[Vec3, Vec3]:
    """Total rotor force and torque on the body, both in base_link FLU, about the centre of gravity.

    Thrust acts along body +z at each hub: torque = r x (0, 0, T) = (y T, -x T, 0), plus the rotor drag
    moment -direction * moment_constant * T about z.
    """
    kf = params.thrust_coefficient
    km = params.moment_constant
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = params.rotor_positions
    d0, d1, d2, d3 = params.rotor_directions
    w0, w1, w2, w3 = omegas
    t0, t1, t2, t3 = kf * w0 * w0, kf * w1 * w1, kf * w2 * w2, kf * w3 * w3
    force = (0.0, 0.0, t0 + t1 + t2 + t3)
    torque = (
        y0 * t0 + y1 * t1 + y2 * t2 + y3 * t3,
        -(x0 * t0 + x1 * t1 + x2 * t2 + x3 * t3),
        -km * (d0 * t0 + d1 * t1 + d2 * t2 + d3 * t3),
    )
    return force, torque


def linear_drag_body(velocity_body: Sequence[float], params: IrisParams = IRIS) -> Vec3:
    """Linear aerodynamic drag force in base_link FLU (N) for the body-frame velocity (m/s)."""
    cx, cy, cz = params.linear_drag
    return (-cx * velocity_body[0], -cy * velocity_body[1], -cz * velocity_body[2])


def _invert4(m: List[List[float]]) -> List[List[float]]:
    """Inverse of a 4x4 matrix by Gauss-Jordan elimination with partial pivoting (construction time only)."""
    n = 4
    a = [list(map(float, row)) + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(m)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(a[r][col]))
        if abs(a[pivot][col]) < 1e-12:
            raise ValueError("rotor allocation matrix is singular")
        a[col], a[pivot] = a[pivot], a[col]
        p = a[col][col]
        a[col] = [v / p for v in a[col]]
        for r in range(n):
            if r != col:
                f = a[r][col]
                if f != 0.0:
                    a[r] = [vr - f * vc for vr, vc in zip(a[r], a[col])]
    return [row[n:] for row in a]


class Mixer:
    """Inverse allocation: collective thrust (N, body +z) and body torques (N m, FLU) -> rotor speeds (rad/s).

    Saturation follows PX4's multicopter mixer without airmode: roll/pitch are mixed with the collective
    first; if their spread does not fit between idle and full thrust they are scaled down, otherwise the
    collective is shifted (a thrust boost or cut) to fit them. Yaw gets only the headroom that is left,
    so thrust and roll/pitch authority win over yaw. The lower limit is the armed idle speed.
    """

    def __init__(self, params: IrisParams = IRIS) -> None:
        self._kf = params.thrust_coefficient
        self._t_min = params.thrust_coefficient * params.idle_rotor_speed ** 2
        self._t_max = params.max_rotor_thrust
        km = params.moment_constant
        alloc = [
            [1.0, 1.0, 1.0, 1.0],
            [y for _, y in params.rotor_positions],
            [-x for x, _ in params.rotor_positions],
            [-km * d for d in params.rotor_directions],
        ]
        inv = _invert4(alloc)
        # Column-wise coefficients: rotor i thrust = c_t[i] T + c_x[i] tx + c_y[i] ty + c_z[i] tz.
        self._ct = tuple(inv[i][0] for i in range(4))
        self._cx = tuple(inv[i][1] for i in range(4))
        self._cy = tuple(inv[i][2] for i in range(4))
        self._cz = tuple(inv[i][3] for i in range(4))
        self.saturated = False  # True if the last mix had to reduce roll/pitch, shift thrust or cut yaw

    @property
    def max_rotor_thrust(self) -> float:
        """Per-rotor thrust at the maximum speed, N."""
        return self._t_max

    def mix(self, thrust: float, tx: float, ty: float, tz: float) -> Rotor4:
        """Rotor speed commands (rad/s) for the wrench, saturated by the priority described in the class doc."""
        ct0, ct1, ct2, ct3 = self._ct
        cx0, cx1, cx2, cx3 = self._cx
        cy0, cy1, cy2, cy3 = self._cy
        cz0, cz1, cz2, cz3 = self._cz
        t_min = self._t_min
        t_max = self._t_max
        sat = False

        r0 = cx0 * tx + cy0 * ty
        r1 = cx1 * tx + cy1 * ty
        r2 = cx2 * tx + cy2 * ty
        r3 = cx3 * tx + cy3 * ty
        span = max(r0, r1, r2, r3) - min(r0, r1, r2, r3)
        room = t_max - t_min
        if span > room:
            s = room / span
            r0 *= s
            r1 *= s
            r2 *= s
            r3 *= s
            sat = True
        u0 = ct0 * thrust + r0
        u1 = ct1 * thrust + r1
        u2 = ct2 * thrust + r2
        u3 = ct3 * thrust + r3
        lo = min(u0, u1, u2, u3)
        hi = max(u0, u1, u2, u3)
        shift = 0.0
        if lo < t_min:
            shift = t_min - lo
        elif hi > t_max:
            shift = t_max - hi
        if shift != 0.0:
            u0 += shift
            u1 += shift
            u2 += shift
            u3 += shift
            sat = True

        y0 = cz0 * tz
        y1 = cz1 * tz
        y2 = cz2 * tz
        y3 = cz3 * tz
        k = 1.0
        # Largest fraction of the yaw demand that keeps every rotor inside [t_min, t_max].
        for u, y in ((u0, y0), (u1, y1), (u2, y2), (u3, y3)):
            if y > 0.0:
                lim = (t_max - u) / y
            elif y < 0.0:
                lim = (t_min - u) / y
            else:
                continue
            if lim < k:
                k = lim
        if k < 1.0:
            sat = True
            if k < 0.0:
                k = 0.0
        u0 += k * y0
        u1 += k * y1
        u2 += k * y2
        u3 += k * y3
        self.saturated = sat

        inv_kf = 1.0 / self._kf
        # Float rounding can leave u a hair outside the range; clamp before the square root.
        u0 = t_min if u0 < t_min else (t_max if u0 > t_max else u0)
        u1 = t_min if u1 < t_min else (t_max if u1 > t_max else u1)
        u2 = t_min if u2 < t_min else (t_max if u2 > t_max else u2)
        u3 = t_min if u3 < t_min else (t_max if u3 > t_max else u3)
        sqrt = math.sqrt
        return (sqrt(u0 * inv_kf), sqrt(u1 * inv_kf), sqrt(u2 * inv_kf), sqrt(u3 * inv_kf))


@dataclass
class VehicleState:
    """True vehicle state the simulator hands to the controller.

    position: map ENU (m); velocity: map ENU (m/s); orientation: quaternion (x, y, z, w) base_link -> map;
    angular_velocity: base_link FLU (rad/s).
    """

    position: Vec3
    velocity: Vec3
    orientation: Quat
    angular_velocity: Vec3
