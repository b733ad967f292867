"""z control of thesis 5.1.2 (the blue lines of figure 5.1): average altitude from the downward cloud, PD on it.

The downward depth camera (table 2.1: pitched 90 deg, 10 x 10 points, 3 Hz) looks straight down, so the optical
z of each point is its range along the camera axis. With the UAV tilted by roll phi and pitch theta that range is
longer than the height; the thesis corrects it with

    h_avg_eval = sum_i Pointcloud(z)_i * cos(phi) * cos(theta) / (height * width)

Here the sum runs over the valid points only (NaN / inf = no return, e.g. beyond the far clip) and is divided by
their number: dividing by all height * width points would read a lower altitude the more returns are missing.

Command frame: the thesis's mavros/setpoint_raw/local velocity frame, z up (ENU); vz > 0 climbs.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Optional

import numpy as np

from drone_ml_main import params as _params


def h_avg_from_cloud(cloud_z: Any, roll: float, pitch: float) -> Optional[float]:
    """Average altitude h_avg (m) from the downward cloud's optical z values (any shape, m) and roll, pitch (rad).

    Pass ``cloud[..., 2]`` of the organised cloud. Returns None when no point is valid (no ground in range): the
    caller then has no altitude estimate and must not feed the controller a made-up value.
    """
    z = np.asarray(cloud_z, dtype=float).ravel()
    valid = z[np.isfinite(z)]
    if valid.size == 0:
        return None
    return float(valid.mean() * math.cos(roll) * math.cos(pitch))


class AltitudePID:
    """vz command = p_alt (h_avg_des - h_avg) - d_alt vz, limited to +-vz_limit (m/s).

    Thesis 5.1.2 / table 5.2: the proportional term acts on the altitude error (p_alt in 1/s), the derivative
    gain (d_alt, dimensionless) acts directly on the measured vertical speed from the FCU (m/s, ENU up) rather than
    on the derivative of the error: no derivative kick when h_avg_des changes and no differentiation of the noisy
    3 Hz altitude estimate. No integral term, as in the thesis. ``vz_limit`` is not in the thesis tables: 2 m/s
    keeps a bad altitude reading from commanding a violent climb or dive; the autopilot applies its own vertical
    speed limits on top.
    """

    def __init__(self, h_avg_des: float = 3.5, p_alt: float = 3.0, d_alt: float = 0.7,
                 vz_limit: float = 2.0) -> None:
        if vz_limit <= 0.0:
            raise ValueError(f"vz_limit must be positive, got {vz_limit}")
        self.h_avg_des = float(h_avg_des)
        self.p_alt = float(p_alt)
        self.d_alt = float(d_alt)
        self.vz_limit = float(vz_limit)

    @classmethod
    def from_params(cls, params: Optional[Dict[str, Any]] = None, vz_limit: float = 2.0) -> "AltitudePID":
        """Controller with h_avg_des, p_alt, d_alt of table 5.2 (Iris_param.yaml / ROS parameters)."""
        return cls(h_avg_des=_params.get_float("h_avg_des", params), p_alt=_params.get_float("p_alt", params),
                   d_alt=_params.get_float("d_alt", params), vz_limit=vz_limit)

    def command(self, h_avg: float, vz_measured: float) -> float:
        """vz command (m/s, up positive) for the altitude estimate h_avg (m) and the measured vz (m/s, up)."""
        if not (math.isfinite(h_avg) and math.isfinite(vz_measured)):
            raise ValueError(f"h_avg and vz_measured must be finite, got {h_avg}, {vz_measured}")
        vz_cmd = self.p_alt * (self.h_avg_des - h_avg) - self.d_alt * vz_measured
        return max(-self.vz_limit, min(self.vz_limit, vz_cmd))
