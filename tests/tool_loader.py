"""The workspace tests' one way to load a tools/*.py or benchmark/*.py script as a module (they are scripts, not a
package), and to read what a launch file would set."""
from __future__ import annotations

import importlib.util
import subprocess
from pathlib import Path
from types import ModuleType


ROOT = Path(__file__).resolve().parents[1]


def load_tool(name: str, folder: str = "tools") -> ModuleType:
    """<folder>/<name>.py of the workspace (tools/ or benchmark/), freshly executed as a module called ``name``."""
    spec = importlib.util.spec_from_file_location(name, ROOT / folder / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def launch_params(launch_file: Path, *args: str) -> str:
    """``roslaunch --dump-params`` of ``launch_file`` with launch arguments ``args`` (NAME:=VALUE): every parameter
    it would set, one ``/name: value`` line each, nothing started."""
    return subprocess.run(["roslaunch", "--dump-params", str(launch_file), *args], capture_output=True, text=True,
                          timeout=60, check=True).stdout
