"""PX4 v1.16's vertical profiles of the AUTO modes, as pure functions of the parameters (no ROS).

* :func:`land_descent_speed`: AUTO.LAND (and RTL's and a mission's landing) descend at MPC_Z_VEL_MAX_DN above
  MPC_LAND_ALT1, at MPC_LAND_SPEED below MPC_LAND_ALT2 and linearly in between, never faster than MPC_Z_V_AUTO_DN
  (flight_mode_manager/tasks/Auto/FlightTaskAuto.cpp _prepareLandSetpoints, and the trajectory smoothing's limit).
  The height is above home: without a range finder PX4's distance to the ground is that (MPC_LAND_ALT3 and
  MPC_LAND_CRWL need one, so they do not apply).
* :func:`rtl_return_altitude`: RTL's return altitude (navigator/rtl.cpp calculate_return_alt_from_cone_half_angle):
  RTL_RETURN_ALT above home, lower inside RTL_MIN_DIST of home within the RTL_CONE_ANG cone, never below the
  vehicle (RTL does not descend before it returns).

Heights in m (map z), speeds in m/s.
"""
from __future__ import annotations

import math
from typing import Mapping


def _interpolate(x: float, x_low: float, x_high: float, y_low: float, y_high: float) -> float:
    """PX4's math::interpolate: y_low at or below x_low, y_high above x_high, linear in between."""
    if x <= x_low:
        return y_low
    if x > x_high:
        return y_high
    return y_low + (x - x_low) / (x_high - x_low) * (y_high - y_low)


def land_descent_speed(height_above_home: float, p: Mapping[str, float]) -> float:
    """The descent rate (m/s, positive down) of a landing at this height above home."""
    alt2 = float(p["MPC_LAND_ALT2"])
    alt1 = max(float(p["MPC_LAND_ALT1"]), alt2)  # PX4 keeps ALT1 >= ALT2
    speed = _interpolate(height_above_home, alt2, alt1, float(p["MPC_LAND_SPEED"]), float(p["MPC_Z_VEL_MAX_DN"]))
    return min(speed, float(p["MPC_Z_V_AUTO_DN"]))


def rtl_return_altitude(distance: float, home_z: float, current_z: float, p: Mapping[str, float]) -> float:
    """RTL's return altitude (map z) from ``distance`` (m, horizontal, to home) for a multicopter."""
    top = home_z + float(p["RTL_RETURN_ALT"])
    cone = float(p["RTL_CONE_ANG"])
    if cone <= 0.0:
        return max(current_z, top)
    acc_rad = float(p["NAV_ACC_RAD"])
    alt = top
    if distance <= acc_rad:
        alt = home_z + 2.0 * distance
    else:
        if distance <= float(p["RTL_MIN_DIST"]):
            half = math.radians(min(max(cone, 1.0), 89.0))
            alt = min(distance / math.tan(half) + home_z, alt)
        alt = max(alt, home_z + 2.0 * acc_rad)
    return current_z if alt < current_z else min(alt, top)  # PX4's constrain(alt, current, top)
