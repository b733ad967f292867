"""x / y / yaw guidance of thesis 5.1.2 (figure 5.1), PID_buffer of 6.2.1, and the 5.3 nearest-target choice.

Called at actuatecomm_rate (10 Hz) with the selected target. Command frame: the thesis's mavros/setpoint_raw/local
velocity frame (2.1.4), level and turning with the UAV heading: FLU axes, vx forward, vy left (m/s), yaw_rate
positive counter-clockwise seen from above (rad/s). z is :mod:`drone_ml_main.control.altitude_control`'s job.

Memory guidance (target in targ_LOC, not seen by the frontal camera):
    yaw_des = atan2(y_t - y, x_t - x) (map ENU), yaw_rate = p_yaw_memory * wrap(yaw_des - yaw);
    vx = forward_speed_memory (2 m/s) once |yaw_des - yaw| <= yaw_lim, else 0 (MEMORY_YAW: turn on the spot).
    The thesis gives no gain for this yaw loop; p_yaw_memory defaults to 1 1/s.

Visual guidance (target seen, PID_state row = [y_cam, x_cam, dist], see :mod:`drone_ml_main.perception.projection`):
    vx = p_tx * (camera_x_targ - PID_state(x)) / dist, always active. PID_state(x) is the optical y coordinate;
    it decreases as the target moves ahead (the camera looks 55 deg down), so a target ahead of the hover point
    gives vx > 0 and one behind gives vx < 0: the UAV moves to bring it to camera_x_targ = 1.6 m, under itself.
    Dividing by dist (thesis "/dist") makes the command saturate at about p_tx * sin(55 deg) = 1.8 m/s far away
    and act as a gain of about p_tx / 2.8 m near the hover point.
    Near (dist < cct): vy = -p_ty_near * PID_state(y) (PID_state(y) = optical x, right positive, and body y is
    left, so the "-" of the thesis strafes toward the target), yaw_rate = 0.
    Far (dist >= cct): vy = 0, yaw_rate = -p_ty_far * bearing, bearing = asin(PID_state(y) / dist) (rad, right
    positive), p_ty_far read as deg/s per rad and converted to rad/s. The thesis text feeds "the same PID_state(n,
    y) signal" (m) to this loop, but its result plots label the signal "heading camera target state [rad]"; with
    metres the loop gain grows with distance (0.61 * dist 1/s at 10 Hz: oscillating beyond ~16 m, unstable beyond
    ~33 m), with the bearing it is 0.61 1/s at any distance, so the bearing is used (``far_yaw_bearing``; False,
    thesis mode: the metres).
    Reached: |PID_state(y)| < pos_toll_outer and |PID_state(x) - camera_x_targ| < pos_toll_outer and both
    horizontal speed components (command frame) < vel_toll_outer; the command is then zero (hover). A reach
    counts only once the target was seen on ``reach_confirm_frames`` calls since visual guidance began (1, the
    thesis: at once): under the 6.2.1 position noise one frame's detection of the cube just reached can be
    associated with the next chosen row, and the UAV, already centred over it, would report that row reached.

PID_buffer (6.2.1): a switch visual -> memory happens only at the pid_buffer_length-th (5th) consecutive call
without the target seen; on the calls before it the last visual command is repeated (never reporting reached).
memory -> visual is immediate. Selecting another target row resets the buffer.

Every command is limited to +-vxy_limit (each axis) and +-yaw_rate_limit; these two limits are not thesis table
values (defaults: linvel_const_s = 3 m/s and angvel_const_s = 90 deg/s, the fast key-control mode).
"""
from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence

import numpy as np

from drone_ml_main import params as _params
from drone_ml_main.memory.allocation import TARG_LOC_EMPTY, free_mask
from drone_ml_main.memory.target_memory import REACHED_FLAG
from drone_ml_main.perception.projection import PID_STATE_DIST, PID_STATE_X, PID_STATE_Y
from uav_common import frames


class GuidanceMode(enum.Enum):
    """Which branch of figure 5.1 produced a command."""

    MEMORY_YAW = "memory_yaw"          # turning toward the stored position, not yet within yaw_lim
    MEMORY_FORWARD = "memory_forward"  # within yaw_lim, flying toward the stored position
    VISUAL_NEAR = "visual_near"        # target seen, dist < cct: x command + strafe
    VISUAL_FAR = "visual_far"          # target seen, dist >= cct: x command + yaw rate

    @property
    def is_visual(self) -> bool:
        return self in (GuidanceMode.VISUAL_NEAR, GuidanceMode.VISUAL_FAR)


@dataclass(frozen=True)
class GuidanceCommand:
    """Velocity command in the yaw-rotated body frame: vx forward, vy left (m/s), yaw_rate CCW (rad/s)."""

    vx: float
    vy: float
    yaw_rate: float
    mode: GuidanceMode
    reached: bool


