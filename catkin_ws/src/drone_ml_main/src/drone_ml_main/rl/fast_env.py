"""FastTargetEnv: the target-order task of thesis 5.2 without ROS and without physics (thesis 7.1.2's "simpler
simulator ... for the sole purpose to train the RL model quickly").

Same spaces, rewards and episode rules as :class:`drone_ml_main.rl.ros_env.RosTargetEnv`:

- observation: flattened state_cam, Box(12,) float32 in [-100, 100]
  (:func:`drone_ml_main.rl.rewards.build_observation`);
- action: Discrete(5), the targ_LOC row to reach next;
- reset: a new scenario (``scattered`` by default, or ``vineyard_row``) drawn from the environment's ``np_random``,
  targ_LOC pre-initialised with the cube positions (thesis 6.3.1), the UAV at start_point heading start_yaw, the
  episode clock at 0 (it starts after the 101 scan, whose duration is reported in ``info["scan_time_s"]``);
- step: a target not yet reached is flown to in :meth:`TravelModel.leg_time` s (the UAV ends over it, heading along
  the leg); an already reached target costs ``revisit_time_s`` (0 by default: the control node answers at once) and
  reward_action_out_of_bounds; a leg that would end at or after the time limit ends the episode at the limit with
  time_is_up, the target not reached. Rewards and checks: :mod:`drone_ml_main.rl.rewards`.
- truncation after ``nsteps`` steps (30 in training, nst_eval = 10 in evaluation).

``info`` of every step: result ("reached" | "already_reached" | "episode_done"), episode_time_s, leg_time_s,
targets_reached, done_reason, revisit, is_success, and the step on the thesis's clock (from the reset: the scan's
modelled time counts): episode_time_thesis_clock_s, reward_thesis_clock. :meth:`action_masks` (True = target not
reached) serves sb3-contrib's MaskablePPO.
"""
from __future__ import annotations

from typing import Any, Dict, Optional, Tuple, Type

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from drone_ml_main import params as _params
from drone_ml_main import protocol
from drone_ml_main.rl import rewards as rw
from drone_ml_main.rl.travel_model import TravelModel
from drone_ml_main.rl.travel_model import load as load_travel_model
from uav_common.scenarios import SCENARIOS, TargetLimits, scenario_positions


ENV_ID = "drone_ml_main/FastTarget-v0"


def target_limits_from_params(params: Optional[Dict[str, Any]] = None) -> TargetLimits:
    """Table 5.4 workspace and target-placement limits (m) as :class:`uav_common.scenarios.TargetLimits`."""
    g = _params.get_float
    return TargetLimits(x_min=g("x_min", params), x_max=g("x_max", params), y_min=g("y_min", params),
                        y_max=g("y_max", params), x_min_lim=g("x_min_lim", params), x_max_lim=g("x_max_lim", params),
                        y_min_lim=g("y_min_lim", params), y_max_lim=g("y_max_lim", params),
                        cubes_toll=g("cubes_toll", params))


