"""Where a launched mission's parameters live: the catalogue (config/Iris_param.yaml) and the mission-wide values
under the mission's namespace (protocol.MISSION_NS), none at the root nor at the root of a launch's ``ns``.

The launch files are read with roslaunch's own XML loader, as ``roslaunch`` would before it starts anything: no
master, no node."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Set, Tuple

import pytest
import roslaunch.config

from drone_ml_main import params, protocol, thesis_mode


PACKAGE = Path(__file__).resolve().parents[1]
# the mission-wide values the launch files set beside the catalogue (the noise pair is also a catalogue key)
MISSION_WIDE = ("thesis_mode", "switches", "position_noise_sigma", "noise_seed")
# what roslaunch and the simulator put at the root of a launch on purpose: not thesis parameters
ROOT_ALLOWED = {"robot_description", "use_sim_time", "rosdistro", "rosversion", "run_id"}
# (file, launch arguments, the namespace its nodes run in)
LAUNCHES: List[Tuple[str, Tuple[str, ...], str]] = [
    ("launch/mission.launch", (), "/"),
    ("launch/mission.launch", ("ns:=m1",), "/m1/"),
    ("launch/mission.launch", ("ns:=fleet/m2", "switches:={row_max_gaps: 0}", "thesis_mode:=true"), "/fleet/m2/"),
    ("launch/rl_ros_env.launch", (), "/"),
    ("launch/waypoint_mission.launch", (), "/"),
    ("test/key_controls.test", (), "/"),
    ("test/plottable_topics.test", (), "/"),
]


def thesis_names() -> Set[str]:
    """Every name a mission's nodes read from the parameter server through drone_ml_main.params."""
    return set(params.load_params()) | set(MISSION_WIDE)


def launched_params(relative: str, args: Tuple[str, ...]) -> Dict[str, object]:
    """Full name -> value of every parameter ``relative`` (a file of this package) sets with ``args``.

    :param relative: the launch file, relative to the package folder.
    :param args: NAME:=VALUE launch arguments.
    """
    config = roslaunch.config.load_config_default([(str(PACKAGE / relative), list(args))], None, verbose=False)
    return {name: p.value for name, p in config.params.items()}


def first_segment(name: str, ns: str) -> str:
    """The first name under ``ns`` of full parameter name ``name`` ("" when ``name`` is not under ``ns``)."""
    return name[len(ns):].split("/", 1)[0] if name.startswith(ns) else ""


@pytest.mark.parametrize("relative, args, ns", LAUNCHES, ids=lambda v: v if isinstance(v, str) else " ".join(v))
def test_no_thesis_parameter_sits_at_the_root_of_a_launched_mission(relative: str, args: Tuple[str, ...],
                                                                    ns: str) -> None:
    launched = launched_params(relative, args)
    at_root = {name for name in launched if name.count("/") == 1}
    assert at_root <= {"/" + n for n in ROOT_ALLOWED}, sorted(at_root)
    beside_nodes = {first_segment(name, ns) for name in launched} & thesis_names()
    assert not beside_nodes, f"{relative} {args}: {sorted(beside_nodes)} directly under {ns}, not {ns}mission/"
    mission = f"{ns}{protocol.MISSION_NS}/"
    under_mission = {first_segment(name, mission) for name in launched} - {""}
    assert set(params.load_params()) <= under_mission, sorted(set(params.load_params()) - under_mission)
    assert under_mission <= thesis_names(), sorted(under_mission - thesis_names())  # nothing else moved there


def test_the_mission_wide_values_reach_the_missions_namespace() -> None:
    launched = launched_params("launch/mission.launch", ("ns:=m1", "sigma:=0.5", "seed:=10007",
                                                         "thesis_mode:=true", "switches:={row_max_gaps: 0}"))
    assert launched["/m1/mission/position_noise_sigma"] == 0.5 and launched["/m1/mission/noise_seed"] == 10007
    assert launched["/m1/mission/thesis_mode"] is True
    assert launched["/m1/mission/switches/row_max_gaps"] == 0  # roslaunch stores a dict as one name per key
    assert launched["/m1/mission/cct"] == params.get_param("cct")
    assert not any(name.startswith(("/mission/", "/m1/thesis_mode", "/m1/switches")) for name in launched)
    assert set(MISSION_WIDE) - {"position_noise_sigma", "noise_seed"} == {thesis_mode.THESIS_MODE_PARAM,
                                                                            thesis_mode.SWITCHES_PARAM}


def test_a_launch_file_loading_the_catalogue_at_the_root_is_caught(tmp_path: Path) -> None:
    """The check above fails on the old layout: the catalogue loaded beside the nodes."""
    old = tmp_path / "old.launch"
    old.write_text('<launch><rosparam command="load" file="$(find drone_ml_main)/config/Iris_param.yaml"/>'
                   '<param name="thesis_mode" value="false"/></launch>')
    config = roslaunch.config.load_config_default([(str(old), [])], None, verbose=False)
    assert {first_segment(name, "/") for name in config.params} & thesis_names() >= {"cct", "thesis_mode"}
