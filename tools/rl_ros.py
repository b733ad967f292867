#!/usr/bin/env python3
"""Run a drone_ml_main RL module against the ROS environment: starts rl_ros_env.launch with its own master,
then `python -m drone_ml_main.<module> ARGS` in that master's environment, and stops everything after.

    tools/rl_ros.py rl.evaluate --env ros --episodes 20
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from drone_ml_main import protocol
from drone_ml_main.launcher import RosLaunch, wait_for_master_topic


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    module, args = sys.argv[1], sys.argv[2:]
    log = Path("runs/rl_ros/launch.log")
    with RosLaunch(["drone_ml_main", "rl_ros_env.launch"], log_path=log) as launch:
        if not wait_for_master_topic(launch.env, protocol.DEBUG_TOPIC, 180.0):
            print(f"rl_ros: the control node did not come up; see {log}", file=sys.stderr)
            return 1
        return subprocess.run([sys.executable, "-m", f"drone_ml_main.{module}", *args], env=launch.env).returncode


if __name__ == "__main__":
    sys.exit(main())