@dataclass(frozen=True)
class GuidanceParams:
    """Table 5.2 gains and tolerances, SI units (yaw_lim rad; p_ty_far stays deg/s per rad as in the thesis)."""

    cct: float = 7.0                                    # m
    yaw_lim: float = math.radians(15.0)                 # rad
    camera_x_targ: float = 1.6                          # m
    pos_toll_outer: float = 0.07                        # m
    vel_toll_outer: float = 0.07                        # m/s
    p_tx: float = 2.2                                   # [-]; p_tx * (m / m) is read as m/s
    p_ty_far: float = 35.0                              # deg/s per rad of bearing
    p_ty_near: float = 0.5                              # 1/s
    p_yaw_memory: float = 1.0                           # 1/s, not in the thesis
    forward_speed_memory: float = 2.0                   # m/s, thesis 5.1.2
    pid_buffer_length: int = 5                          # calls, thesis 6.2.1
    vxy_limit: float = 3.0                              # m/s per axis
    yaw_rate_limit: float = math.radians(90.0)          # rad/s
    far_yaw_bearing: bool = True                        # False: the thesis's -p_ty_far * PID_state(y) (m)
    reach_confirm_frames: int = 1                       # calls with the target seen before a reach counts

    def __post_init__(self) -> None:
        for name in ("cct", "pos_toll_outer", "vel_toll_outer", "vxy_limit", "yaw_rate_limit"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"GuidanceParams.{name} must be positive, got {getattr(self, name)}")
        if self.pid_buffer_length < 1:
            raise ValueError(f"pid_buffer_length must be >= 1, got {self.pid_buffer_length}")
        if self.reach_confirm_frames < 1:
            raise ValueError(f"reach_confirm_frames must be >= 1, got {self.reach_confirm_frames}")

    @classmethod
    def from_params(cls, params: Optional[Dict[str, Any]] = None, **overrides: Any) -> "GuidanceParams":
        """Table 5.2 values from Iris_param.yaml / ROS parameters; ``overrides`` set the non-thesis fields."""
        values: Dict[str, Any] = dict(
            cct=_params.get_float("cct", params),
            yaw_lim=_params.get_rad("yaw_lim", params),
            camera_x_targ=_params.get_float("camera_x_targ", params),
            pos_toll_outer=_params.get_float("pos_toll_outer", params),
            vel_toll_outer=_params.get_float("vel_toll_outer", params),
            p_tx=_params.get_float("p_tx", params),
            p_ty_far=_params.get_float("p_ty_far", params),
            p_ty_near=_params.get_float("p_ty_near", params),
            vxy_limit=_params.get_float("linvel_const_s", params),
            yaw_rate_limit=_params.get_rad("angvel_const_s", params),
        )
        values.update(overrides)
        return cls(**values)


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))


