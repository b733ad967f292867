"""Training of the target-order agents: ``dqn_thesis`` (thesis table 5.5) and ``rl`` (the better agent).

``python -m drone_ml_main.rl.train --agent dqn_thesis|rl [--env fast|ros] [--seed 0]`` (``make train-rl AGENT=...``):

- ``dqn_thesis``: stable-baselines3 DQN with the table 5.5 values: replay memory (buffer_size) 66, batch_size 64,
  MlpPolicy with two dense 64-unit layers, 600 episodes (counted by :class:`EpisodeLogCallback`, which stops the
  run at the 600th episode), nsteps 30. Everything table 5.5 leaves open takes the Tensorforce 0.6 DQN default
  (what the thesis ran): learning rate 3e-4, discount 0.99, one update per batch_size = 64 timesteps starting
  after 64, target network synchronised at every update, no exploration noise (exploration 0.0). The loss is
  stable-baselines3's Huber loss (Tensorforce's default is the squared error; SB3 DQN has no switch for it).
- ``rl``: MaskablePPO (sb3-contrib) with the reached targets masked, :class:`drone_ml_main.rl.policies.TargetFeatures`
  as feature extractor and two 256-unit layers per head, gamma 1 (the only reward of an episode is the final
  250 - 0.03 t^2), trained on 8 vectorised fast environments.

Both train in the fast environment by default (``--env ros`` trains in the ROS simulation through RosTargetEnv) from
one seed (policy initialisation, exploration and the environments' scenario draws). Outputs:

- the agent, saved atomically to config/agents/<agent>.zip (``<agent>_ros.zip`` when trained in ROS), and
  config/agents/<agent>.json: algorithm, hyperparameters, seed, episodes, timesteps, training wall time, library
  versions, a learning curve and a per-step reward map of up to 600 episodes (for the figures without the runs/
  logs);
- runs/rl_training/<agent>_episodes.jsonl: one line per training episode (thesis reward, steps, success, mission
  time, per-step rewards) for the figures 6.29 / 6.30 of :mod:`drone_ml_main.rl.evaluate`;
- TensorBoard logs under runs/tensorboard/<agent>_<n>.
"""
from __future__ import annotations

import argparse
import functools
import io
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, TextIO, Union

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from tqdm import tqdm

from drone_ml_main import params as _params
from drone_ml_main.atomic_io import atomic_write_bytes, atomic_write_json
from drone_ml_main.rl.policies import DEFAULT_AGENTS_DIR, TargetFeatures


PathLike = Union[str, os.PathLike]

AGENTS = ("dqn_thesis", "rl")
ENVS = ("fast", "ros")
RUNS_DIR = Path("runs")
DEFAULT_TENSORBOARD_DIR = RUNS_DIR / "tensorboard"
DEFAULT_LOG_DIR = RUNS_DIR / "rl_training"
RL_TIMESTEPS = 400_000
"""Default training length of the ``rl`` agent (timesteps = 80 000 five-step episodes; the evaluation reward
plateaus after about 200 000)."""
RL_N_ENVS = 8
MAX_SHIPPED_EPISODES = 600
"""Episodes kept in the metadata JSON's learning curve and step-reward map (evenly sampled beyond that)."""


# --- atomic files ------------------------------------------------------------------------------------------------

def save_model_atomic(model: Any, path: PathLike) -> Path:
    """Save a stable-baselines3 model zip atomically (serialised in memory, then :func:`atomic_write_bytes`)."""
    buffer = io.BytesIO()
    model.save(buffer)
    return atomic_write_bytes(path, buffer.getvalue())


# --- agent settings ----------------------------------------------------------------------------------------------

