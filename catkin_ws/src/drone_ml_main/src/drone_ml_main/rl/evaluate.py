"""Evaluation of the target-order policies and the figures of thesis 6.29-6.32.

``python -m drone_ml_main.rl.evaluate --env fast|ros [--episodes N]`` (``make eval-rl ENV=... EPISODES=...``):

- runs every policy (default: nearest, optimal, rl, dqn_thesis; dqn_thesis_ros when named) on the same episodes:
  episode i is ``env.reset(seed=seed + i)`` (the fast env draws its scenario from that seed; the ROS env passes it to
  the control node as the ``RL_scenario_seed`` parameter), nst_eval = 10 steps per episode;
- prints a table and writes runs/rl_eval_<env>.json: ``{"env", "episodes", "seed", "policies": {name:
  {mean_reward, std_reward, mean_reward_thesis_clock, success_rate, mean_mission_time_s, revisits, ...}},
  "per_episode": {name: [reward, ...]}, "episode_results": {name: [one EpisodeResult as a dict, ...]},
  "thesis_reference": {...}, "goals": {...}}``. mean_mission_time_s is the mean episode time (sim s after the scan)
  of the successful episodes (null when none); revisits the mean number of already-reached choices per episode.
  mean_reward_thesis_clock scores the same episodes with the thesis's clock, which starts at the reset, so the scan
  counts in 250 - 0.03 t^2 (the time limit stays the environment's). The thesis's own numbers (Gazebo, 100
  episodes: DQN 77.41, nearest-first 141.29) stand beside them;
- draws into runs/rl_figures/: the cumulative (per-episode) reward over the training episodes of each agent
  evaluated (figure 6.29), the per-step reward colour map of the training (figure 6.30) and the evaluation reward per
  episode of every policy (figures 6.31 / 6.32). Training curves come from runs/rl_training/<agent>_episodes.jsonl
  when present, else from the shipped config/agents/<agent>.json.

Default 100 episodes in the fast env, 20 in the ROS env (that one needs the simulation and actuate_RL_choice.py).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np
from tqdm import tqdm

from drone_ml_main import params as _params
from drone_ml_main.rl.policies import (AGENT_POLICIES, KNOWN_POLICIES, POLICY_NAMES, AgentPolicy, Policy,
                                       agent_metadata_path, load_agent, make_policy)
from uav_common import seeds


PathLike = Union[str, os.PathLike]

THESIS_REFERENCE: Dict[str, Any] = {
    "source": "thesis 6.3.3: Gazebo simulation, 100 evaluation episodes, Tensorforce DQN vs deterministic policy",
    "episodes": 100,
    "mean_reward": {"dqn_thesis": 77.41, "nearest": 141.29},
}
DEFAULT_EPISODES: Dict[str, int] = {"fast": 100, "ros": 20}
#: First episode seed: the evaluation worlds (uav_common.seeds), never a training environment's seed.
DEFAULT_SEED: int = seeds.EVALUATION.start
RUNS_DIR = Path("runs")
DEFAULT_FIGURES_DIR = RUNS_DIR / "rl_figures"
DEFAULT_TRAINING_LOG_DIR = RUNS_DIR / "rl_training"
OPTIMAL_FRACTION_GOAL = 0.98


@dataclass
class EpisodeResult:
    """One evaluation episode of one policy: thesis reward and outcome."""

    seed: int
    reward: float
    success: bool
    mission_time_s: float
    revisits: int
    steps: int
    done_reason: Optional[str]
    #: the same episode scored on the thesis's clock (reward 250 - 0.03 t^2 with t from the reset, so the scan
    #: counts); None when the environment does not report it
    reward_thesis_clock: Optional[float] = None
    actions: List[int] = field(default_factory=list)
    step_rewards: List[float] = field(default_factory=list)


def run_episode(env: Any, policy: Policy, seed: int) -> EpisodeResult:
    """Play one episode of ``env`` (reset with ``seed``) with ``policy`` until terminated or truncated."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    actions: List[int] = []
    rewards: List[float] = []
    thesis_clock: List[Optional[float]] = []
    info: Dict[str, Any] = {}
    done = False
    while not done:
        action = int(policy.act(obs))
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        rewards.append(float(reward))
        thesis_clock.append(info.get("reward_thesis_clock"))
        done = terminated or truncated
    return EpisodeResult(seed=seed, reward=float(sum(rewards)), success=bool(info.get("is_success", False)),
                         mission_time_s=float(info.get("episode_time_s", math.nan)),
                         revisits=int(info.get("revisits", 0)), steps=len(actions), done_reason=info.get("done_reason"),
                         reward_thesis_clock=None if None in thesis_clock else float(sum(thesis_clock)),
                         actions=actions, step_rewards=rewards)


