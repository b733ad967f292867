#!/usr/bin/env python3
"""`make mission`: one headless mission (simulator + control node + policy + rosbag), then its summary.

    make mission SCENARIO=vineyard_row|scattered POLICY=nearest SEED=N SIGMA=s OUT=dir [GPS_NOISE=m]

Arguments are checked before anything starts. Writes OUT/summary.json and OUT/mission.bag (and OUT/plots when
drone_ml_main.results.plots is available), and prints the summary as a short table.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import List, Optional

from drone_ml_main import protocol
from drone_ml_main.launcher import RosLaunch, wait_for_master_topic


SCENARIOS = ("vineyard_row", "scattered")
POLICIES = ("nearest", "optimal", "rl", "dqn_thesis", "waypoint")


def parse(argv: Optional[List[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="vineyard_row")
    parser.add_argument("--policy", default="nearest")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sigma", type=float, default=0.0, help="m, position noise (thesis 6.2.1)")
    parser.add_argument("--gps-noise", type=float, default=0.0, help="m, GPS noise the FCU believes")
    parser.add_argument("--out", default="runs/mission")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument("--rviz", action="store_true", help="rviz on a virtual display, screenshots in OUT/rviz")
    parser.add_argument("--timeout", type=float, default=1500.0, help="s wall for the whole mission")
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
    if errors:
        parser.exit(2, "mission: " + "\n mission: ".join(errors) + "\n")
    return args


def run_mission(args: argparse.Namespace) -> Optional[dict]:
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("summary.json", "mission.bag"):
        (out / stale).unlink(missing_ok=True)
    launch_file = "waypoint_mission.launch" if args.policy == "waypoint" else "mission.launch"
    launch_args = ["drone_ml_main", launch_file, f"scenario:={args.scenario}", f"seed:={args.seed}",
                   f"sigma:={args.sigma}", f"gps_noise:={args.gps_noise}", f"out:={out}"]
    if args.policy != "waypoint":
        launch_args.append(f"policy:={args.policy}")
    started = time.monotonic()
    with RosLaunch(launch_args, log_path=out / "launch.log") as launch:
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
            print(f"mission: no result within {args.timeout:.0f} s; see {out / 'launch.log'}", file=sys.stderr)
        finally:
            if capture is not None:
                capture.stop()
                best = capture.best_shot()
                if best is not None:
                    print(f"mission: rviz screenshot with the camera and the mask: {best}")
    wall = time.monotonic() - started
    if not (out / "summary.json").exists():
        print(f"mission: no summary written; see {out / 'launch.log'}", file=sys.stderr)
        return None
    summary = json.loads((out / "summary.json").read_text())
    summary["wall_time_total_s"] = round(wall, 1)
    return summary


def print_summary(s: dict, out: str) -> None:
    loc = s["localization_error_m"]
    print(f"\nMission {s['scenario']} seed {s['seed']} policy {s['policy']} sigma {s['noise_sigma']} m:")
    print(f"  success {s['success']}  reached {s['targets_reached']}/5  revisits {s['revisits']}  "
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
    if not args.no_plots:
        try:
            from drone_ml_main.results import plots
        except ImportError:
            plots = None
        if plots is not None:
            plots.main([str(Path(args.out) / "mission.bag"), "--out", str(Path(args.out) / "plots")])
    print_summary(summary, str(Path(args.out).resolve()))
    return 0 if summary["success"] else 3


if __name__ == "__main__":
    sys.exit(main())
