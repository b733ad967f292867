"""Speed benchmark of the fast RL environment and of the dqn_thesis training.

``python -m drone_ml_main.rl.bench [--episodes N] [--n-envs K] [--skip-train]`` prints one JSON object:

- ``fast_env_episodes_per_s``: FastTargetEnv episodes per wall second, one environment, random actions among the
  targets not yet reached (environment cost only: reset + five steps);
- ``fast_env_vec_episodes_per_s``: the same through a stable-baselines3 DummyVecEnv of ``n_envs`` environments
  (batched step calls, auto-reset), and ``fast_env_subproc_episodes_per_s`` through a SubprocVecEnv (one process
  per environment; only faster than the single env when cores are free);
- ``dqn_thesis_train_s``: wall seconds of a full dqn_thesis training (600 episodes, table 5.5) in the fast env,
  written to a temporary folder (the shipped agent is not touched).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from typing import Any, Dict, Iterable, Optional

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from drone_ml_main.rl.fast_env import FastTargetEnv, make_fast_vec_env


def single_env_episodes_per_s(episodes: int = 2000, seed: int = 0) -> float:
    """Episodes per wall second of one FastTargetEnv with random unreached-target actions."""
    env = FastTargetEnv()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(episodes):
        env.reset()
        done = False
        while not done:
            action = int(rng.choice(np.flatnonzero(env.action_masks())))
            _, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    return episodes / (time.perf_counter() - start)


def vec_env_episodes_per_s(venv: VecEnv, episodes: int = 2000, seed: int = 0) -> float:
    """Episodes per wall second finished by ``venv`` (random unreached-target actions, auto-reset)."""
    rng = np.random.default_rng(seed)
    venv.reset()
    finished = 0
    start = time.perf_counter()
    while finished < episodes:
        masks = np.array(venv.env_method("action_masks"))
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in masks])
        _, _, dones, _ = venv.step(actions)
        finished += int(np.sum(dones))
    rate = finished / (time.perf_counter() - start)
    venv.close()
    return rate


def dqn_thesis_train_s(seed: int = 0) -> Dict[str, Any]:
    """Wall seconds, episodes and timesteps of one dqn_thesis training (fast env) into a temporary folder."""
    from drone_ml_main.rl.train import train

    with tempfile.TemporaryDirectory() as tmp:
        result = train("dqn_thesis", env="fast", seed=seed, out=os.path.join(tmp, "dqn_thesis.zip"),
                       tensorboard_dir=None, log_dir=None, progress=False)
    return {"train_s": result.train_wall_s, "episodes": result.episodes, "timesteps": result.timesteps}


def run(episodes: int = 2000, n_envs: int = 4, train: bool = True, seed: int = 0) -> Dict[str, Any]:
    """All measurements as a dict (see the module docstring)."""
    out: Dict[str, Any] = {"episodes_measured": episodes, "n_envs": n_envs, "cpu_count": os.cpu_count()}
    out["fast_env_episodes_per_s"] = single_env_episodes_per_s(episodes, seed)
    out["fast_env_vec_episodes_per_s"] = vec_env_episodes_per_s(
        make_fast_vec_env(n_envs, seed=seed, vec_env_cls=DummyVecEnv), episodes, seed)
    out["fast_env_subproc_episodes_per_s"] = vec_env_episodes_per_s(
        make_fast_vec_env(n_envs, seed=seed, vec_env_cls=SubprocVecEnv), episodes, seed)
    if train:
        dqn = dqn_thesis_train_s(seed)
        out["dqn_thesis_train_s"] = dqn["train_s"]
        out["dqn_thesis_episodes"] = dqn["episodes"]
        out["dqn_thesis_timesteps"] = dqn["timesteps"]
    return out


def main(argv: Optional[Iterable[str]] = None) -> int:
    """Print the benchmark JSON."""
    p = argparse.ArgumentParser(prog="python -m drone_ml_main.rl.bench", description=__doc__.split("\n")[0])
    p.add_argument("--episodes", type=int, default=2000)
    p.add_argument("--n-envs", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--skip-train", action="store_true", help="do not time the dqn_thesis training")
    args = p.parse_args(list(argv) if argv is not None else None)
    print(json.dumps(run(args.episodes, args.n_envs, not args.skip_train, args.seed), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