def dqn_thesis_hyperparameters(params: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """DQN keyword arguments: table 5.5 (memory, batch_size, 64-unit layers) + Tensorforce 0.6 DQN defaults;
    ValueError unless table 5.5's agent is "dqn" (the only agent dqn_thesis implements)."""
    if _params.get_str("agent", params) != "dqn":
        raise ValueError(f"table 5.5 agent is {_params.get_str('agent', params)!r}; dqn_thesis implements 'dqn'")
    batch = _params.get_int("batch_size", params)
    return {
        "buffer_size": _params.get_int("memory", params),     # table 5.5 replay memory 66
        "batch_size": batch,                                  # table 5.5: 64
        "learning_rate": 3e-4,                                # Tensorforce default
        "gamma": 0.99,                                        # Tensorforce default discount
        "train_freq": batch,                                  # Tensorforce: update_frequency = batch_size
        "gradient_steps": 1,
        "learning_starts": batch,                             # first update once a batch is stored
        "target_update_interval": batch,                      # target_sync_frequency = every update
        "exploration_fraction": 0.0,                          # Tensorforce default: exploration 0.0
        "exploration_initial_eps": 0.0,
        "exploration_final_eps": 0.0,
        "policy_kwargs": {"net_arch": [64, 64]},              # figure 5.3: dense 64, dense 64
    }


def rl_hyperparameters() -> Dict[str, Any]:
    """MaskablePPO keyword arguments of the better agent."""
    return {
        "learning_rate": 3e-4,
        "n_steps": 256,
        "batch_size": 512,
        "n_epochs": 10,
        "gamma": 1.0,
        "gae_lambda": 1.0,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "policy_kwargs": {"features_extractor_class": TargetFeatures,
                          "net_arch": {"pi": [256, 256], "vf": [256, 256]}},
    }


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, type):
        return f"{value.__module__}.{value.__qualname__}"
    return value


# --- episode log / progress / stop callback -----------------------------------------------------------------------

@dataclass
class EpisodeRecord:
    """One finished training episode: thesis reward (sum of the table 5.4 step rewards), steps and outcome."""

    episode: int
    reward: float
    steps: int
    success: bool
    mission_time_s: float
    done_reason: Optional[str]
    step_rewards: List[float] = field(default_factory=list)

    def to_json(self) -> Dict[str, Any]:
        return {"episode": self.episode, "reward": self.reward, "steps": self.steps, "success": self.success,
                "mission_time_s": self.mission_time_s, "done_reason": self.done_reason,
                "step_rewards": self.step_rewards}


class EpisodeLogCallback(BaseCallback):
    """Logs every finished episode (JSONL + TensorBoard), shows a tqdm bar, stops after ``max_episodes``.

    ``max_episodes``: training ends once that many episodes finished (None: run the timestep budget).
    ``total``/``unit``: the progress bar's length in "episodes" or "timesteps".
    """

    def __init__(self, log_path: Optional[PathLike], max_episodes: Optional[int], total: int, unit: str,
                 progress: bool = True) -> None:
        super().__init__()
        if unit not in ("episodes", "timesteps"):
            raise ValueError(f"unit must be 'episodes' or 'timesteps', got {unit!r}")
        self.log_path = Path(log_path) if log_path is not None else None
        self.max_episodes = max_episodes
        self.total = int(total)
        self.unit = unit
        self.progress = progress
        self.records: List[EpisodeRecord] = []
        self._current: List[List[float]] = []
        self._file: Optional[TextIO] = None
        self._bar: Optional[tqdm] = None

    def _on_training_start(self) -> None:
        self._current = [[] for _ in range(self.training_env.num_envs)]
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.log_path, "w", encoding="utf-8")
        self._bar = tqdm(total=self.total, unit=self.unit[:-1], desc="training", disable=not self.progress,
                         dynamic_ncols=True)

    def _on_step(self) -> bool:
        rewards = np.asarray(self.locals["rewards"], dtype=np.float64).reshape(-1)
        dones = np.asarray(self.locals["dones"], dtype=bool).reshape(-1)
        infos: Sequence[Dict[str, Any]] = self.locals["infos"]
        finished = 0
        for i, (reward, done) in enumerate(zip(rewards, dones)):
            self._current[i].append(float(reward))
            if done:
                info = infos[i]
                steps = self._current[i]
                record = EpisodeRecord(episode=len(self.records), reward=float(sum(steps)), steps=len(steps),
                                       success=bool(info.get("is_success", False)),
                                       mission_time_s=float(info.get("episode_time_s", float("nan"))),
                                       done_reason=info.get("done_reason"), step_rewards=list(steps))
                self.records.append(record)
                if self._file is not None:
                    self._file.write(json.dumps(record.to_json()) + "\n")
                self.logger.record_mean("episode/thesis_reward", record.reward)
                self.logger.record_mean("episode/success", float(record.success))
                self._current[i] = []
                finished += 1
        if self._bar is not None:
            self._bar.update(finished if self.unit == "episodes" else len(dones))
            if finished and self.records:
                recent = self.records[-100:]
                self._bar.set_postfix(reward=f"{np.mean([r.reward for r in recent]):.1f}",
                                      success=f"{np.mean([r.success for r in recent]):.2f}", refresh=False)
        return self.max_episodes is None or len(self.records) < self.max_episodes

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()
        if self._file is not None:
            self._file.close()
            self._file = None