class TargetGuidance:
    """Stateful figure 5.1 x / y / yaw controller for one selected target row (state: mode and PID_buffer)."""

    def __init__(self, params: Optional[GuidanceParams] = None) -> None:
        self.params = params if params is not None else GuidanceParams()
        self._target_row: Optional[int] = None
        self._last_visual: Optional[GuidanceCommand] = None
        self._pid_buffer = 0
        self._seen_calls = 0  # calls with the target seen since visual guidance began

    def reset(self) -> None:
        """Forget the mode and empty PID_buffer (new target, new episode)."""
        self._target_row = None
        self._last_visual = None
        self._pid_buffer = 0
        self._seen_calls = 0

    @property
    def PID_buffer(self) -> int:
        """Consecutive visual -> memory switch requests held so far (0 .. pid_buffer_length - 1)."""
        return self._pid_buffer

    @property
    def in_visual_mode(self) -> bool:
        return self._last_visual is not None

    def command(self, target_row: int, targ_LOC: Any, uav_xy: Sequence[float], uav_yaw: float,
                pid_state_row: Optional[Sequence[float]], uav_speed_xy: Sequence[float]) -> GuidanceCommand:
        """One control step toward targ_LOC[target_row].

        ``targ_LOC``: (n, 2) memory, m, map ENU. ``uav_xy``: m, map ENU. ``uav_yaw``: rad, ENU (0 = east, CCW).
        ``pid_state_row``: the PID_state row of the target (via store_index), or None when it is not seen now.
        ``uav_speed_xy``: horizontal velocity, m/s, map ENU (rotated here into the command frame for the reached
        test). An empty targ_LOC row with the target not seen gives a zero command in MEMORY_YAW mode.
        """
        loc = np.asarray(targ_LOC, dtype=float).reshape(-1, 2)
        row = int(target_row)
        if not 0 <= row < loc.shape[0]:
            raise IndexError(f"target_row {target_row} out of range 0..{loc.shape[0] - 1}")
        if row != self._target_row:
            self.reset()
            self._target_row = row
        if pid_state_row is not None:
            self._pid_buffer = 0
            self._seen_calls += 1
            speed = frames.enu_to_heading_frame((float(uav_speed_xy[0]), float(uav_speed_xy[1]), 0.0), uav_yaw)
            cmd = self._visual(pid_state_row, speed[0], speed[1])
            self._last_visual = dataclasses.replace(cmd, reached=False)
            if cmd.reached and self._seen_calls < self.params.reach_confirm_frames:
                return self._last_visual  # centred, but not seen long enough to be sure it is this target
            return cmd
        if self._last_visual is not None:
            self._pid_buffer += 1
            if self._pid_buffer < self.params.pid_buffer_length:
                return self._last_visual
            self._last_visual = None
            self._pid_buffer = 0
            self._seen_calls = 0
        return self._memory(loc[row], uav_xy, uav_yaw)

    def _memory(self, target_xy: np.ndarray, uav_xy: Sequence[float], uav_yaw: float) -> GuidanceCommand:
        if bool(free_mask(target_xy, TARG_LOC_EMPTY)):
            return GuidanceCommand(0.0, 0.0, 0.0, GuidanceMode.MEMORY_YAW, False)
        p = self.params
        yaw_des = math.atan2(float(target_xy[1]) - float(uav_xy[1]), float(target_xy[0]) - float(uav_xy[0]))
        yaw_err = frames.wrap_pi(yaw_des - uav_yaw)
        yaw_rate = _clip(p.p_yaw_memory * yaw_err, p.yaw_rate_limit)
        if abs(yaw_err) <= p.yaw_lim:
            return GuidanceCommand(_clip(p.forward_speed_memory, p.vxy_limit), 0.0, yaw_rate,
                                   GuidanceMode.MEMORY_FORWARD, False)
        return GuidanceCommand(0.0, 0.0, yaw_rate, GuidanceMode.MEMORY_YAW, False)

    def _visual(self, pid_state_row: Sequence[float], speed_x: float, speed_y: float) -> GuidanceCommand:
        p = self.params
        state = np.asarray(pid_state_row, dtype=float).ravel()
        if state.shape != (3,) or not np.all(np.isfinite(state)) or state[PID_STATE_DIST] <= 0.0:
            raise ValueError(f"pid_state_row must be [y_cam, x_cam, dist > 0], got {state.tolist()}")
        y_cam, x_cam, dist = float(state[PID_STATE_X]), float(state[PID_STATE_Y]), float(state[PID_STATE_DIST])
        near = dist < p.cct
        mode = GuidanceMode.VISUAL_NEAR if near else GuidanceMode.VISUAL_FAR
        if (abs(x_cam) < p.pos_toll_outer and abs(y_cam - p.camera_x_targ) < p.pos_toll_outer
                and abs(speed_x) < p.vel_toll_outer and abs(speed_y) < p.vel_toll_outer):
            return GuidanceCommand(0.0, 0.0, 0.0, mode, True)
        vx = _clip(p.p_tx * (p.camera_x_targ - y_cam) / dist, p.vxy_limit)
        if near:
            return GuidanceCommand(vx, _clip(-p.p_ty_near * x_cam, p.vxy_limit), 0.0, mode, False)
        signal = math.asin(max(-1.0, min(1.0, x_cam / dist))) if p.far_yaw_bearing else x_cam  # rad, or m (thesis)
        yaw_rate = _clip(-_params.deg_to_rad(p.p_ty_far) * signal, p.yaw_rate_limit)
        return GuidanceCommand(vx, 0.0, yaw_rate, mode, False)


def nearest_target(state_cam: Any, uav_xy: Sequence[float]) -> int:
    """Thesis 5.3: row of the nearest target not yet reached, or -1 when there is none.

    ``state_cam``: (n + 1, 2), rows 0..n-1 targets (``[100, 100]`` = reached, ``[0, 0]`` = empty, both skipped),
    the last row the UAV (ignored here: ``uav_xy`` is used). Euclidean distance in map x, y; ties -> lower row.
    """
    state = np.asarray(state_cam, dtype=float).reshape(-1, 2)
    targets = state[:-1]
    usable = ~(free_mask(targets, TARG_LOC_EMPTY) | free_mask(targets, REACHED_FLAG))
    if not np.any(usable):
        return -1
    dist = np.hypot(targets[:, 0] - float(uav_xy[0]), targets[:, 1] - float(uav_xy[1]))
    dist[~usable] = np.inf
    return int(np.argmin(dist))
