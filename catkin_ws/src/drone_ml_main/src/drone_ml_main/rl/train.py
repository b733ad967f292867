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

- the agent, saved atomically to config/agents/<agent>.zip (``<agent>_ros.zip`` when trained in ROS), its SHA-256
  beside it (``<agent>.zip.sha256``: what this run made is what a shipped agent is checked against), and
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
import json
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, TextIO, Tuple, Union

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from tqdm import tqdm

from drone_ml_main import params as _params
from drone_ml_main.atomic_io import atomic_save, atomic_write_json
from drone_ml_main.rl.checkpoint import CheckpointError, TrainingCheckpoint, check_settings, episodes_done
from drone_ml_main.rl.policies import DEFAULT_AGENTS_DIR, DEFAULT_ALGORITHMS, TargetFeatures, record_agent_hash


PathLike = Union[str, os.PathLike]

ENVS = ("fast", "ros")
RUNS_DIR = Path("runs")
DEFAULT_TENSORBOARD_DIR = RUNS_DIR / "tensorboard"
DEFAULT_LOG_DIR = RUNS_DIR / "rl_training"
RL_TIMESTEPS = 400_000
"""Default training length of the ``rl`` agent (timesteps = 80 000 five-step episodes; the evaluation reward
plateaus after about 200 000)."""
RL_N_ENVS = 8
CHECKPOINT_EVERY: Dict[str, int] = {"fast": 0, "ros": 25}
"""Default checkpoint period in finished episodes per environment: the simulator's episodes take about half a
minute each; the fast environment's run in seconds, a checkpoint would cost more than a rerun."""
MAX_SHIPPED_EPISODES = 600
"""Episodes kept in the metadata JSON's learning curve and step-reward map (evenly sampled beyond that)."""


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


# --- the trainable agents -----------------------------------------------------------------------------------------

@dataclass
class TrainConfig:
    """One training run's settings (the command line's options; see the module docstring).

    :param agent: the agent to train, a key of :data:`AGENT_TRAINING` (``dqn_thesis`` | ``rl``); trained with
        ``env="ros"`` it is saved as ``<agent>_ros`` (e.g. the shipped ``dqn_thesis_ros``).
    :param env: ``fast`` (rl.fast_env) or ``ros`` (the ROS simulation through rl.ros_env.RosTargetEnv).
    :param seed: seeds the policy initialisation, the exploration and the environments' scenario draws.
    :param episodes: stop after this many finished episodes (dqn_thesis default: nepisodes = 600; None for rl:
        its timestep budget alone).
    :param timesteps: timestep budget (rl default: :data:`RL_TIMESTEPS`; dqn_thesis: episodes * nsteps, an upper
        bound).
    :param n_envs: environments trained on side by side (rl: :data:`RL_N_ENVS` fast ones; ros: one per master).
    :param nsteps: steps per training episode (default: table 5.5's nsteps, 30).
    :param scenario: the target layout drawn by the fast environment, ``scattered`` or ``vineyard_row``.
    :param out: the agent's zip (default: config/agents/<agent>[_ros].zip, :func:`default_model_path`).
    :param tensorboard_dir: TensorBoard log folder (None: no TensorBoard logs).
    :param log_dir: folder of the per-episode JSONL log (None: no log).
    :param progress: show the tqdm progress bar.
    :param params: thesis parameters overriding Iris_param.yaml's (drone_ml_main.params), e.g. in tests.
    :param env_factory: builds the ROS environment (tests inject a fake node); None: a RosTargetEnv.
    :param torch_threads: torch intra-op threads (1: the small networks run fastest single-threaded; None: leave
        torch's setting).
    :param ros_masters: ROS master URIs of simulators running side by side (agri_uav/rl_ros.py --workers): one ROS
        environment on each, in SubprocVecEnv worker processes (n_envs defaults to their number).
    :param checkpoint_every: write a checkpoint (rl.checkpoint) every this many finished episodes, and whenever the
        run is stopped (Ctrl-C, a simulator gone); 0 for none (default: :data:`CHECKPOINT_EVERY` of the env).
    :param resume: continue the run of the newest checkpoint to its budget (the settings must be the same).
    """

    agent: str
    env: str = "fast"
    seed: int = 0
    episodes: Optional[int] = None
    timesteps: Optional[int] = None
    n_envs: Optional[int] = None
    nsteps: Optional[int] = None
    scenario: str = "scattered"
    out: Optional[PathLike] = None
    tensorboard_dir: Optional[PathLike] = DEFAULT_TENSORBOARD_DIR
    log_dir: Optional[PathLike] = DEFAULT_LOG_DIR
    progress: bool = True
    params: Optional[Dict[str, Any]] = None
    env_factory: Optional[Callable[[], Any]] = None
    torch_threads: Optional[int] = 1
    ros_masters: Sequence[str] = ()
    checkpoint_every: Optional[int] = None
    resume: bool = False


