#!/usr/bin/env python3
"""`make demo`: start the simulator headless with its own master, fly takeoff / hover / land, print a summary."""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import List, Optional

from drone_ml_main.launcher import RosLaunch, wait_for_master_topic


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="runs/demo", help="folder for summary.json and logs")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rtf", type=float, default=0.0, help="0 = as fast as possible")
    args = parser.parse_args(argv)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").unlink(missing_ok=True)
    started = time.monotonic()
    launch_args = ["uav_sim_bridge", "mavros_posix_sitl_CUSTOM.launch", f"rtf:={args.rtf}", f"seed:={args.seed}",
                   "cameras:=false"]
    with RosLaunch(launch_args, log_path=out / "sim.log") as launch:
        if not wait_for_master_topic(launch.env, "/mavros/state", 90.0):
            print(f"demo: the simulator did not come up; see {out / 'sim.log'}", file=sys.stderr)
            return 1
        flight = subprocess.run(["rosrun", "drone_ml_main", "demo_flight.py", f"_out:={out}"], env=launch.env,
                                stdout=open(out / "flight.log", "w"), stderr=subprocess.STDOUT, timeout=900)
    wall = time.monotonic() - started
    summary_path = out / "summary.json"
    if not summary_path.exists():
        print(f"demo: the flight wrote no summary (exit {flight.returncode}); see {out / 'flight.log'}",
              file=sys.stderr)
        return 1
    summary = json.loads(summary_path.read_text())
    print(f"\nDemo flight (seed {args.seed}, headless, {wall:.0f} s wall):")
    print(f"  {'step':34s} {'ok':4s} {'t_sim':>7s}  {'mode':13s} {'armed':6s} position (m)")
    for s in summary["steps"]:
        x, y, z = s["position"]
        print(f"  {s['step']:34s} {'yes' if s['ok'] else 'NO':4s} {s['t_sim']:7.2f}  {s['mode']:13s} "
              f"{str(s['armed']):6s} ({x:6.2f}, {y:6.2f}, {z:5.2f})")
    print(f"  hover error {summary['hover_error_m']:.3f} m; success: {summary['success']}; files in {out}")
    return 0 if summary["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