class FastTargetEnv(gym.Env):
    """Target-order environment driven by a travel-time model (see the module docstring).

    nsteps: maximum steps per episode (default: table 5.5 nsteps = 30; pass nst_eval = 10 to evaluate).
    scenario: "scattered" or "vineyard_row" (uav_common.scenarios.scenario_positions).
    travel_model: leg and scan durations (default: config/travel_model.json).
    params: parameter dict replacing Iris_param.yaml (table 5.4 rules, start point, limits).
    revisit_time_s: episode time (s) an already-reached choice costs.
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, nsteps: Optional[int] = None, scenario: str = "scattered",
                 travel_model: Optional[TravelModel] = None, params: Optional[Dict[str, Any]] = None,
                 revisit_time_s: float = 0.0) -> None:
        super().__init__()
        if scenario not in SCENARIOS:
            raise ValueError(f"unknown scenario {scenario!r}; valid scenarios: {', '.join(SCENARIOS)}")
        self.nsteps = int(nsteps) if nsteps is not None else _params.get_int("nsteps", params)
        if self.nsteps < 1:
            raise ValueError(f"nsteps must be >= 1, got {self.nsteps}")
        if not revisit_time_s >= 0.0:
            raise ValueError(f"revisit_time_s must be >= 0, got {revisit_time_s}")
        self.scenario = scenario
        self.travel_model = travel_model if travel_model is not None else load_travel_model()
        self.rules = rw.EpisodeRules.from_params(params)
        self.limits = target_limits_from_params(params)
        start = _params.get_vec3("start_point", params)
        self.start_xy: Tuple[float, float] = (start[0], start[1])
        self.start_altitude_m = start[2]
        self.start_yaw_rad = _params.get_rad("start_yaw", params)
        self.revisit_time_s = float(revisit_time_s)
        self.observation_space = rw.observation_space()
        self.action_space = spaces.Discrete(protocol.N_TARGETS)
        self._start_episode(np.zeros((protocol.N_TARGETS, 2)))
        self._reset_once = False

    def _start_episode(self, targets: np.ndarray) -> None:
        """Episode state at the start point: these targets, none reached, clock and counters at zero."""
        self._targets = targets
        self._reached = np.zeros(protocol.N_TARGETS, dtype=bool)
        self._uav_xy = self.start_xy
        self._uav_yaw = self.start_yaw_rad
        self._t = 0.0
        self._steps = 0
        self._revisits = 0

    # --- state accessors (read-only views for policies, tests and logs) ---------------------------------------

    @property
    def targets(self) -> np.ndarray:
        """(5, 2) target positions of the current scenario (m, map ENU), targ_LOC row order."""
        return self._targets.copy()

    @property
    def reached(self) -> np.ndarray:
        """(5,) bool, True for the targets reached so far."""
        return self._reached.copy()

    @property
    def uav_yaw(self) -> float:
        """Current UAV heading (rad, ENU)."""
        return self._uav_yaw

    @property
    def episode_time_s(self) -> float:
        """Episode time (s) since the end of the scan."""
        return self._t

    def action_masks(self) -> np.ndarray:
        """(5,) bool: True for the targets not yet reached (MaskablePPO's invalid-action mask)."""
        return ~self._reached

    # --- gymnasium API --------------------------------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        """New episode. ``options``: {"targets": (5, 2) positions (m)} fixes the layout instead of drawing one."""
        super().reset(seed=seed)
        scenario_seed: Optional[int] = None
        if options is not None and options.get("targets") is not None:
            targets = np.asarray(options["targets"], dtype=np.float64)
            if targets.shape != (protocol.N_TARGETS, 2) or not np.all(np.isfinite(targets)):
                raise ValueError(f"options['targets'] must be ({protocol.N_TARGETS}, 2) finite positions, got "
                                 f"{targets.tolist()}")
        else:
            scenario_seed = int(self.np_random.integers(0, 2 ** 31 - 1))
            targets = np.asarray(scenario_positions(self.scenario, scenario_seed, self.limits, protocol.N_TARGETS))
        self._start_episode(targets)
        self._reset_once = True
        info = {"scenario": self.scenario, "scenario_seed": scenario_seed, "scan_time_s": self.travel_model.scan_time_s,
                "targets": self._targets.tolist()}
        return self._observation(), info

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        """Fly to target ``action`` (see the module docstring); returns (obs, reward, terminated, truncated, info)."""
        if not self._reset_once:
            raise RuntimeError("FastTargetEnv.step() called before reset()")
        a = int(action)
        if not 0 <= a < protocol.N_TARGETS:
            raise ValueError(f"action {action!r} out of range 0..{protocol.N_TARGETS - 1}")
        self._steps += 1
        revisit = bool(self._reached[a])
        newly_reached = False
        leg_time = 0.0
        if revisit:
            self._revisits += 1
            self._t += self.revisit_time_s
        else:
            target = self._targets[a]
            leg_time = self.travel_model.leg_time(self._uav_xy, self._uav_yaw, target)
            if rw.time_is_up(self._t + leg_time, self.rules):
                self._t = self.rules.time_limit_s  # the clock runs out in flight: the target is not reached
            else:
                self._t += leg_time
                self._uav_yaw = self.travel_model.heading_after(self._uav_xy, self._uav_yaw, target)
                self._uav_xy = (float(target[0]), float(target[1]))
                self._reached[a] = True
                newly_reached = True
        reason = rw.done_reason(self.rules, self._t, self._reached,
                                position_xyz=(self._uav_xy[0], self._uav_xy[1], self.start_altitude_m))
        terminated = rw.episode_done(reason)
        truncated = (not terminated) and self._steps >= self.nsteps
        reward = rw.step_reward(self.rules, newly_reached, revisit, reason, self._t)
        t_thesis = self._t + self.travel_model.scan_time_s  # the thesis's clock starts at the reset: the scan counts
        result = protocol.RESULT_EPISODE_DONE if terminated else (protocol.RESULT_ALREADY_REACHED if revisit
                                                           else protocol.RESULT_REACHED)
        info = {"result": result, "episode_time_s": self._t, "leg_time_s": leg_time,
                "targets_reached": int(self._reached.sum()), "done_reason": reason, "revisit": revisit,
                "revisits": self._revisits, "is_success": reason == protocol.ALL_TARGET_REACHED,
                "episode_time_thesis_clock_s": t_thesis,
                "reward_thesis_clock": float(rw.step_reward(self.rules, newly_reached, revisit, reason, t_thesis))}
        return self._observation(), float(reward), terminated, truncated, info

    def _observation(self) -> np.ndarray:
        return rw.build_observation(self._targets, self._reached, self._uav_xy)


def register_fast_env() -> None:
    """Register :data:`ENV_ID` with gymnasium (idempotent): ``gymnasium.make("drone_ml_main/FastTarget-v0")``."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="drone_ml_main.rl.fast_env:FastTargetEnv")


register_fast_env()


def make_fast_vec_env(n_envs: int = 1, seed: Optional[int] = None, env_kwargs: Optional[Dict[str, Any]] = None,
                      vec_env_cls: Optional[Type[VecEnv]] = None, monitor_dir: Optional[str] = None) -> VecEnv:
    """``n_envs`` FastTargetEnv copies in a VecEnv (stable-baselines3 make_vec_env, Monitor-wrapped).

    Env i is seeded ``seed + i``; ``vec_env_cls`` DummyVecEnv (default) or SubprocVecEnv for parallel processes.
    """
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    return make_vec_env(FastTargetEnv, n_envs=n_envs, seed=seed, env_kwargs=dict(env_kwargs or {}),
                        vec_env_cls=vec_env_cls if vec_env_cls is not None else DummyVecEnv,
                        monitor_dir=monitor_dir)