def evaluate(env: Any, policies: Dict[str, Policy], episodes: int, seed: int = 0,
             progress: bool = True) -> Dict[str, List[EpisodeResult]]:
    """Run every policy on episodes ``seed .. seed + episodes - 1`` (the same scenarios for every policy)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    results: Dict[str, List[EpisodeResult]] = {name: [] for name in policies}
    with tqdm(total=episodes * len(policies), unit="episode", desc="evaluation", disable=not progress,
              dynamic_ncols=True) as bar:
        for name, policy in policies.items():
            bar.set_postfix(policy=name, refresh=False)
            for i in range(episodes):
                results[name].append(run_episode(env, policy, seed + i))
                bar.update(1)
    return results


def summarize(episodes: Sequence[EpisodeResult]) -> Dict[str, Any]:
    """mean/std reward (ours and, when every episode has it, the thesis clock's), success rate, mean mission time
    of successful episodes (s), mean revisits per episode."""
    rewards = np.array([e.reward for e in episodes], dtype=np.float64)
    times = [e.mission_time_s for e in episodes if e.success]
    thesis = [e.reward_thesis_clock for e in episodes]
    return {"mean_reward": float(rewards.mean()), "std_reward": float(rewards.std()),
            "mean_reward_thesis_clock": None if None in thesis else float(np.mean(thesis)),
            "success_rate": float(np.mean([e.success for e in episodes])),
            "mean_mission_time_s": float(np.mean(times)) if times else None,
            "revisits": float(np.mean([e.revisits for e in episodes])),
            "min_reward": float(rewards.min()), "max_reward": float(rewards.max()), "episodes": len(episodes)}


def goals(summary: Dict[str, Dict[str, Any]]) -> Dict[str, Any]:
    """The issue's goals for the ``rl`` agent: mean reward >= nearest's and >= 98 % of optimal's."""
    out: Dict[str, Any] = {}
    if "rl" in summary and "nearest" in summary:
        out["rl_ge_nearest"] = summary["rl"]["mean_reward"] >= summary["nearest"]["mean_reward"]
    if "rl" in summary and "optimal" in summary:
        ratio = summary["rl"]["mean_reward"] / summary["optimal"]["mean_reward"]
        out["rl_over_optimal"] = ratio
        out["rl_ge_98pct_optimal"] = ratio >= OPTIMAL_FRACTION_GOAL
    return out


def make_env(env: str, nsteps: Optional[int] = None, scenario: str = "scattered") -> Any:
    """The evaluation environment: FastTargetEnv or RosTargetEnv with nst_eval (10) steps per episode."""
    n = int(nsteps) if nsteps is not None else _params.get_int("nst_eval")
    if env == "fast":
        from drone_ml_main.rl.fast_env import FastTargetEnv

        return FastTargetEnv(nsteps=n, scenario=scenario)
    if env == "ros":
        from drone_ml_main.rl.ros_env import RosTargetEnv, simulator_lockstep_pipeline

        environment = RosTargetEnv(nsteps=n)
        environment.lockstep_pipeline = simulator_lockstep_pipeline()
        return environment
    raise ValueError(f"unknown env {env!r}; valid: fast, ros")


def report(env_name: str, results: Dict[str, List[EpisodeResult]], seed: int) -> Dict[str, Any]:
    """The runs/rl_eval_<env>.json document of an evaluation."""
    summary = {name: summarize(eps) for name, eps in results.items()}
    episodes = len(next(iter(results.values()))) if results else 0
    return {"env": env_name, "episodes": episodes, "seed": seed, "nsteps": None, "policies": summary,
            "per_episode": {name: [e.reward for e in eps] for name, eps in results.items()},
            "episode_results": {name: [asdict(e) for e in eps] for name, eps in results.items()},
            "thesis_reference": THESIS_REFERENCE, "goals": goals(summary)}


def default_out(env_name: str) -> Path:
    """runs/rl_eval_<env>.json: where an evaluation's document goes unless told otherwise."""
    return RUNS_DIR / f"rl_eval_{env_name}.json"


def check_policy_names(names: Sequence[str]) -> None:
    """ValueError naming the valid policies unless every name is one (and there is at least one)."""
    unknown = [n for n in names if n not in KNOWN_POLICIES]
    if unknown or not names:
        raise ValueError(f"unknown policies {unknown or names}; valid policies: {', '.join(KNOWN_POLICIES)}")


def shard_episodes(seed: int, episodes: int, shards: int) -> List[Tuple[int, int]]:
    """Episodes ``seed .. seed + episodes - 1`` cut into at most ``shards`` contiguous (first seed, count) parts
    of sizes differing by at most one (for simulators run side by side: agri_uav/rl_ros.py --workers)."""
    if episodes < 1 or shards < 1:
        raise ValueError(f"need episodes >= 1 and shards >= 1, got {episodes}, {shards}")
    n = min(shards, episodes)
    sizes = [episodes // n + (1 if i < episodes % n else 0) for i in range(n)]
    starts = [seed + sum(sizes[:i]) for i in range(n)]
    return list(zip(starts, sizes))


def merge_reports(docs: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """One evaluation document from the documents of contiguous seed ranges (:func:`shard_episodes`), as if one
    environment had played them all: ValueError when they do not tile one range or differ in env or policies."""
    if not docs:
        raise ValueError("no evaluation documents to merge")
    docs = sorted(docs, key=lambda d: d["seed"])
    names = list(docs[0]["episode_results"])
    for before, after in zip(docs, docs[1:]):
        if after["seed"] != before["seed"] + before["episodes"]:
            raise ValueError(f"seed ranges do not join: {before['seed']}+{before['episodes']} then {after['seed']}")
    for doc in docs:
        if (doc["env"] != docs[0]["env"] or list(doc["episode_results"]) != names
                or doc.get("lockstep_pipeline") != docs[0].get("lockstep_pipeline")):
            raise ValueError("documents of different environments, lockstep modes or policies")
    results = {name: [EpisodeResult(**e) for doc in docs for e in doc["episode_results"][name]] for name in names}
    merged = report(docs[0]["env"], results, docs[0]["seed"])
    merged.update(nsteps=docs[0].get("nsteps"), scenario=docs[0].get("scenario"),
                  lockstep_pipeline=docs[0].get("lockstep_pipeline"))
    return merged


def thesis_reference(reference: Dict[str, float], name: str) -> Optional[float]:
    """The thesis's mean reward to set beside policy ``name``: its own, or that of the agent it is a training of
    (``dqn_thesis_ros`` is the thesis's DQN trained in the simulator, as the thesis trained it); None if none."""
    base = name[:-len("_ros")] if name.endswith("_ros") else name
    return reference.get(name, reference.get(base))


def format_table(doc: Dict[str, Any]) -> str:
    """Plain-text table of an evaluation document, with the thesis reference column."""
    ref = doc["thesis_reference"]["mean_reward"]
    lines = [f"RL evaluation, env={doc['env']}, {doc['episodes']} episodes (seeds {doc['seed']}..."
             f"{doc['seed'] + doc['episodes'] - 1}); thesis clk: mean reward with the clock from the reset",
             f"{'policy':<15}{'mean':>9}{'std':>8}{'thesis clk':>11}{'success':>9}{'time_s':>8}{'revisits':>9}"
             f"{'thesis':>9}"]
    for name, s in doc["policies"].items():
        t = f"{s['mean_mission_time_s']:.1f}" if s["mean_mission_time_s"] is not None else "-"
        clock = s.get("mean_reward_thesis_clock")
        clock_text = f"{clock:.2f}" if clock is not None else "-"
        thesis_value = thesis_reference(ref, name)
        thesis = f"{thesis_value:.2f}" if thesis_value is not None else "-"
        lines.append(f"{name:<15}{s['mean_reward']:>9.2f}{s['std_reward']:>8.2f}{clock_text:>11}"
                     f"{s['success_rate']:>9.2f}{t:>8}{s['revisits']:>9.2f}{thesis:>9}")
    for key, value in doc.get("goals", {}).items():
        lines.append(f"  {key}: {value:.4f}" if isinstance(value, float) and not isinstance(value, bool)
                     else f"  {key}: {value}")
    return "\n".join(lines)


# --- figures ------------------------------------------------------------------------------------------------------

def load_training_log(agent: str, log_dir: Optional[PathLike] = DEFAULT_TRAINING_LOG_DIR,
                      agents_dir: Optional[PathLike] = None) -> Optional[Dict[str, Any]]:
    """Training episodes of ``agent``: {"episode": [...], "reward": [...], "step_rewards": [[...], ...], "source"}.

    From runs/rl_training/<agent>_episodes.jsonl when it exists, else from the shipped metadata JSON; None if
    neither exists.
    """
    if log_dir is not None:
        path = Path(log_dir) / f"{agent}_episodes.jsonl"
        if path.exists():
            episodes, rewards, steps = [], [], []
            with open(path, "r", encoding="utf-8") as f:
                for line in f:
                    if line.strip():
                        rec = json.loads(line)
                        episodes.append(int(rec["episode"]))
                        rewards.append(float(rec["reward"]))
                        steps.append([float(r) for r in rec["step_rewards"]])
            if episodes:
                return {"episode": episodes, "reward": rewards, "step_rewards": steps, "source": str(path)}
    meta_path = agent_metadata_path(agent, agents_dir)
    if meta_path.exists():
        with open(meta_path, "r", encoding="utf-8") as f:
            meta = json.load(f)
        return {"episode": meta["learning_curve"]["episode"], "reward": meta["learning_curve"]["reward"],
                "step_rewards": meta["step_reward_map"]["step_rewards"],
                "step_episodes": meta["step_reward_map"]["episode"], "source": str(meta_path)}
    return None


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _rolling_mean(values: np.ndarray, window: int) -> np.ndarray:
    if len(values) < window:
        window = max(1, len(values))
    kernel = np.ones(window) / window
    valid = np.convolve(values, kernel, mode="valid")
    return np.concatenate([np.full(window - 1, np.nan), valid])


def plot_training_reward(log: Dict[str, Any], agent: str, path: PathLike) -> Path:
    """Figure 6.29: cumulative reward of every training episode, with a moving mean."""
    plt = _pyplot()
    episodes = np.asarray(log["episode"]) + 1
    rewards = np.asarray(log["reward"], dtype=np.float64)
    window = max(1, min(1000, len(rewards) // 20))
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(episodes, rewards, ".", ms=2.5, alpha=0.45, color="tab:blue", label="episode reward")
    ax.plot(episodes, _rolling_mean(rewards, window), "-", color="tab:red", lw=1.6,
            label=f"moving mean ({window} episodes)")
    ax.set_title(f"Cumulative reward across training episodes: {agent}")
    ax.set_xlabel("training episode [-]")
    ax.set_ylabel("cumulative episode reward [-]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    return _save(fig, path)


def plot_step_reward_map(log: Dict[str, Any], agent: str, path: PathLike) -> Path:
    """Figure 6.30: colour map of the reward of every step (rows: training episodes, columns: steps)."""
    plt = _pyplot()
    rows = log["step_rewards"]
    episodes = np.asarray(log.get("step_episodes", log["episode"])) + 1
    width = max((len(r) for r in rows), default=1)
    grid = np.full((len(rows), width), np.nan)
    for i, r in enumerate(rows):
        grid[i, : len(r)] = r
    from matplotlib.colors import TwoSlopeNorm

    finite = grid[np.isfinite(grid)]
    low = min(-1.0, float(finite.min())) if finite.size else -1.0
    high = max(1.0, float(finite.max())) if finite.size else 1.0
    fig, ax = plt.subplots(figsize=(9, 5))
    cmap = plt.get_cmap("RdYlGn").copy()
    cmap.set_bad("lightgrey")
    # separate scales below and above 0: a -10 revisit is as red as the best completion is green (figure 6.30)
    image = ax.imshow(np.ma.masked_invalid(grid).T, aspect="auto", origin="lower", cmap=cmap,
                      norm=TwoSlopeNorm(vcenter=0.0, vmin=low, vmax=high), interpolation="nearest",
                      extent=(float(episodes[0]) - 0.5, float(episodes[-1]) + 0.5, 0.5, width + 0.5))
    fig.colorbar(image, ax=ax, label="step reward [-]", ticks=[low, low / 2.0, 0.0, high / 2.0, high])
    ax.set_title(f"Reward at each step during training: {agent} (grey: episode over)")
    ax.set_xlabel("training episode [-]")
    ax.set_ylabel("step [-]")
    ax.plot([], [], "s", color="lightgrey", label="no step (episode ended)")
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, path)


def plot_eval_rewards(doc: Dict[str, Any], path: PathLike) -> Path:
    """Figures 6.31 / 6.32: evaluation reward of every episode per policy, thesis means as dashed lines."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    colors = {"nearest": "tab:blue", "optimal": "tab:green", "rl": "tab:red", "dqn_thesis": "tab:purple",
              "dqn_thesis_ros": "tab:orange"}
    for name, rewards in doc["per_episode"].items():
        mean = doc["policies"][name]["mean_reward"]
        ax.plot(np.arange(1, len(rewards) + 1), rewards, "o-", ms=3, lw=0.8, color=colors.get(name),
                label=f"{name} (mean {mean:.2f})")
    for name, value in doc["thesis_reference"]["mean_reward"].items():
        ax.axhline(value, ls="--", lw=1.0, color=colors.get(name, "grey"),
                   label=f"thesis {name} mean {value:.2f} (Gazebo)")
    ax.set_title(f"Reward across evaluation episodes ({doc['env']} environment, {doc['episodes']} episodes)")
    ax.set_xlabel("evaluation episode [-]")
    ax.set_ylabel("cumulative episode reward [-]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8, ncol=2)
    return _save(fig, path)


def _save(fig: Any, path: PathLike) -> Path:
    import matplotlib.pyplot as plt

    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name("." + target.stem + ".tmp.png")
    fig.tight_layout()
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, target)
    return target


def draw_figures(doc: Dict[str, Any], figures_dir: PathLike = DEFAULT_FIGURES_DIR,
                 log_dir: Optional[PathLike] = DEFAULT_TRAINING_LOG_DIR,
                 agents_dir: Optional[PathLike] = None) -> List[Path]:
    """All figures (see the module docstring) into ``figures_dir``; returns the PNG paths."""
    out = Path(figures_dir)
    paths = [plot_eval_rewards(doc, out / f"eval_reward_per_episode_{doc['env']}.png")]
    for agent in (a for a in AGENT_POLICIES if a in doc["policies"]):  # the training of each agent evaluated
        log = load_training_log(agent, log_dir, agents_dir)
        if log is None:
            continue
        paths.append(plot_training_reward(log, agent, out / f"training_cumulative_reward_{agent}.png"))
        paths.append(plot_step_reward_map(log, agent, out / f"training_step_reward_map_{agent}.png"))
    return paths


# --- entry points -----------------------------------------------------------------------------------------------

def run_evaluation(env_name: str = "fast", episodes: Optional[int] = None, seed: int = DEFAULT_SEED,
                   policy_names: Sequence[str] = POLICY_NAMES, out: Optional[PathLike] = None,
                   figures_dir: Optional[PathLike] = DEFAULT_FIGURES_DIR, scenario: str = "scattered",
                   agents_dir: Optional[PathLike] = None, env: Any = None, progress: bool = True,
                   training_log_dir: Optional[PathLike] = DEFAULT_TRAINING_LOG_DIR) -> Dict[str, Any]:
    """Evaluate ``policy_names`` on ``env_name``, write the JSON (default runs/rl_eval_<env>.json) and figures.

    ``env`` replaces the environment built by :func:`make_env` (tests). ``training_log_dir``: where the training
    episode logs of the figures are looked for first. Returns the JSON document.
    """
    check_policy_names(policy_names)
    n = int(episodes) if episodes is not None else DEFAULT_EPISODES.get(env_name, 100)
    environment = env if env is not None else make_env(env_name, scenario=scenario)
    policies = {name: make_policy(name, agents_dir=agents_dir) for name in policy_names}
    results = evaluate(environment, policies, n, seed=seed, progress=progress)
    doc = report(env_name, results, seed)
    doc["nsteps"] = int(getattr(environment, "nsteps", 0)) or None
    doc["scenario"] = scenario if env_name == "fast" else None
    # the ROS environment's simulator in pipelined lockstep (each setpoint one frame late): a label of the figures
    doc["lockstep_pipeline"] = getattr(environment, "lockstep_pipeline", None)
    from drone_ml_main.atomic_io import atomic_write_json

    target = Path(out) if out is not None else default_out(env_name)
    atomic_write_json(target, doc)
    if figures_dir is not None:
        doc["figures"] = [str(p) for p in draw_figures(doc, figures_dir, training_log_dir, agents_dir)]
        atomic_write_json(target, doc)
    return doc


def evaluate_trained_agent(model_path: PathLike, name: str, env: str = "ros", episodes: int = 100,
                           seed: int = DEFAULT_SEED) -> Dict[str, Any]:
    """Evaluate one freshly trained agent zip (start_RL_learning.py); writes runs/rl_eval_<env>_<name>.json."""
    model_path = Path(model_path)
    model = load_agent(name, path=model_path)
    environment = make_env(env)
    results = evaluate(environment, {name: AgentPolicy(model, name)}, episodes, seed=seed)
    doc = report(env, results, seed)
    from drone_ml_main.atomic_io import atomic_write_json

    atomic_write_json(RUNS_DIR / f"rl_eval_{env}_{name}.json", doc)
    print(format_table(doc))
    return doc


def parser() -> argparse.ArgumentParser:
    """The command line of :func:`main` (agri_uav/rl_ros.py reads it too, to cut a run into shards)."""
    p = argparse.ArgumentParser(prog="python -m drone_ml_main.rl.evaluate", description=__doc__.split("\n")[0])
    p.add_argument("--env", choices=("fast", "ros"), default="fast")
    p.add_argument("--episodes", type=int, default=None, help="episodes per policy (fast: 100, ros: 20)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED,
                   help="seed of the first episode (default %(default)s: the evaluation seeds, disjoint from training)")
    p.add_argument("--policies", default=",".join(POLICY_NAMES),
                   help=f"comma-separated policy names (default %(default)s; any of {', '.join(KNOWN_POLICIES)})")
    p.add_argument("--scenario", default="scattered", choices=("scattered", "vineyard_row"))
    p.add_argument("--out", default=None, help="JSON to write (default runs/rl_eval_<env>.json)")
    p.add_argument("--figures", default=str(DEFAULT_FIGURES_DIR), help="figure folder ('' for none)")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv: Optional[Iterable[str]] = None) -> int:
    """``python -m drone_ml_main.rl.evaluate --env fast|ros [--episodes N] [--seed S] [--policies a,b]``."""
    args = parser().parse_args(list(argv) if argv is not None else None)
    if args.env == "ros":
        import rospy

        if not rospy.core.is_initialized():
            rospy.init_node("rl_eval", anonymous=True)
    names = [n.strip() for n in args.policies.split(",") if n.strip()]
    try:
        doc = run_evaluation(args.env, args.episodes, args.seed, names, args.out, args.figures or None,
                             args.scenario, progress=not args.no_progress)
    except (ValueError, FileNotFoundError) as exc:  # bad policies, episodes or agent file: a message, no traceback
        print(f"rl.evaluate: {exc}", file=sys.stderr)
        return 2
    print(format_table(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
