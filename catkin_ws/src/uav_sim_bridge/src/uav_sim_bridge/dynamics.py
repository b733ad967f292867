"""Pure-Python rigid-body quadrotor: the deterministic reference plant for the flight-controller tests.

The real simulator integrates the vehicle in PyBullet; this module integrates the same vehicle model
(vehicle.MotorModel, vehicle.rotor_wrench, linear drag, gravity 9.81 m/s^2) with semi-implicit Euler
so unit tests can close the loop without PyBullet or ROS.

Frames: position and velocity in ``map`` (ENU, m, m/s), orientation is the quaternion (x, y, z, w)
rotating ``base_link`` (FLU) vectors into map, angular velocity in base_link (rad/s).

Ground contact is deliberately simple: the centre of gravity cannot go below ground + rest_height; while
the vehicle presses on the ground (net rotor lift below the weight) the landing gear holds it level
(roll and pitch are removed, rates zeroed) and Coulomb friction brakes horizontal motion. That is enough
to sit, take off and land; it does not model tipping over or sloped-ground attitude.
"""
from __future__ import annotations

import math
from typing import Callable, Optional, Sequence, Union

from .vehicle import VehicleState
from uav_common.frames import Quat, Vec3, quat_from_euler, rotate, rotate_inverse
from .vehicle import GRAVITY, IRIS, IrisParams, MotorModel, rotor_wrench

GroundModel = Union[float, Callable[[float, float], float]]


class RigidBodyQuad:
    """Six-degree-of-freedom quadrotor with motor lag and a flat or height-map ground.

    Args:
        params: vehicle parameters.
        ground: ground height in map z (m), either a constant or a function (x, y) -> height.
        position: initial centre-of-gravity position (map ENU, m); default: standing on the ground at the
            origin.
        yaw: initial heading (rad, ENU).
        friction: Coulomb friction coefficient between landing gear and ground.
    """

    def __init__(self, params: IrisParams = IRIS, ground: GroundModel = 0.0,
                 position: Optional[Sequence[float]] = None, yaw: float = 0.0, friction: float = 0.8) -> None:
        self.params = params
        self._ground = ground
        self.friction = friction
        self.motors = MotorModel(params)
        if position is None:
            position = (0.0, 0.0, self.ground_height(0.0, 0.0) + params.rest_height)
        self.position: Vec3 = (float(position[0]), float(position[1]), float(position[2]))
        self.velocity: Vec3 = (0.0, 0.0, 0.0)
        self.orientation: Quat = quat_from_euler(0.0, 0.0, yaw)
        self.angular_velocity: Vec3 = (0.0, 0.0, 0.0)
        self.in_contact = False
        self.time = 0.0

    def ground_height(self, x: float, y: float) -> float:
        """Ground height (map z, m) at (x, y)."""
        g = self._ground
        return g(x, y) if callable(g) else float(g)

    def ground_height_here(self) -> float:
        """Ground height under the vehicle's current position."""
        return self.ground_height(self.position[0], self.position[1])

    def vehicle_state(self) -> VehicleState:
        """Snapshot for FlightController.update()."""
        return VehicleState(self.position, self.velocity, self.orientation, self.angular_velocity)

    def step(self, dt: float, rotor_commands: Sequence[float]) -> None:
        """Advance the vehicle by dt seconds with the given rotor speed commands (rad/s)."""
        p = self.params
        m = p.mass
        omegas = self.motors.step(rotor_commands, dt)
        (fxr, fyr, fzr), (tx, ty, tz) = rotor_wrench(omegas, p)

        q = self.orientation
        vx, vy, vz = self.velocity
        cx, cy, cz = p.linear_drag
        vb = rotate_inverse(q, (vx, vy, vz))
        fw = rotate(q, (fxr - cx * vb[0], fyr - cy * vb[1], fzr - cz * vb[2]))
        ax = fw[0] / m
        ay = fw[1] / m
        az = fw[2] / m - GRAVITY

        # Euler's rotation equations in the body frame: J dw/dt = tau - w x (J w).
        jx, jy, jz = p.inertia
        wx, wy, wz = self.angular_velocity
        hx, hy, hz = jx * wx, jy * wy, jz * wz
        wx, wy, wz = (
            wx + dt * (tx - (wy * hz - wz * hy)) / jx,
            wy + dt * (ty - (wz * hx - wx * hz)) / jy,
            wz + dt * (tz - (wx * hy - wy * hx)) / jz,
        )

        # Semi-implicit Euler: new velocity moves the position.
        vx += ax * dt
        vy += ay * dt
        vz += az * dt
        px, py, pz = self.position
        px += vx * dt
        py += vy * dt
        pz += vz * dt

        # Attitude: q <- q * exp(w dt / 2), the exact rotation for a constant body rate over the step.
        rate = math.sqrt(wx * wx + wy * wy + wz * wz)
        angle = rate * dt
        if angle > 1e-12:
            s = math.sin(0.5 * angle) / rate
            dqx, dqy, dqz, dqw = wx * s, wy * s, wz * s, math.cos(0.5 * angle)
            qx, qy, qz, qw = q
            q = (
                qw * dqx + qx * dqw + qy * dqz - qz * dqy,
                qw * dqy - qx * dqz + qy * dqw + qz * dqx,
                qw * dqz + qx * dqy - qy * dqx + qz * dqw,
                qw * dqw - qx * dqx - qy * dqy - qz * dqz,
            )
            n = 1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            q = (q[0] * n, q[1] * n, q[2] * n, q[3] * n)

        # Ground contact: no penetration, inelastic touchdown, friction and level landing gear.
        floor = self.ground_height(px, py) + p.rest_height
        self.in_contact = pz <= floor
        if self.in_contact:
            pz = floor
            if vz < 0.0:
                vz = 0.0
            normal = m * GRAVITY - fw[2]  # ground reaction needed to stop the vehicle sinking
            if normal > 0.0:
                dv = self.friction * normal / m * dt
                speed = math.hypot(vx, vy)
                if speed <= dv:
                    vx = vy = 0.0
                else:
                    f = 1.0 - dv / speed
                    vx *= f
                    vy *= f
                # Keep only the heading: the gear stands flat on the ground and stops all rotation.
                qx, qy, qz, qw = q
                yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
                q = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
                wx = wy = wz = 0.0

        self.position = (px, py, pz)
        self.velocity = (vx, vy, vz)
        self.orientation = q
        self.angular_velocity = (wx, wy, wz)
        self.time += dt
