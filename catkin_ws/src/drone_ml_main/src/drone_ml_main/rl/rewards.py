"""Rewards, episode checks and the observation of the target-order RL task (thesis 5.2.2, tables 5.3 and 5.4).

Pure functions shared by :mod:`drone_ml_main.rl.fast_env` and :mod:`drone_ml_main.rl.ros_env`, so both
environments score and end episodes identically.

Reward of one step (table 5.4; every other table reward is 0):
    reward_target_reached (0)            when the chosen target is reached for the first time,
    reward_action_out_of_bounds (-10)    when the chosen target was already reached (thesis "action out of bonds"),
    250 - 0.03 t^2                       when the step ends the episode with all five targets reached,
                                         t = episode time (sim s, counted from the end of the scan),
    reward_out_of_bounds / reward_upside_down (0)   when the step ends the episode for that reason.

Episode checks (table 5.3), in the thesis order; the first one true is the episode's ``done_reason``:
    is_out_of_bonds (workspace x/y/z limits), is_upside_down (|roll| or |pitch| > 90 deg), is_disarmed,
    time_is_up (t >= time_limit = 100 s), all_target_reached. episode_done = any of them.

Observation (thesis 5.2.2): the flattened state_cam, 12 float32 = rows 0..4 targ_LOC (m, map ENU) with reached rows
``[100, 100]``, row 5 the UAV x, y (m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np
from gymnasium import spaces

from drone_ml_main import params as _params
from drone_ml_main.memory.allocation import TARG_LOC_EMPTY, free_mask
from drone_ml_main.memory.target_memory import REACHED_FLAG
from drone_ml_main.protocol import (ALL_TARGET_REACHED, DONE_REASONS, IS_DISARMED, IS_OUT_OF_BONDS, IS_UPSIDE_DOWN,
                                    N_TARGETS, TIME_IS_UP)


OBS_SIZE: int = 2 * (N_TARGETS + 1)
"""Length of the flattened state_cam observation (12)."""

OBS_BOUND: float = REACHED_FLAG
"""Observations lie in [-100, 100]: the reached flag is the upper bound, positions are clipped inside."""

POSITION_CLIP: float = REACHED_FLAG - 1.0
"""Positions (m) are clipped to +-99 so a clipped coordinate can never be mistaken for the reached flag."""

@dataclass(frozen=True)
class EpisodeRules:
    """Table 5.4 limits and rewards, SI units (m, s, rad); build with :meth:`from_params` for the yaml values."""

    time_limit_s: float = 100.0
    x_min: float = -2.0
    x_max: float = 22.0
    y_min: float = -10.0
    y_max: float = 15.0
    z_min: float = -5.0
    z_max: float = 10.0
    max_roll_rad: float = math.radians(90.0)
    max_pitch_rad: float = math.radians(90.0)
    reward_target_reached: float = 0.0
    reward_all_constant: float = 250.0
    reward_all_time_sq_coeff: float = -0.03          # 1/s^2
    reward_out_of_bounds: float = 0.0
    reward_upside_down: float = 0.0
    reward_action_out_of_bounds: float = -10.0

    def __post_init__(self) -> None:
        if not self.time_limit_s > 0.0:
            raise ValueError(f"time_limit_s must be positive, got {self.time_limit_s}")
        if not (self.x_min < self.x_max and self.y_min < self.y_max and self.z_min < self.z_max):
            raise ValueError(f"empty workspace x [{self.x_min}, {self.x_max}] y [{self.y_min}, {self.y_max}] "
                             f"z [{self.z_min}, {self.z_max}]")

    @classmethod
    def from_params(cls, params: Optional[Dict[str, Any]] = None) -> "EpisodeRules":
        """Table 5.4 values from Iris_param.yaml / the ROS parameter server (see :mod:`drone_ml_main.params`)."""
        spec = _params.get_param("reward_all_target_reached", params)
        try:
            constant, coeff = float(spec["constant"]), float(spec["time_sq_coeff"])
        except (TypeError, KeyError, ValueError) as exc:
            raise ValueError(f"reward_all_target_reached is {spec!r}, expected {{constant, time_sq_coeff}}") from exc
        return cls(
            time_limit_s=_params.get_float("time_limit", params),
            x_min=_params.get_float("x_min", params), x_max=_params.get_float("x_max", params),
            y_min=_params.get_float("y_min", params), y_max=_params.get_float("y_max", params),
            z_min=_params.get_float("z_min", params), z_max=_params.get_float("z_max", params),
            max_roll_rad=_params.get_rad("max_roll", params), max_pitch_rad=_params.get_rad("max_pitch", params),
            reward_target_reached=_params.get_float("reward_target_reached", params),
            reward_all_constant=constant, reward_all_time_sq_coeff=coeff,
            reward_out_of_bounds=_params.get_float("reward_out_of_bounds", params),
            reward_upside_down=_params.get_float("reward_upside_down", params),
            reward_action_out_of_bounds=_params.get_float("reward_action_out_of_bounds", params),
        )


# --- episode checks (table 5.3) --------------------------------------------------------------------------------

def inside_workspace_xy(points_xy: Any, rules: EpisodeRules) -> np.ndarray:
    """(k,) bool: which of the (k, 2) map x, y points (m) lie within the workspace's x/y limits (limits inside)."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    return ((pts[:, 0] >= rules.x_min) & (pts[:, 0] <= rules.x_max)
            & (pts[:, 1] >= rules.y_min) & (pts[:, 1] <= rules.y_max))


