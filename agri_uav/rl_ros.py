#!/usr/bin/env python3
"""Run a drone_ml_main RL module against the ROS environment: starts rl_ros_env.launch with its own master,
then `python -m drone_ml_main.<module> ARGS` in that master's environment, and stops everything after.

    agri-uav rl eval --env ros --episodes 20
    agri-uav rl eval --env ros --episodes 100 --workers 2     (`make eval-rl ENV=ros WORKERS=2`)
    agri-uav rl train --env ros --agent dqn_thesis --workers 2     (`make train-rl AGENT=... ENV=ros WORKERS=2`)

With rl.evaluate, ``--workers N`` plays the episodes on N simulators side by side (agri_uav/run_pool.py: local
threads, or Ray tasks with ``--ray-address``; N defaults to the number of CPUs): each simulator gets a contiguous
share of the seeds
(rl.evaluate.shard_episodes), its own master, ROS_HOME and no MAVLink ports, and writes its part under
runs/rl_ros/shard_<first seed>/ (an absolute path: on a Ray cluster every node has the workspace at the same path);
the parts are merged into the one document one simulator would write
(rl.evaluate.merge_reports; ``workers`` and ``shards`` added). An episode starts where the previous one's reset
flight left the UAV, so a share's first episode starts from the take-off instead: results agree with one worker's
statistically, not to the digit, and are reproducible for the same N. A share that fails is reported with its
reason; nothing is merged then, the finished parts stay on disk, and the exit code is 1. Policies and agents are
checked before any simulator starts, and only ``--env ros`` can be sharded.

With rl.train or nodes.start_RL_learning, ``--workers N`` starts N simulators (each its own master, ROS_HOME, no
MAVLink) and trains on all of them at once: the module gets ``--ros-masters`` and runs one RosTargetEnv per
simulator in SubprocVecEnv worker processes (rl.train). Stopped with Ctrl-C, the module gets the time to write its
checkpoint before the simulators stop: ``--resume`` continues the run (``make train-rl ... RESUME=1``).

``--unet NAME|FILE`` (``make eval-rl|train-rl ENV=ros UNET=``) gives every simulator's control node that U-Net
(rl_ros_env.launch ``unet:=``; default: the shipped ``small``). ``--lockstep-pipeline`` (``PIPELINE=1``) runs every
simulator in pipelined lockstep (rl_ros_env.launch ``lockstep_pipeline:=true``: each setpoint one gated frame late,
faster; an evaluation document says ``lockstep_pipeline``).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from drone_ml_main import protocol
from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.launcher import RosLaunch, wait_for_master_topic
from drone_ml_main.names import resolve
from drone_ml_main.rl.policies import make_policy
from agri_uav import run_pool
from agri_uav import mission as mission_tool

LAUNCH = ["drone_ml_main", "rl_ros_env.launch"]
SHARDS_DIR = Path("runs/rl_ros").resolve()  # absolute: roslaunch starts each node in its ROS_HOME
UP_TIMEOUT_S = 180.0
CHILD_STOP_S = 120.0  # s wall a stopped module may take to finish (a checkpoint: the agent and its replay buffer)
TRAINERS = ("rl.train", "nodes.start_RL_learning")  # the modules that train on simulators side by side


def run_module(module: str, args: Sequence[str], log: Path, launch_args: Sequence[str] = (),
               ros_home: Optional[Path] = None) -> int:
    """`python -m drone_ml_main.<module> ARGS` against a fresh rl_ros_env.launch; the module's exit code (1 when
    the control node does not come up)."""
    with RosLaunch(LAUNCH + list(launch_args), log_path=log, ros_home=ros_home) as launch:
        if not wait_for_master_topic(launch.env, resolve(protocol.DEBUG_TOPIC), UP_TIMEOUT_S):
            print(f"rl_ros: the control node did not come up; see {log}", file=sys.stderr)
            return 1
        return run_child([sys.executable, "-m", f"drone_ml_main.{module}", *args], launch.env)


def run_with_simulators(module: str, args: Sequence[str], workers: int, launch_args: Sequence[str] = ()) -> int:
    """`python -m drone_ml_main.<module> ARGS --ros-masters URI,...` with ``workers`` simulators up (rl_ros_env.launch
    with ``launch_args``); its exit code (1 when a control node does not come up)."""
    with contextlib.ExitStack() as stack:
        launches = []
        for i in range(workers):
            folder = SHARDS_DIR / f"train_sim_{i}"
            launch = RosLaunch(LAUNCH + ["mavlink:=false", *launch_args], log_path=folder / "launch.log",
                               ros_home=folder / "ros_home")
            launches.append(stack.enter_context(launch))
        for i, launch in enumerate(launches):
            if not wait_for_master_topic(launch.env, resolve(protocol.DEBUG_TOPIC), UP_TIMEOUT_S):
                print(f"rl_ros: simulator {i}'s control node did not come up; see {launch.log_path}", file=sys.stderr)
                return 1
        masters = ",".join(launch.env["ROS_MASTER_URI"] for launch in launches)
        command = [sys.executable, "-m", f"drone_ml_main.{module}", *args, "--ros-masters", masters]
        return run_child(command, launches[0].env)


def run_child(command: Sequence[str], env: Optional[Dict[str, str]]) -> int:
    """``command``'s exit code. On Ctrl-C (which the module gets too) it is given CHILD_STOP_S to end on its own,
    e.g. rl.train writing its checkpoint, before the simulators stop; then it is killed. A SIGTERM sent to this
    tool alone (a job scheduler, ``kill PID``) reaches the module as the SIGINT of a Ctrl-C, with the same bound:
    a module that ignores SIGINT (started from a shell's background job, which ignores it) is killed, not waited
    for without end."""
    child = subprocess.Popen(list(command), env=env)
    stopping = False

    def on_term(signum: int, frame: Any) -> None:
        nonlocal stopping
        child.send_signal(signal.SIGINT)
        if not stopping:  # the first one starts the bounded wait below, as a Ctrl-C does; later ones only forward
            stopping = True
            raise KeyboardInterrupt

    # only the main thread may set a handler: evaluation shards run this in the run pool's worker threads
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, on_term) if main else None
    try:
        return child.wait()
    except KeyboardInterrupt:
        try:
            return child.wait(timeout=CHILD_STOP_S)
        except subprocess.TimeoutExpired:
            child.kill()
            return child.wait()
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)


def evaluate_shard(first: int, count: int, policies: str, folder: str,
                   launch_args: Sequence[str] = ()) -> Dict[str, Any]:
    """Episodes ``first .. first + count - 1`` on a simulator of their own; the part's evaluation document (with
    ``success``, which the run pool's progress bar counts)."""
    out = Path(folder)
    from drone_ml_main.rl import evaluate

    part = out / evaluate.default_out("ros").name
    args = ["--env", "ros", "--seed", str(first), "--episodes", str(count), "--policies", policies,
            "--out", str(part), "--figures", "", "--no-progress"]
    code = run_module("rl.evaluate", args, out / "launch.log", ["mavlink:=false", *launch_args], out / "ros_home")
    if code != 0:
        raise RuntimeError(f"rl.evaluate exited {code} (see {out / 'launch.log'})")
    return dict(json.loads(part.read_text()), success=True)


def evaluate_sharded(args: Sequence[str], workers: int, ray_address: Optional[str],
                     launch_args: Sequence[str] = ()) -> int:
    """`rl.evaluate ARGS` over ``workers`` simulators (module docstring); its exit code."""
    from drone_ml_main.rl import evaluate

    opts = evaluate.parser().parse_args(list(args))
    if opts.env != "ros":
        raise ValueError(f"only the ROS environment runs on simulators side by side, not --env {opts.env}")
    names = [n.strip() for n in opts.policies.split(",") if n.strip()]
    evaluate.check_policy_names(names)
    for name in names:  # an agent file that does not load fails here, before N simulators start
        make_policy(name)
    episodes = opts.episodes if opts.episodes is not None else evaluate.DEFAULT_EPISODES["ros"]
    shards = evaluate.shard_episodes(opts.seed, episodes, workers)
    folders = [str(SHARDS_DIR / f"shard_{first}") for first, _ in shards]
    runs = [run_pool.Run(f"seeds {first}-{first + n - 1}", evaluate_shard,
                         (first, n, ",".join(names), folder, list(launch_args)), folder)
            for (first, n), folder in zip(shards, folders)]
    parts, engine, wall = run_pool.run_all(runs, workers, ray_address, desc="shards")
    failed = [(run.name, part) for run, part in zip(runs, parts) if "failed_run" in part]
    for name, part in failed:
        print(f"rl_ros: shard {name} failed: {part['failed_run']}", file=sys.stderr)
    if failed:
        print(f"rl_ros: {len(failed)} of {len(runs)} shards failed; nothing merged (parts in {SHARDS_DIR})",
              file=sys.stderr)
        return 1
    doc = evaluate.merge_reports(parts)  # reads the parts' episode results only (their "success" is the pool's)
    doc.update(workers=workers, engine=engine, shards=[list(s) for s in shards], wall_s=round(wall, 1))
    target = Path(opts.out) if opts.out else evaluate.default_out("ros")
    atomic_write_json(target, doc)
    if opts.figures:
        doc["figures"] = [str(p) for p in evaluate.draw_figures(doc, opts.figures)]
        atomic_write_json(target, doc)
    print(evaluate.format_table(doc))
    print(f"{len(runs)} simulators ({engine}), {wall / 60.0:.1f} min wall; {target}")
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    """agri-uav rl train|eval --env ros ARGS [--workers N] [--ray-address A] (module docstring); the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    module, rest = argv[0], argv[1:]
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--ray-address", default=None)
    p.add_argument("--unet", default=None)
    p.add_argument("--lockstep-pipeline", action="store_true")
    pool, args = p.parse_known_args(rest)
    launch_args = [f"unet:={mission_tool.unet_arg(pool.unet)}"] if pool.unet else []
    launch_args += ["lockstep_pipeline:=true"] if pool.lockstep_pipeline else []
    if pool.workers is None and pool.ray_address is None:
        return run_module(module, args, SHARDS_DIR / "launch.log", launch_args)
    if module not in ("rl.evaluate", *TRAINERS) or (module in TRAINERS and pool.ray_address is not None):
        print(f"rl_ros: --workers works with rl.evaluate, {' and '.join(TRAINERS)}, --ray-address with rl.evaluate "
              f"only; not with {module}", file=sys.stderr)
        return 2
    try:
        workers = run_pool.check_workers(pool.workers)
        if module in TRAINERS:
            return run_with_simulators(module, args, workers, launch_args)
        return evaluate_sharded(args, workers, pool.ray_address, launch_args)
    except (run_pool.PoolError, ValueError, FileNotFoundError) as exc:  # bad settings: before anything runs
        print(f"rl_ros: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
