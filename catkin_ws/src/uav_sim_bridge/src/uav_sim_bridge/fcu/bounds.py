"""The bounds every input to the simulator is held to, in one place (no ROS).

PX4 takes any finite position; a point tens of kilometres from the map origin is, in a simulated field of a few
hundred metres, a unit or frame bug (degrees for metres, a 1e7 scale applied twice), and a teleport there or a
twist of 1e307 m/s turns the physics state into NaN. So setpoints, reposition targets, takeoff altitudes, homes,
mission items and teleports are refused beyond these bounds, with a message that names the bound. Each bound
stricter than PX4 has a row in docs/px4_compatibility.md.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

MAX_POSITION_NORM = 10000.0  # m from the map origin: setpoints, reposition, takeoff, home, mission items, teleports
MAX_VELOCITY_NORM = 50.0  # m/s: a setpoint's velocity
MAX_ACCELERATION_NORM = 50.0  # m/s^2: a setpoint's acceleration
MAX_YAW_RATE = 20.0  # rad/s: a setpoint's yaw rate
MAX_MODEL_SPEED = 100.0  # m/s: the linear twist a teleport (gazebo set_model_state) may give a body
MAX_MODEL_RATE = 50.0  # rad/s: its angular twist


def vector_problem(name: str, vec: Sequence[float], limit: float, unit: str) -> Optional[str]:
    """Why ``vec`` (numbers) is refused -- not numbers, not finite, or longer than ``limit`` ``unit`` -- or None."""
    try:
        comps = [float(c) for c in vec]
    except (TypeError, ValueError):
        return f"{name} must be numbers, got {vec!r}"
    if not all(math.isfinite(c) for c in comps):
        return f"{name} contains NaN or inf"
    norm = math.hypot(*comps)  # no overflow to inf for 1e307
    if norm > limit:
        return f"{name} of {norm:.6g} {unit} is beyond the bound of {limit:g} {unit}"
    return None


def position_problem(name: str, xyz: Sequence[float]) -> Optional[str]:
    """Why a map position (ENU, m) is refused, or None: finite and within MAX_POSITION_NORM of the origin."""
    problem = vector_problem(name, xyz, math.inf, "m")
    if problem is not None:
        return problem
    distance = math.hypot(*(float(c) for c in xyz))
    if distance > MAX_POSITION_NORM:
        return f"{name} is {distance:.6g} m from the origin, beyond the bound of {MAX_POSITION_NORM:g} m"
    return None


def teleport_problem(position: Sequence[float], linear: Sequence[float], angular: Sequence[float]) -> Optional[str]:
    """Why a teleport (position, m; linear twist, m/s; angular twist, rad/s) is refused, or None."""
    return (position_problem("position", position)
            or vector_problem("linear twist", linear, MAX_MODEL_SPEED, "m/s")
            or vector_problem("angular twist", angular, MAX_MODEL_RATE, "rad/s"))
