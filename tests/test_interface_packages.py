"""Our interface packages step aside when the real ones are found (tools/interface_packages.py, run by setup).

Each case builds a throw-away workspace with copies of our three packages and checks what catkin itself would
see: catkin_pkg's package crawl (what `catkin build` uses) fails on two packages of one name, and must find exactly
one, the other copy, once ours stepped aside.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from catkin_pkg.packages import find_packages

ROOT = Path(__file__).resolve().parents[1]
TOOL = [sys.executable, "-m", "agri_uav.interface_packages"]  # what make setup runs (with Debian's Python)
OURS = ("mavros_msgs", "gazebo_msgs", "geographic_msgs")


@pytest.fixture()
def workspace(tmp_path: Path) -> Path:
    ws = tmp_path / "ws"
    for name in OURS:
        shutil.copytree(ROOT / "catkin_ws" / "src" / name, ws / "src" / name,
                        ignore=shutil.ignore_patterns("CATKIN_IGNORE"))
    return ws


def run_tool(ws: Path, **env_over: str) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_PACKAGE_PATH", "CMAKE_PREFIX_PATH",
                                                           "AGRI_UAV_INTERFACES")}
    env.update(env_over)
    out = subprocess.run([*TOOL, "--workspace", str(ws)], capture_output=True, text=True,
                         env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout


def crawl(ws: Path) -> dict:
    """{package name: path} as catkin sees the workspace (raises on duplicate names)."""
    return {pkg.name: path for path, pkg in find_packages(str(ws / "src")).items()}


def test_a_mavros_checkout_in_the_workspace_replaces_our_mavros_msgs(workspace: Path) -> None:
    other = workspace / "src" / "mavros" / "mavros_msgs"
    shutil.copytree(workspace / "src" / "mavros_msgs", other)
    with pytest.raises(RuntimeError, match="[Mm]ultiple packages"):
        crawl(workspace)  # what catkin build would stop on without the tool
    out = run_tool(workspace)
    assert "mavros_msgs: using the other copy" in out, out
    assert (workspace / "src" / "mavros_msgs" / "CATKIN_IGNORE").is_file()
    pkgs = crawl(workspace)
    assert pkgs["mavros_msgs"] == "mavros/mavros_msgs", pkgs
    assert pkgs["gazebo_msgs"] == "gazebo_msgs" and pkgs["geographic_msgs"] == "geographic_msgs", pkgs

    shutil.rmtree(other.parent)  # the checkout goes away: ours comes back
    out = run_tool(workspace)
    assert "mavros_msgs: building ours" in out, out
    assert not (workspace / "src" / "mavros_msgs" / "CATKIN_IGNORE").exists()
    assert crawl(workspace)["mavros_msgs"] == "mavros_msgs"


def test_an_installed_copy_on_the_ros_package_path_replaces_ours(workspace: Path, tmp_path: Path) -> None:
    share = tmp_path / "opt" / "ros" / "noetic" / "share"
    shutil.copytree(workspace / "src" / "geographic_msgs", share / "geographic_msgs")
    out = run_tool(workspace, ROS_PACKAGE_PATH=str(share))
    assert "geographic_msgs: using the other copy" in out and str(share / "geographic_msgs") in out, out
    assert set(crawl(workspace)) == {"mavros_msgs", "gazebo_msgs"}
    assert "mavros_msgs: building ours" in out


def test_overrides_and_a_users_own_catkin_ignore(workspace: Path) -> None:
    out = run_tool(workspace, AGRI_UAV_INTERFACES="system")
    assert crawl(workspace) == {}, out
    out = run_tool(workspace, AGRI_UAV_INTERFACES="ours")
    assert set(crawl(workspace)) == set(OURS), out
    user_file = workspace / "src" / "gazebo_msgs" / "CATKIN_IGNORE"
    user_file.write_text("mine\n")
    run_tool(workspace)
    assert user_file.read_text() == "mine\n", "a CATKIN_IGNORE the tool did not write must be left alone"
    env = dict(os.environ, AGRI_UAV_INTERFACES="bogus")
    bad = subprocess.run([*TOOL, "--workspace", str(workspace)], capture_output=True, text=True,
                         env=env, timeout=60)
    assert bad.returncode == 2 and "AGRI_UAV_INTERFACES must be one of" in bad.stderr