def is_out_of_bonds(position_xyz: Sequence[float], rules: EpisodeRules) -> bool:
    """True when the UAV position (m, map ENU) is outside the workspace x/y/z limits (limits themselves inside)."""
    x, y, z = (float(v) for v in position_xyz)
    return not (inside_workspace_xy((x, y), rules)[0] and rules.z_min <= z <= rules.z_max)


def is_upside_down(roll_rad: float, pitch_rad: float, rules: EpisodeRules) -> bool:
    """True when |roll| > max_roll or |pitch| > max_pitch (rad; 90 deg in table 5.4)."""
    return abs(float(roll_rad)) > rules.max_roll_rad or abs(float(pitch_rad)) > rules.max_pitch_rad


def is_disarmed(armed: bool, on_ground: bool) -> bool:
    """True when the UAV is on the ground and disarmed (table 5.3)."""
    return (not bool(armed)) and bool(on_ground)


def time_is_up(t_s: float, rules: EpisodeRules) -> bool:
    """True when the episode time (sim s since the end of the scan) reached the time limit (100 s)."""
    return float(t_s) >= rules.time_limit_s


def all_target_reached(reached: Sequence[bool]) -> bool:
    """True when every target has been reached (``reached``: one bool per target)."""
    flags = np.asarray(reached, dtype=bool)
    return bool(flags.size > 0 and np.all(flags))


def done_reason(rules: EpisodeRules, t_s: float, reached: Sequence[bool],
                position_xyz: Optional[Sequence[float]] = None, roll_rad: float = 0.0, pitch_rad: float = 0.0,
                armed: bool = True, on_ground: bool = False) -> Optional[str]:
    """The first table 5.3 check that holds (thesis order, see :data:`DONE_REASONS`), or None: episode goes on.

    ``position_xyz`` (m) None skips is_out_of_bonds (an environment without a UAV altitude).
    """
    if position_xyz is not None and is_out_of_bonds(position_xyz, rules):
        return IS_OUT_OF_BONDS
    if is_upside_down(roll_rad, pitch_rad, rules):
        return IS_UPSIDE_DOWN
    if is_disarmed(armed, on_ground):
        return IS_DISARMED
    if time_is_up(t_s, rules):
        return TIME_IS_UP
    if all_target_reached(reached):
        return ALL_TARGET_REACHED
    return None


def episode_done(reason: Optional[str]) -> bool:
    """episode_done of table 5.3: any check holds. Raises ValueError for a reason that is not a table 5.3 check."""
    if reason is None:
        return False
    if reason not in DONE_REASONS:
        raise ValueError(f"unknown done_reason {reason!r}; valid: {', '.join(DONE_REASONS)}")
    return True


# --- rewards (table 5.4) ---------------------------------------------------------------------------------------

def all_targets_reward(t_s: float, rules: EpisodeRules) -> float:
    """reward_all_target_reached: 250 - 0.03 t^2, t = episode time (s)."""
    return rules.reward_all_constant + rules.reward_all_time_sq_coeff * float(t_s) ** 2


def step_reward(rules: EpisodeRules, newly_reached: bool, revisit: bool, reason: Optional[str],
                t_s: float) -> float:
    """Reward of one step (table 5.4).

    ``newly_reached``: the chosen target was reached for the first time in this step. ``revisit``: the chosen
    target had already been reached. ``reason``: the step's done_reason (None when the episode goes on).
    ``t_s``: episode time at the end of the step (sim s).
    """
    reward = 0.0
    if newly_reached:
        reward += rules.reward_target_reached
    if revisit:
        reward += rules.reward_action_out_of_bounds
    if reason == ALL_TARGET_REACHED:
        reward += all_targets_reward(t_s, rules)
    elif reason == IS_OUT_OF_BONDS:
        reward += rules.reward_out_of_bounds
    elif reason == IS_UPSIDE_DOWN:
        reward += rules.reward_upside_down
    return reward