# --- training -----------------------------------------------------------------------------------------------------

@dataclass
class TrainResult:
    """Where a training run wrote its outputs and how long it took (wall s)."""

    agent: str
    env: str
    model_path: Path
    metadata_path: Path
    log_path: Optional[Path]
    episodes: int
    timesteps: int
    train_wall_s: float
    mean_reward_last_100: float


def default_model_path(agent: str, env: str, agents_dir: Optional[PathLike] = None) -> Path:
    """config/agents/<agent>.zip for the fast env, <agent>_ros.zip for the ROS env."""
    suffix = "" if env == "fast" else "_ros"
    return Path(agents_dir if agents_dir is not None else DEFAULT_AGENTS_DIR) / f"{agent}{suffix}.zip"


def _make_env(env: str, n_envs: int, seed: int, nsteps: int, scenario: str,
              env_factory: Optional[Callable[[], Any]], ros_masters: Sequence[str] = ()) -> VecEnv:
    if env == "fast":
        from drone_ml_main.rl.fast_env import FastTargetEnv

        if ros_masters:
            raise ValueError("ROS masters were given for the fast environment: train with --env ros on them")
        return make_vec_env(FastTargetEnv, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv,
                            env_kwargs={"nsteps": nsteps, "scenario": scenario})
    if env == "ros":
        if ros_masters:  # one simulator per master, each driven from a process of its own
            from drone_ml_main.rl.ros_env import env_in_master

            if n_envs != len(ros_masters):
                raise ValueError(f"n_envs {n_envs} != {len(ros_masters)} ROS masters: one environment per simulator")
            return _subproc_envs([functools.partial(env_in_master, uri, nsteps) for uri in ros_masters], seed)
        if env_factory is None:
            if n_envs != 1:
                raise ValueError("one ROS master runs one simulation: n_envs > 1 needs that many masters "
                                 "(tools/rl_ros.py --workers N starts them)")
            from drone_ml_main.rl.ros_env import RosTargetEnv

            def env_factory() -> Any:
                return RosTargetEnv(nsteps=nsteps)
        return make_vec_env(env_factory, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv)
    raise ValueError(f"unknown env {env!r}; valid: {', '.join(ENVS)}")


def _monitored(factory: Callable[[], Any]) -> Any:
    """``factory()`` in a Monitor wrapper (episode returns and lengths for SB3's logs)."""
    return Monitor(factory())


def _subproc_envs(factories: Sequence[Callable[[], Any]], seed: int) -> VecEnv:
    """Monitor-wrapped environments, each in a SubprocVecEnv worker process; env i seeded seed + i (as
    make_vec_env seeds them)."""
    vec = SubprocVecEnv([functools.partial(_monitored, factory) for factory in factories])
    vec.seed(seed)
    return vec


def _downsample(records: Sequence[EpisodeRecord], limit: int) -> List[EpisodeRecord]:
    if len(records) <= limit:
        return list(records)
    idx = np.unique(np.linspace(0, len(records) - 1, limit).round().astype(int))
    return [records[i] for i in idx]


def _versions() -> Dict[str, str]:
    import gymnasium
    import sb3_contrib
    import stable_baselines3
    import torch

    return {"stable_baselines3": stable_baselines3.__version__, "sb3_contrib": sb3_contrib.__version__,
            "gymnasium": gymnasium.__version__, "torch": torch.__version__, "numpy": np.__version__}


