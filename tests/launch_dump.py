"""What a launch file would set, read without starting it (``roslaunch --dump-params``), for the workspace tests."""
from __future__ import annotations

import subprocess
from pathlib import Path


ROOT = Path(__file__).resolve().parents[1]


def launch_params(launch_file: Path, *args: str) -> str:
    """``roslaunch --dump-params`` of ``launch_file`` with launch arguments ``args`` (NAME:=VALUE): every parameter
    it would set, one ``/name: value`` line each, nothing started."""
    return subprocess.run(["roslaunch", "--dump-params", str(launch_file), *args], capture_output=True, text=True,
                          timeout=60, check=True).stdout