# --- observation (thesis 5.2.2) ---------------------------------------------------------------------------------

def observation_space() -> spaces.Box:
    """Box(12,) float32 in [-100, 100]: flattened state_cam (the reached flag 100 is the upper bound)."""
    return spaces.Box(low=-OBS_BOUND, high=OBS_BOUND, shape=(OBS_SIZE,), dtype=np.float32)


def build_observation(targ_LOC: Any, reached: Sequence[bool], uav_xy: Sequence[float]) -> np.ndarray:
    """Flattened state_cam (12,) float32: targ_LOC rows (m) with reached rows [100, 100], then the UAV x, y (m).

    Positions are clipped to +-99 m so the observation always lies in :func:`observation_space`.
    """
    loc = np.asarray(targ_LOC, dtype=np.float64).reshape(N_TARGETS, 2)
    flags = np.asarray(reached, dtype=bool).reshape(N_TARGETS)
    state = np.empty((N_TARGETS + 1, 2), dtype=np.float64)
    state[:N_TARGETS] = np.clip(loc, -POSITION_CLIP, POSITION_CLIP)
    state[:N_TARGETS][flags] = REACHED_FLAG
    state[N_TARGETS, 0] = min(max(float(uav_xy[0]), -POSITION_CLIP), POSITION_CLIP)
    state[N_TARGETS, 1] = min(max(float(uav_xy[1]), -POSITION_CLIP), POSITION_CLIP)
    return state.reshape(OBS_SIZE).astype(np.float32)


def observation_from_state_cam(state_cam: Any) -> np.ndarray:
    """A state_cam message (12 floats or (6, 2), reached rows already flagged) as an observation (12,) float32.

    Values are clipped into :func:`observation_space`; rows equal to [100, 100] stay flags. ValueError for a
    message that is not 12 finite numbers.
    """
    state = np.asarray(state_cam, dtype=np.float64).reshape(-1)
    if state.shape != (OBS_SIZE,) or not np.all(np.isfinite(state)):
        raise ValueError(f"state_cam must be {OBS_SIZE} finite numbers, got {state.tolist()}")
    rows = state.reshape(N_TARGETS + 1, 2)
    flags = reached_from_observation(state)
    return build_observation(rows[:N_TARGETS], flags, rows[N_TARGETS])


def reached_from_observation(obs: Any) -> np.ndarray:
    """(5,) bool: True for the target rows flagged [100, 100] in an observation (12,)."""
    return free_mask(np.asarray(obs, dtype=np.float64).reshape(N_TARGETS + 1, 2)[:N_TARGETS], REACHED_FLAG)


def split_observation(obs: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(targets (5, 2) m, reached (5,) bool, uav_xy (2,) m) of an observation; reached rows keep the flag value."""
    rows = np.asarray(obs, dtype=np.float64).reshape(N_TARGETS + 1, 2)
    return rows[:N_TARGETS].copy(), reached_from_observation(obs), rows[N_TARGETS].copy()


def known_from_observation(obs: Any) -> np.ndarray:
    """(5,) bool: False for the empty target rows ([0, 0]: targ_LOC holds no position there)."""
    return ~free_mask(np.asarray(obs, dtype=np.float64).reshape(N_TARGETS + 1, 2)[:N_TARGETS], TARG_LOC_EMPTY)


def known_open_targets(obs: Any) -> np.ndarray:
    """(5,) bool: the rows not reached that hold a position (the targets a policy can fly to now)."""
    return ~reached_from_observation(obs) & known_from_observation(obs)


def open_targets(obs: Any) -> np.ndarray:
    """(5,) bool: the rows worth choosing: not reached and holding a position.

    In the ROS environment a targ_LOC row can be empty (the allocation merged it into another one); choosing it
    only costs a step (``unknown_target``). When every row not reached is empty, those rows are returned, so a
    policy still has a legal action.
    """
    usable = known_open_targets(obs)
    return usable if usable.any() else ~reached_from_observation(obs)


def action_mask(obs: Any) -> np.ndarray:
    """(5,) bool: True for the actions choosing an open target (:func:`open_targets`; for MaskablePPO)."""
    return open_targets(obs)