@dataclass(frozen=True)
class Budget:
    """What a run trains for.

    :param episodes: finished episodes that end the run (None: the timestep budget alone).
    :param timesteps: timestep budget (an upper bound where ``episodes`` ends the run).
    :param n_envs: environments trained on side by side.
    """

    episodes: Optional[int]
    timesteps: int
    n_envs: int


def _dqn_thesis_budget(config: TrainConfig, nsteps: int) -> Budget:
    """Table 5.5: nepisodes episodes of at most ``nsteps`` steps; one environment per simulator."""
    episodes = int(config.episodes) if config.episodes is not None else _params.get_int("nepisodes", config.params)
    timesteps = int(config.timesteps) if config.timesteps is not None else episodes * nsteps
    n_envs = (len(config.ros_masters) or 1) if config.n_envs is None else int(config.n_envs)
    return Budget(episodes, timesteps, n_envs)


def _rl_budget(config: TrainConfig, nsteps: int) -> Budget:
    """:data:`RL_TIMESTEPS` on :data:`RL_N_ENVS` fast environments (one per simulator in ROS)."""
    timesteps = int(config.timesteps) if config.timesteps is not None else RL_TIMESTEPS
    default_envs = RL_N_ENVS if config.env == "fast" else len(config.ros_masters) or 1
    return Budget(config.episodes, timesteps, default_envs if config.n_envs is None else int(config.n_envs))


@dataclass(frozen=True)
class AgentTraining:
    """How an agent is built and trained.

    :param algorithm: the stable-baselines3 algorithm's name (rl.policies loads the agent with it).
    :param hyperparameters: the algorithm's keyword arguments, from the thesis parameters (``params``).
    :param budget: the run's episodes, timesteps and environments, from its config and steps per episode.
    """

    algorithm: str
    hyperparameters: Callable[[Optional[Dict[str, Any]]], Dict[str, Any]]
    budget: Callable[[TrainConfig, int], Budget]