def train(agent: str, env: str = "fast", seed: int = 0, episodes: Optional[int] = None,
          timesteps: Optional[int] = None, n_envs: Optional[int] = None, nsteps: Optional[int] = None,
          scenario: str = "scattered", out: Optional[PathLike] = None,
          tensorboard_dir: Optional[PathLike] = DEFAULT_TENSORBOARD_DIR, log_dir: Optional[PathLike] = DEFAULT_LOG_DIR,
          progress: bool = True, params: Optional[Dict[str, Any]] = None,
          env_factory: Optional[Callable[[], Any]] = None, torch_threads: Optional[int] = 1,
          ros_masters: Sequence[str] = ()) -> TrainResult:
    """Train ``agent`` (``dqn_thesis`` | ``rl``) in ``env`` (``fast`` | ``ros``) and save it (see module docstring).

    ``episodes``: stop after this many episodes (dqn_thesis default: nepisodes = 600). ``timesteps``: timestep
    budget (rl default: :data:`RL_TIMESTEPS`; dqn_thesis: episodes * nsteps, an upper bound). ``nsteps``: steps
    per training episode (table 5.5: 30). ``env_factory``: builds the ROS env (tests inject a fake node).
    ``ros_masters``: ROS master URIs of simulators running side by side (tools/rl_ros.py --workers): one ROS
    environment on each, in SubprocVecEnv worker processes (n_envs defaults to their number).
    ``torch_threads``: torch intra-op threads (1: the small networks run fastest single-threaded).
    """
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import DQN

    if agent not in AGENTS:
        raise ValueError(f"unknown agent {agent!r}; valid agents: {', '.join(AGENTS)}")
    if torch_threads is not None:
        torch.set_num_threads(int(torch_threads))
    nsteps = int(nsteps) if nsteps is not None else _params.get_int("nsteps", params)
    if agent == "dqn_thesis":
        episodes = int(episodes) if episodes is not None else _params.get_int("nepisodes", params)
        timesteps = int(timesteps) if timesteps is not None else episodes * nsteps
        n_envs = (len(ros_masters) or 1) if n_envs is None else int(n_envs)
        hyper = dqn_thesis_hyperparameters(params)
        algorithm = "DQN"
    else:
        timesteps = int(timesteps) if timesteps is not None else RL_TIMESTEPS
        n_envs = (RL_N_ENVS if env == "fast" else len(ros_masters) or 1) if n_envs is None else int(n_envs)
        hyper = rl_hyperparameters()
        algorithm = "MaskablePPO"
    vec_env = _make_env(env, n_envs, seed, nsteps, scenario, env_factory, ros_masters)
    tb = str(tensorboard_dir) if tensorboard_dir is not None else None
    if agent == "dqn_thesis":
        model: Any = DQN("MlpPolicy", vec_env, seed=seed, tensorboard_log=tb, verbose=0, device="cpu", **hyper)
    else:
        model = MaskablePPO("MlpPolicy", vec_env, seed=seed, tensorboard_log=tb, verbose=0, device="cpu", **hyper)
    log_path = Path(log_dir) / f"{agent}{'' if env == 'fast' else '_ros'}_episodes.jsonl" if log_dir is not None \
        else None
    if episodes:
        bar_total, unit = episodes, "episodes"
    else:  # PPO collects whole rollouts: the run ends at the next multiple of n_steps * n_envs
        rollout = hyper["n_steps"] * n_envs
        bar_total, unit = -(-timesteps // rollout) * rollout, "timesteps"
    callback = EpisodeLogCallback(log_path, max_episodes=episodes, total=bar_total, unit=unit, progress=progress)
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=callback, tb_log_name=agent, progress_bar=False)
    wall = time.perf_counter() - start
    vec_env.close()

    model_path = Path(out) if out is not None else default_model_path(agent, env)
    save_model_atomic(model, model_path)
    records = callback.records
    shipped = _downsample(records, MAX_SHIPPED_EPISODES)
    from drone_ml_main.rl.travel_model import load as load_travel_model

    meta = {
        "agent": agent, "algorithm": algorithm, "env": env, "scenario": scenario, "seed": seed,
        "nsteps": nsteps, "n_envs": n_envs, "simulators": len(ros_masters) or (1 if env == "ros" else 0),
        "episodes": len(records), "timesteps": int(model.num_timesteps),
        "train_wall_s": wall, "hyperparameters": _jsonable(hyper), "versions": _versions(),
        "travel_model_source": load_travel_model().source if env == "fast" else None,
        "mean_reward_last_100": float(np.mean([r.reward for r in records[-100:]])) if records else None,
        "success_rate_last_100": float(np.mean([r.success for r in records[-100:]])) if records else None,
        "learning_curve": {"episode": [r.episode for r in shipped], "reward": [r.reward for r in shipped]},
        "step_reward_map": {"episode": [r.episode for r in shipped], "step_rewards": [r.step_rewards for r in shipped]},
    }
    meta_path = model_path.with_suffix(".json")
    atomic_write_json(meta_path, meta)
    return TrainResult(agent=agent, env=env, model_path=model_path, metadata_path=meta_path, log_path=log_path,
                       episodes=len(records), timesteps=int(model.num_timesteps), train_wall_s=wall,
                       mean_reward_last_100=meta["mean_reward_last_100"] if records else float("nan"))


