"""Every argument a launch file declares says what it does: ``roslaunch --ros-args FILE`` lists them with their
``doc``, and that list is how a user finds a mission's or the simulator's knobs.

An ``<arg>`` inside an ``<include>`` is exempt: it declares nothing, it passes a value to the included file's
argument of that name, whose own ``doc`` is checked here (roslaunch does not show an include's arguments)."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, List, Tuple

import pytest


ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILES: List[Path] = sorted(p for pattern in ("catkin_ws/src/*/launch/*.launch", "launch/*.launch",
                                                   "tests/data/*.launch") for p in ROOT.glob(pattern))


def declared_args(path: Path) -> List[Tuple[str, Dict[str, str]]]:
    """(name, attributes) of each ``<arg>`` ``path`` declares: every one not inside an ``<include>``.

    :param path: a roslaunch XML file.
    """
    root = ET.parse(path).getroot()
    parents = {child: parent for parent in root.iter() for child in parent}
    return [(arg.get("name", ""), dict(arg.attrib)) for arg in root.iter("arg")
            if parents.get(arg) is None or parents[arg].tag != "include"]


def test_the_launch_files_are_found():
    """Every launch file of every package (catkin_ws/src/*/launch), the workspace's and the tests' is checked."""
    names = {p.relative_to(ROOT).as_posix() for p in LAUNCH_FILES}
    packaged = {f"catkin_ws/src/{name}.launch" for name in (
        "drone_ml_main/launch/mission", "drone_ml_main/launch/rl_ros_env", "drone_ml_main/launch/waypoint_mission",
        "uav_sim_bridge/launch/mavros_posix_sitl_CUSTOM", "uav_sim_bridge/launch/multi_uav",
        "uav_sim_bridge/launch/lockstep_pilot", "uav_sim_bridge/launch/rviz")}
    assert packaged | {"launch/simulation.launch", "tests/data/loopback_recorder.launch"} <= names, names
    every_package_launch = {p.relative_to(ROOT).as_posix() for p in ROOT.glob("catkin_ws/src/*/launch/*")
                            if p.is_file()}
    assert every_package_launch <= names, sorted(every_package_launch - names)  # e.g. a .xml launch file


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_declared_argument_has_a_doc(path: Path):
    args = declared_args(path)
    assert args, f"{path} declares no argument"
    undocumented = [name for name, attrs in args if not attrs.get("doc", "").strip()]
    assert not undocumented, f"{path.relative_to(ROOT)}: <arg> without doc=: {', '.join(undocumented)}"


def test_an_argument_without_doc_is_found(tmp_path: Path):
    """The check sees a declared argument without doc, and passes one inside an include."""
    path = tmp_path / "x.launch"
    path.write_text('<launch><arg name="a" default="1" doc="the a"/><arg name="b" value="2"/>'
                    '<include file="y.launch"><arg name="c" value="$(arg a)"/></include></launch>')
    assert [(name, bool(attrs.get("doc"))) for name, attrs in declared_args(path)] == [("a", True), ("b", False)]