def _rl_hyperparameters(params: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    """:func:`rl_hyperparameters` (the better agent takes nothing from the thesis parameters)."""
    return rl_hyperparameters()


_TRAINING_BY_ALGORITHM: Dict[str, AgentTraining] = {
    "DQN": AgentTraining("DQN", dqn_thesis_hyperparameters, _dqn_thesis_budget),
    "MaskablePPO": AgentTraining("MaskablePPO", _rl_hyperparameters, _rl_budget),
}
# The agents' names and algorithms have one home, rl.policies.DEFAULT_ALGORITHMS (loading an agent reads it too);
# here, how each of those algorithms is trained.
AGENT_TRAINING: Dict[str, AgentTraining] = {name: _TRAINING_BY_ALGORITHM[algorithm]
                                            for name, algorithm in sorted(DEFAULT_ALGORITHMS.items())}
"""The trainable agents (``dqn_thesis``, ``rl``) and how each is trained; ``<agent>_ros`` is one trained in ROS."""
AGENTS: Tuple[str, ...] = tuple(AGENT_TRAINING)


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
    ``records``: the episodes of the run before a resume (they open the log and count towards ``max_episodes``).
    ``checkpoint``: called with the records after every ``checkpoint_every``-th finished episode (0: never).
    """

    def __init__(self, log_path: Optional[PathLike], max_episodes: Optional[int], total: int, unit: str,
                 progress: bool = True, records: Sequence[EpisodeRecord] = (),
                 checkpoint: Optional[Callable[[List[EpisodeRecord]], Any]] = None, checkpoint_every: int = 0) -> None:
        super().__init__()
        if unit not in ("episodes", "timesteps"):
            raise ValueError(f"unit must be 'episodes' or 'timesteps', got {unit!r}")
        self.log_path = Path(log_path) if log_path is not None else None
        self.max_episodes = max_episodes
        self.total = int(total)
        self.unit = unit
        self.progress = progress
        self.records: List[EpisodeRecord] = list(records)
        self.checkpoint = checkpoint
        self.checkpoint_every = int(checkpoint_every)
        self._checkpoint_due = False
        self._current: List[List[float]] = []
        self._file: Optional[TextIO] = None
        self._bar: Optional[tqdm] = None

    def _on_training_start(self) -> None:
        self._current = [[] for _ in range(self.training_env.num_envs)]
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.log_path, "w", encoding="utf-8")
            for record in self.records:  # a resumed run's log holds the whole run (to its checkpoint)
                self._file.write(json.dumps(record.to_json()) + "\n")
        done = len(self.records) if self.unit == "episodes" else self.model.num_timesteps
        self._bar = tqdm(total=self.total, initial=done, unit=self.unit[:-1], desc="training",
                         disable=not self.progress, dynamic_ncols=True)

    def _on_step(self) -> bool:
        if self._checkpoint_due:  # SB3 stores a step's transitions after this callback: now the buffer holds them
            self._save_checkpoint()
        rewards = np.asarray(self.locals["rewards"], dtype=np.float64).reshape(-1)
        dones = np.asarray(self.locals["dones"], dtype=bool).reshape(-1)
        infos: Sequence[Dict[str, Any]] = self.locals["infos"]
        finished = 0
        before = len(self.records)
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
        if self.checkpoint is not None and self.checkpoint_every and \
                before // self.checkpoint_every != len(self.records) // self.checkpoint_every:
            self._checkpoint_due = True
        if self._bar is not None:
            self._bar.update(finished if self.unit == "episodes" else len(dones))
            if finished and self.records:
                recent = self.records[-100:]
                self._bar.set_postfix(reward=f"{np.mean([r.reward for r in recent]):.1f}",
                                      success=f"{np.mean([r.success for r in recent]):.2f}", refresh=False)
        return self.max_episodes is None or len(self.records) < self.max_episodes

    def _save_checkpoint(self) -> None:
        self._checkpoint_due = False
        if self._file is not None:
            self._file.flush()
        self.checkpoint(self.records)  # type: ignore[misc]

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
                                 "(agri_uav/rl_ros.py --workers N starts them)")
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


@dataclass
class _Plan:
    """A config resolved against its agent's defaults.

    :param config: the run's config, as given.
    :param algorithm: the stable-baselines3 class trained.
    :param hyper: its keyword arguments.
    :param budget: episodes, timesteps and environments of the run.
    :param nsteps: steps per training episode.
    :param every: checkpoint period in finished episodes (0: only when stopped).
    :param model_path: where the agent goes.
    :param checkpoints: the run's checkpoints, beside the agent.
    :param settings: what a checkpoint records of the run (a resume must have the same).
    """

    config: TrainConfig
    algorithm: Any
    hyper: Dict[str, Any]
    budget: Budget
    nsteps: int
    every: int
    model_path: Path
    checkpoints: TrainingCheckpoint
    settings: Dict[str, Any]


def _plan(config: TrainConfig) -> _Plan:
    """``config`` with its agent's defaults filled in; ValueError for an unknown agent or a negative period."""
    import torch

    from drone_ml_main.rl.policies import _algorithm_class

    if config.agent not in AGENT_TRAINING:
        raise ValueError(f"unknown agent {config.agent!r}; valid agents: {', '.join(AGENTS)}")
    if config.torch_threads is not None:
        torch.set_num_threads(int(config.torch_threads))
    training = AGENT_TRAINING[config.agent]
    nsteps = int(config.nsteps) if config.nsteps is not None else _params.get_int("nsteps", config.params)
    budget = training.budget(config, nsteps)
    hyper = training.hyperparameters(config.params)
    every = CHECKPOINT_EVERY.get(config.env, 0) if config.checkpoint_every is None else int(config.checkpoint_every)
    if every < 0:
        raise ValueError(f"checkpoint_every must be >= 0 episodes, got {every}")
    model_path = Path(config.out) if config.out is not None else default_model_path(config.agent, config.env)
    settings = {"agent": config.agent, "env": config.env, "seed": config.seed, "episodes": budget.episodes,
                "timesteps": budget.timesteps, "n_envs": budget.n_envs, "nsteps": nsteps, "scenario": config.scenario}
    return _Plan(config, _algorithm_class(training.algorithm), hyper, budget, nsteps, every, model_path,
                 TrainingCheckpoint(model_path), settings)


class _Run:
    """A run under way: its environments and model, fresh or from the checkpoint resumed, and its wall clock.

    :param plan: the resolved settings.
    """

    def __init__(self, plan: _Plan) -> None:
        config, checkpoints = plan.config, plan.checkpoints
        if not config.resume and checkpoints.exists():
            raise CheckpointError(f"a stopped run's checkpoint is in {checkpoints.folder}: continue it with --resume "
                                  f"(make train-rl ... RESUME=1), or remove that folder to start anew")
        self.plan = plan
        self.state = _resume_state(checkpoints, plan.settings) if config.resume else None
        self.done = episodes_done(self.state)
        # a resumed run's environments draw new layouts: seeded past the episodes already played (rl.checkpoint)
        self.vec_env = _make_env(config.env, plan.budget.n_envs, config.seed + self.done, plan.nsteps,
                                 config.scenario, config.env_factory, config.ros_masters)
        tb = str(config.tensorboard_dir) if config.tensorboard_dir is not None else None
        if self.state is not None:
            self.model: Any = checkpoints.load_model(plan.algorithm, self.vec_env, tensorboard_log=tb)
            self.model.set_random_seed(config.seed + self.done)  # load() seeded the envs with the stored seed again
        else:
            self.model = plan.algorithm("MlpPolicy", self.vec_env, seed=config.seed, tensorboard_log=tb, verbose=0,
                                        device="cpu", **plan.hyper)
        self.wall_before = float(self.state["train_wall_s"]) if self.state is not None else 0.0
        self.start = time.perf_counter()
        self.resumed_at = list(self.state.get("resumed_at", [])) + [self.done] if self.state is not None else []

    def wall(self) -> float:
        """Training wall time of the whole run so far, s (the runs before a resume included)."""
        return self.wall_before + time.perf_counter() - self.start

    def save_checkpoint(self, records: List[EpisodeRecord]) -> Path:
        """Checkpoint the model with ``records``, the episodes finished; its folder."""
        return self.plan.checkpoints.save(self.model, dict(self.plan.settings, episodes_done=len(records),
                                                           resumed_at=self.resumed_at, train_wall_s=self.wall(),
                                                           records=[r.to_json() for r in records]))


def _episode_log_path(config: TrainConfig) -> Optional[Path]:
    """runs/rl_training/<agent>[_ros]_episodes.jsonl (under ``log_dir``), None without a log folder."""
    if config.log_dir is None:
        return None
    return Path(config.log_dir) / f"{config.agent}{'' if config.env == 'fast' else '_ros'}_episodes.jsonl"


def _callback(run: _Run) -> EpisodeLogCallback:
    """The episode log, progress bar and checkpoints of ``run`` (counting in episodes when it has a number)."""
    plan = run.plan
    budget = plan.budget
    if budget.episodes:
        bar_total, unit = budget.episodes, "episodes"
    else:  # PPO collects whole rollouts: the run ends at the next multiple of n_steps * n_envs
        rollout = plan.hyper["n_steps"] * budget.n_envs
        bar_total, unit = -(-budget.timesteps // rollout) * rollout, "timesteps"
    records0 = [EpisodeRecord(**r) for r in run.state["records"]] if run.state is not None else []
    return EpisodeLogCallback(_episode_log_path(plan.config), max_episodes=budget.episodes, total=bar_total,
                              unit=unit, progress=plan.config.progress, records=records0,
                              checkpoint=run.save_checkpoint, checkpoint_every=plan.every)


def _learn(run: _Run, callback: EpisodeLogCallback) -> None:
    """Train ``run``'s model to its budget; TrainingStopped or TrainingCrashed (after a checkpoint) when it fails."""
    plan, model = run.plan, run.model
    remaining = max(plan.budget.timesteps - model.num_timesteps, 0)
    if plan.budget.episodes and run.state is not None:  # the steps of the episodes cut short by the stop do not count
        remaining = max(remaining, (plan.budget.episodes - run.done) * plan.nsteps)
    try:
        model.learn(total_timesteps=remaining, callback=callback, tb_log_name=plan.config.agent, progress_bar=False,
                    reset_num_timesteps=run.state is None)
    except _STOPS as exc:
        raise _stopped(exc, callback, run.save_checkpoint, run.vec_env) from None
    except Exception as exc:  # a bug or a protocol error: the run so far is kept all the same
        folder = run.save_checkpoint(callback.records)
        callback._on_training_end()
        raise TrainingCrashed(f"training crashed after {len(callback.records)} episodes ({type(exc).__name__}: "
                              f"{exc}); checkpoint {folder}: --resume continues it once the cause is fixed") from exc


def _finish(run: _Run, callback: EpisodeLogCallback) -> TrainResult:
    """Save the trained agent, its hash and metadata, drop the checkpoints; what was written where."""
    plan, model, config = run.plan, run.model, run.plan.config
    wall = run.wall()
    atomic_save(model.save, plan.model_path)  # first: a worker that fails to close must not cost the agent
    record_agent_hash(plan.model_path)  # what this run wrote is the agent: a shipped one is checked against it
    _close_quietly(run.vec_env)
    settings = dict(plan.settings, resumed_at=run.resumed_at,
                    lockstep_pipeline=_lockstep_pipeline(config.env, config.ros_masters))
    meta_path = _write_metadata(model, plan.model_path, callback.records, settings, plan.algorithm.__name__,
                                plan.hyper, config.ros_masters, wall)
    plan.checkpoints.remove()  # the finished agent replaces them
    records = callback.records
    return TrainResult(agent=config.agent, env=config.env, model_path=plan.model_path, metadata_path=meta_path,
                       log_path=_episode_log_path(config), episodes=len(records),
                       timesteps=int(model.num_timesteps), train_wall_s=wall,
                       mean_reward_last_100=float(np.mean([r.reward for r in records[-100:]])) if records
                       else float("nan"))


def train_config(config: TrainConfig) -> TrainResult:
    """Train ``config.agent`` in ``config.env`` and save it (see the module docstring and :class:`TrainConfig`).

    :param config: the run's settings.
    Raises TrainingStopped, naming the checkpoint, when the run is stopped before its end; TrainingCrashed when it
    fails otherwise; CheckpointError when a checkpoint is in the way of a fresh run or cannot be resumed.
    """
    run = _Run(_plan(config))
    callback = _callback(run)
    _learn(run, callback)
    return _finish(run, callback)


def train(agent: str, **options: Any) -> TrainResult:
    """:func:`train_config` of ``TrainConfig(agent, **options)`` (the options are :class:`TrainConfig`'s fields).

    :param agent: ``dqn_thesis`` | ``rl`` (:data:`AGENT_TRAINING`).
    :param options: the other fields of :class:`TrainConfig`, by name.
    """
    return train_config(TrainConfig(agent, **options))


class TrainingStopped(RuntimeError):
    """A training run stopped before its end (Ctrl-C, a simulator or an environment worker gone); the message says
    after how many episodes, why, and which checkpoint ``--resume`` continues from."""


class TrainingCrashed(RuntimeError):
    """A training run that raised something else (chained as the cause); its checkpoint is named, as for a stop."""


def _close_quietly(vec_env: VecEnv) -> None:
    try:
        vec_env.close()
    except (OSError, EOFError, AttributeError):  # workers already gone (the same Ctrl-C, a dead simulator)
        pass


# What stops a run from outside: Ctrl-C, the environment workers or simulators it talks to going away (EOFError,
# BrokenPipeError, ConnectionError from a SubprocVecEnv pipe), a control node that stopped answering (rl.ros_env's
# ControlNodeTimeout is a TimeoutError).
_STOPS = (KeyboardInterrupt, EOFError, BrokenPipeError, ConnectionError, TimeoutError)


def _stopped(exc: BaseException, callback: EpisodeLogCallback, save: Callable[[List[EpisodeRecord]], Path],
             vec_env: VecEnv) -> TrainingStopped:
    """Checkpoint the run at its last finished episode and say so (the episode under way is lost, its
    transitions stay in the replay buffer)."""
    folder = save(callback.records)
    callback._on_training_end()  # close the log and the bar: SB3 skips it when learn() raises
    _close_quietly(vec_env)
    reason = type(exc).__name__ + (f": {exc}" if str(exc) else "")
    return TrainingStopped(f"training stopped after {len(callback.records)} episodes ({reason}); checkpoint "
                           f"{folder}: the same command with --resume continues it")


def _resume_state(checkpoints: TrainingCheckpoint, settings: Dict[str, Any]) -> Dict[str, Any]:
    state = checkpoints.load_state()
    check_settings(state, settings, checkpoints.latest())
    return state


def _lockstep_pipeline(env: str, ros_masters: Sequence[str]) -> Any:
    """Whether the simulators trained on ran pipelined lockstep (each setpoint one gated frame late): True or
    False when they all say the same, else each one's answer (None: not known); None for the fast environment."""
    if env != "ros":
        return None
    from drone_ml_main.rl.ros_env import simulator_lockstep_pipeline

    answers = [simulator_lockstep_pipeline(uri) for uri in ros_masters] or [simulator_lockstep_pipeline()]
    return answers[0] if len(set(answers)) == 1 else answers


def _write_metadata(model: Any, model_path: Path, records: Sequence[EpisodeRecord], settings: Dict[str, Any],
                    algorithm: str, hyper: Dict[str, Any], ros_masters: Sequence[str], wall: float) -> Path:
    """config/agents/<agent>.json beside the zip (module docstring)."""
    from drone_ml_main.rl.travel_model import load as load_travel_model

    shipped = _downsample(records, MAX_SHIPPED_EPISODES)
    env = settings["env"]
    meta = {
        "agent": settings["agent"], "algorithm": algorithm, "env": env, "scenario": settings["scenario"],
        "seed": settings["seed"], "nsteps": settings["nsteps"], "n_envs": settings["n_envs"],
        "simulators": len(ros_masters) or (1 if env == "ros" else 0),
        "lockstep_pipeline": settings.get("lockstep_pipeline"),
        "episodes": len(records), "timesteps": int(model.num_timesteps), "resumed_at_episodes": settings["resumed_at"],
        "train_wall_s": wall, "hyperparameters": _jsonable(hyper), "versions": _versions(),
        "travel_model_source": load_travel_model().source if env == "fast" else None,
        "mean_reward_last_100": float(np.mean([r.reward for r in records[-100:]])) if records else None,
        "success_rate_last_100": float(np.mean([r.success for r in records[-100:]])) if records else None,
        "learning_curve": {"episode": [r.episode for r in shipped], "reward": [r.reward for r in shipped]},
        "step_reward_map": {"episode": [r.episode for r in shipped], "step_rewards": [r.step_rewards for r in shipped]},
    }
    return atomic_write_json(model_path.with_suffix(".json"), meta)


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
                   "agri_uav/rl_ros.py --workers N)")
    p.add_argument("--checkpoint-every", type=int, default=None, metavar="EPISODES",
                   help=f"checkpoint every N finished episodes and when stopped, 0: never (default: "
                        f"{', '.join(f'{k} {v}' for k, v in CHECKPOINT_EVERY.items())})")
    p.add_argument("--resume", action="store_true",
                   help="continue the stopped run from its newest checkpoint (same settings) to its budget")
    return p


def report(result: TrainResult) -> None:
    """Print where the trained agent went and how training ended."""
    print(json.dumps({"agent": result.agent, "env": result.env, "model": str(result.model_path),
                      "metadata": str(result.metadata_path), "episode_log": str(result.log_path),
                      "episodes": result.episodes, "timesteps": result.timesteps,
                      "train_wall_s": round(result.train_wall_s, 2),
                      "mean_reward_last_100": result.mean_reward_last_100}, indent=2))


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    """The :class:`TrainConfig` of a command line parsed by :func:`build_parser`."""
    return TrainConfig(args.agent, env=args.env, seed=args.seed, episodes=args.episodes, timesteps=args.timesteps,
                       n_envs=args.n_envs, nsteps=args.nsteps, scenario=args.scenario, out=args.out,
                       tensorboard_dir=args.tensorboard, log_dir=args.log_dir, progress=not args.no_progress,
                       ros_masters=[m for m in args.ros_masters.split(",") if m],
                       checkpoint_every=args.checkpoint_every, resume=args.resume)


def run(args: argparse.Namespace) -> TrainResult:
    """:func:`train_config` with the parsed command line."""
    return train_config(config_from_args(args))


def stop_on_signals() -> None:
    """Ctrl-C (SIGINT) and SIGTERM stop a training run as a KeyboardInterrupt, so it writes its checkpoint; also
    when the process started with SIGINT ignored, as a job started in the background inherits it."""
    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stop)


def run_checked(args: argparse.Namespace, prog: str) -> Tuple[Optional[TrainResult], int]:
    """:func:`run`, and its exit code: 0; 2 for bad settings (n_envs and masters, episodes, a checkpoint that
    cannot be resumed), 130 for a stopped run (then the checkpoint is named), each as one line on stderr. SIGINT
    and SIGTERM stop the run (:func:`stop_on_signals`)."""
    stop_on_signals()
    try:
        return run(args), 0
    except ValueError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return None, 2
    except TrainingStopped as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return None, 130


def main(argv: Optional[Iterable[str]] = None) -> int:
    """``python -m drone_ml_main.rl.train --agent dqn_thesis|rl [--env fast|ros] ...``; prints a JSON summary."""
    args = build_parser("python -m drone_ml_main.rl.train", "fast", None).parse_args(
        list(argv) if argv is not None else None)
    result, code = run_checked(args, "rl.train")
    if result is not None:
        report(result)
    return code


if __name__ == "__main__":
    sys.exit(main())
