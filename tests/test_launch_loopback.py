"""Every launch file keeps its nodes on loopback unless the shell says otherwise (README, "Running on a network"):
an <env ROS_IP> of $(optenv ROS_IP 127.0.0.1) at its top level. (The master roslaunch starts takes the shell's
environment: export ROS_IP for it, as the README says.)"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from tool_loader import ROOT


LAUNCH_FILES = sorted(p for p in [*ROOT.glob("launch/*.launch"), *ROOT.glob("catkin_ws/src/*/launch/*.launch")])


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_each_launch_file_pins_its_nodes_to_loopback_by_default(path) -> None:
    root = ET.parse(path).getroot()
    envs = {e.get("name"): e.get("value") for e in root.findall("env")}
    assert envs.get("ROS_IP") == "$(optenv ROS_IP 127.0.0.1)", (path, envs)


def test_the_launch_files_are_found() -> None:
    assert len(LAUNCH_FILES) >= 8, LAUNCH_FILES