# --- command lines --------------------------------------------------------------------------------------------------

def build_parser(prog: str, default_env: str, default_agent: Optional[str]) -> argparse.ArgumentParser:
    """The command line of the training entry points (``--agent``, ``--env``, ``--seed``, ...)."""
    p = argparse.ArgumentParser(prog=prog, description="Train the target-order agent (thesis 5.2, 6.3).")
    p.add_argument("--agent", choices=AGENTS, default=default_agent, required=default_agent is None)
    p.add_argument("--env", choices=ENVS, default=default_env)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=None, help="stop after N episodes (dqn_thesis: 600)")
    p.add_argument("--timesteps", type=int, default=None, help=f"timestep budget (rl: {RL_TIMESTEPS})")
    p.add_argument("--n-envs", type=int, default=None, help=f"parallel fast envs (rl: {RL_N_ENVS})")
    p.add_argument("--nsteps", type=int, default=None, help="steps per training episode (table 5.5: 30)")
    p.add_argument("--scenario", default="scattered", choices=("scattered", "vineyard_row"))
    p.add_argument("--out", default=None, help="model zip (default config/agents/<agent>[_ros].zip)")
    p.add_argument("--tensorboard", default=str(DEFAULT_TENSORBOARD_DIR))
    p.add_argument("--log-dir", default=str(DEFAULT_LOG_DIR))
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--ros-masters", default="", help="comma-separated ROS master URIs, one simulator each (set by "
                   "tools/rl_ros.py --workers N)")
    return p


def report(result: TrainResult) -> None:
    """Print where the trained agent went and how training ended."""
    print(json.dumps({"agent": result.agent, "env": result.env, "model": str(result.model_path),
                      "metadata": str(result.metadata_path), "episode_log": str(result.log_path),
                      "episodes": result.episodes, "timesteps": result.timesteps,
                      "train_wall_s": round(result.train_wall_s, 2),
                      "mean_reward_last_100": result.mean_reward_last_100}, indent=2))


def run(args: argparse.Namespace) -> TrainResult:
    """:func:`train` with the parsed command line."""
    return train(args.agent, env=args.env, seed=args.seed, episodes=args.episodes, timesteps=args.timesteps,
                 n_envs=args.n_envs, nsteps=args.nsteps, scenario=args.scenario, out=args.out,
                 tensorboard_dir=args.tensorboard, log_dir=args.log_dir, progress=not args.no_progress,
                 ros_masters=[m for m in args.ros_masters.split(",") if m])


def main(argv: Optional[Iterable[str]] = None) -> int:
    """``python -m drone_ml_main.rl.train --agent dqn_thesis|rl [--env fast|ros] ...``; prints a JSON summary."""
    args = build_parser("python -m drone_ml_main.rl.train", "fast", None).parse_args(
        list(argv) if argv is not None else None)
    try:
        result = run(args)
    except ValueError as exc:  # bad settings (n_envs and masters, episodes): a message, no traceback
        print(f"rl.train: {exc}", file=sys.stderr)
        return 2
    report(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
