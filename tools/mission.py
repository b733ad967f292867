#!/usr/bin/env python3
"""`make mission`: one headless mission (simulator + control node + policy + rosbag), then its summary.

    make mission SCENARIO=vineyard_row|scattered POLICY=nearest SEED=N SIGMA=s OUT=dir [GPS_NOISE=m] [APPEARANCE=p]

A mission always ends with OUT/summary.json: when a node dies, the simulator stalls or the wall-clock timeout
passes before the policy node wrote it, the summary is made from its last progress (OUT/progress.json: the targets
reached so far) with success false and done_reason ``node_died:<node>`` or ``timeout``. The exit code is 0 only
for a successful mission (3 otherwise, 2 for bad arguments).

Arguments are checked before anything starts. SEED is a world seed: 10000 and up are the evaluation worlds, which
no data set has used (uav_common.seeds); a seed of a segmentation scene the shipped U-Net was trained or validated
on is refused (its figures would not be results), and one below 10000 runs as a development seed. Writes
OUT/summary.json and OUT/mission.bag (and OUT/plots when drone_ml_main.results.plots is available), and prints the
summary as a short table.
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import List, Optional

from drone_ml_main import protocol
from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.launcher import RosLaunch, wait_for_master_topic
from uav_common import seeds
from uav_sim_bridge.world.appearance import APPEARANCES


SCENARIOS = ("vineyard_row", "scattered")
POLICIES = ("nearest", "optimal", "rl", "dqn_thesis", "waypoint")


def parse(argv: Optional[List[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="vineyard_row")
    parser.add_argument("--policy", default="nearest")
    parser.add_argument("--seed", type=int, default=seeds.EVALUATION.start,
                        help="world seed (default %(default)s: the first evaluation world)")
    parser.add_argument("--appearance", default="default", help=f"one of: {', '.join(APPEARANCES)}")
    parser.add_argument("--sigma", type=float, default=0.0, help="m, position noise (thesis 6.2.1)")
    parser.add_argument("--gps-noise", type=float, default=0.0, help="m, GPS noise the FCU believes")
    parser.add_argument("--out", default="runs/mission")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument("--rviz", action="store_true", help="rviz on a virtual display, screenshots in OUT/rviz")
    parser.add_argument("--timeout", type=float, default=1500.0, help="s wall for the whole mission")
    parser.add_argument("--thesis-mode", action="store_true",
                        help="the thesis's algorithms exactly (every switch of drone_ml_main.thesis_mode off)")
    parser.add_argument("--switches", default="",
                        help="single switches on top, name=value,... e.g. row_max_gaps=0,far_yaw=pid_state")
    parser.add_argument("--isolated", action="store_true",
                        help="for missions run side by side: ROS_HOME under OUT, no MAVLink links (no shared ports)")
    args = parser.parse_args(argv)
    errors = []
    if args.scenario not in SCENARIOS:
        errors.append(f"unknown SCENARIO '{args.scenario}' (use one of: {', '.join(SCENARIOS)})")
    if args.policy not in POLICIES:
        errors.append(f"unknown POLICY '{args.policy}' (use one of: {', '.join(POLICIES)})")
    if args.sigma < 0:
        errors.append(f"SIGMA must be >= 0 m, got {args.sigma}")
    if args.gps_noise < 0:
        errors.append(f"GPS_NOISE must be >= 0 m, got {args.gps_noise}")
    if args.seed < 0:
        errors.append(f"SEED must be >= 0, got {args.seed}")
    elif args.seed in seeds.SEGMENTATION:
        errors.append(f"SEED {args.seed} is a segmentation data-set scene (the U-Net may have been trained on it); "
                      f"use an evaluation seed, {seeds.EVALUATION.start} and up")
    try:
        args.switch_values = parse_switches(args.switches)
    except ValueError as exc:
        errors.append(f"SWITCHES: {exc}")
    if args.appearance not in APPEARANCES:
        errors.append(f"unknown APPEARANCE '{args.appearance}' (use one of: {', '.join(APPEARANCES)})")
    if errors:
        parser.exit(2, "mission: " + "\n mission: ".join(errors) + "\n")
    return args


def parse_switches(text: str) -> dict:
    """``name=value,...`` into the switches dict (values typed as the switch's default; ValueError when wrong)."""
    from drone_ml_main import thesis_mode

    values = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        name, sep, raw = item.partition("=")
        if not sep or name not in thesis_mode.BY_NAME:
            raise ValueError(f"{item!r}: expected name=value with a name of {', '.join(thesis_mode.BY_NAME)}")
        values[name] = thesis_mode.parse_value(name, raw)
    thesis_mode.effective(False, values)  # checks the types once more
    return values


def run_mission(args: argparse.Namespace) -> Optional[dict]:
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    timed_out = False
    for stale in ("summary.json", "mission.bag", "progress.json"):
        (out / stale).unlink(missing_ok=True)
    launch_file = "waypoint_mission.launch" if args.policy == "waypoint" else "mission.launch"
    launch_args = ["drone_ml_main", launch_file, f"scenario:={args.scenario}", f"seed:={args.seed}",
                   f"sigma:={args.sigma}", f"gps_noise:={args.gps_noise}", f"out:={out}",
                   f"appearance:={args.appearance}"]
    if args.policy != "waypoint":
        launch_args += [f"policy:={args.policy}", f"thesis_mode:={str(args.thesis_mode).lower()}",
                        f"switches:={json.dumps(args.switch_values)}"]
    if args.isolated:
        launch_args.append("mavlink:=false")
    started = time.monotonic()
    launch = RosLaunch(launch_args, log_path=out / "launch.log")
    if args.isolated:  # each run its own ROS_HOME (logs, roslaunch's run id files); the master port is its own anyway
        launch.env.update(ROS_HOME=str(out / "ros_home"), ROS_LOG_DIR=str(out / "ros_home" / "log"))
    with launch:
        (out / "ros_master_uri").write_text(launch.env["ROS_MASTER_URI"] + "\n")  # for `make rviz MASTER=...`
        capture = None
        try:
            if args.rviz and args.policy != "waypoint" and wait_for_master_topic(
                    launch.env, protocol.DEBUG_TOPIC, 120.0):
                from drone_ml_main.results.rviz_capture import RvizCapture

                try:
                    capture = RvizCapture(out / "rviz", launch.env).start()  # its own Xvfb without DISPLAY
                    capture.start_periodic(interval=4.0, max_shots=30)
                except (RuntimeError, FileNotFoundError) as exc:
                    print(f"mission: no rviz screenshots ({exc})", file=sys.stderr)
                    capture = None
            launch.process.wait(timeout=args.timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            print(f"mission: no result within {args.timeout:.0f} s; see {out / 'launch.log'}", file=sys.stderr)
        finally:
            if capture is not None:
                capture.stop()
                best = capture.best_shot()
                if best is not None:
                    print(f"mission: rviz screenshot with the camera and the mask: {best}")
    wall = time.monotonic() - started
    if not (out / "summary.json").exists():
        fault = fault_reason(out / "launch.log", timed_out)
        print(f"mission: the mission ended without its summary ({fault}); see {out / 'launch.log'}", file=sys.stderr)
        write_fault_summary(out, args, fault)
    summary = json.loads((out / "summary.json").read_text())
    summary["wall_time_total_s"] = round(wall, 1)
    return summary


_DIED = re.compile(r"REQUIRED process \[([A-Za-z0-9_]+)-\d+\] has died")


def fault_reason(launch_log: Path, timed_out: bool) -> str:
    """Why a mission ended without its summary: the required node roslaunch saw die, else timeout / unknown."""
    text = launch_log.read_text(errors="replace") if launch_log.exists() else ""
    died = _DIED.search(text)
    if died:
        return f"node_died:{died.group(1)}"
    return "timeout" if timed_out else "ended_without_summary"


def write_fault_summary(out: Path, args: argparse.Namespace, reason: str) -> None:
    """OUT/summary.json after a fault: the policy node's last progress (targets reached so far) or the bare run,
    success false, ``done_reason`` the fault; written atomically."""
    progress = out / "progress.json"
    summary = json.loads(progress.read_text()) if progress.exists() else {
        "scenario": args.scenario, "policy": args.policy, "seed": args.seed, "appearance": args.appearance,
        "noise_sigma": args.sigma, "gps_noise_sigma": args.gps_noise, "targets_reached": 0, "per_target": [],
        "mission_time_s": None, "localization_error_m": {"mean": None, "max": None}, "real_time_factor": None,
        "revisits": 0, "fallbacks": {}}
    summary.update(success=False, done_reason=reason)
    atomic_write_json(out / "summary.json", summary, indent=1)


def run_isolated(argv: List[str]) -> Optional[dict]:
    """One mission for a run pool (tools/run_pool.py): its own ROS_HOME, no MAVLink ports; its summary."""
    args = parse(list(argv) + ["--isolated"])
    summary = run_mission(args)
    local = Path(args.out) / "summary.json"
    if summary is not None and not local.exists():  # ran on another machine: keep a copy here
        atomic_write_json(local, summary, indent=1)
    return summary


def print_summary(s: dict, out: str) -> None:
    loc = s["localization_error_m"]
    print(f"\nMission {s['scenario']} seed {s['seed']} policy {s['policy']} sigma {s['noise_sigma']} m:")
    print(f"  success {s['success']} ({s.get('done_reason')})  reached {s['targets_reached']}/5  "
          f"revisits {s['revisits']}  "
          f"mission time {s['mission_time_s']} s  localization error mean {loc['mean']} m max {loc['max']} m  "
          f"rtf {s['real_time_factor']}")
    print(f"  {'target':6s} {'true (x, y)':>16s} {'estimated':>16s} {'reached at':>10s} {'reach err':>9s}")
    for i, t in enumerate(s["per_target"]):
        tx, ty = t["true_xy"]
        ex, ey = t["estimated_xy"]
        at = "-" if t["reached_at_s"] is None else f"{t['reached_at_s']:.1f} s"
        err = "-" if t["reach_error_m"] is None else f"{t['reach_error_m']:.3f} m"
        print(f"  {i:<6d} ({tx:6.2f}, {ty:6.2f}) ({ex:6.2f}, {ey:6.2f}) {at:>10s} {err:>9s}")
    print(f"  files in {out}")


def main(argv: Optional[List[str]] = None) -> int:
    args = parse(argv)
    summary = run_mission(args)
    if summary is None:
        return 1
    bag = Path(args.out) / "mission.bag"
    if not args.no_plots and bag.exists():
        try:
            from drone_ml_main.results import plots

            plots.main([str(bag), "--out", str(Path(args.out) / "plots")])
        except Exception as exc:  # a fault's bag may lack what a figure needs: the summary still stands
            print(f"mission: no plots ({type(exc).__name__}: {exc})", file=sys.stderr)
    print_summary(summary, str(Path(args.out).resolve()))
    return 0 if summary["success"] else 3


if __name__ == "__main__":
    sys.exit(main())
