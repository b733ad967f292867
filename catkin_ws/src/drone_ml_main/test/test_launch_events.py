"""launch_events: roslaunch's ProcessListener records which process died (exit code, required) as JSON lines,
which make mission reads instead of roslaunch's console text. A real roslaunch run is in tests/test_faults.py."""
from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from drone_ml_main import launch_events


@pytest.mark.parametrize("process, node", [("actuate_RL_choice-3", "actuate_RL_choice"), ("uav1_mavros-12",
                                                                                          "uav1_mavros"),
                                           ("rosout", "rosout"), ("odd-name", "odd-name")])
def test_node_of_strips_roslaunchs_counter(process: str, node: str) -> None:
    assert launch_events.node_of(process) == node


def test_the_recorder_writes_each_death_with_whether_it_was_required(tmp_path: Path) -> None:
    path = tmp_path / "events.jsonl"
    recorder = launch_events.ExitRecorder(path)
    procs = {"mission_markers-5": SimpleNamespace(required=False), "uav_sim_bridge-2": SimpleNamespace(required=True)}
    recorder.parent = SimpleNamespace(pm=SimpleNamespace(get_process=procs.get))
    recorder.process_died("mission_markers-5", 0)
    recorder.process_died("uav_sim_bridge-2", -9)
    exits = launch_events.read_exits(path)
    assert [(e["node"], e["exit_code"], e["required"]) for e in exits] == [("mission_markers", 0, False),
                                                                           ("uav_sim_bridge", -9, True)], exits
    assert launch_events.first_required_death(path)["node"] == "uav_sim_bridge"


def test_a_cut_line_and_a_missing_file_are_no_death(tmp_path: Path) -> None:
    assert launch_events.read_exits(tmp_path / "none.jsonl") == []
    assert launch_events.first_required_death(tmp_path / "none.jsonl") is None
    path = tmp_path / "events.jsonl"
    path.write_text(json.dumps({"node": "rosout", "required": False, "exit_code": 1}) + "\n{\"node\": \"uav_si")
    assert [e["node"] for e in launch_events.read_exits(path)] == ["rosout"]
    assert launch_events.first_required_death(path) is None


def test_the_recorder_is_handed_to_every_roslaunch_parent(tmp_path: Path, monkeypatch) -> None:
    from roslaunch import parent as roslaunch_parent

    seen = {}

    def fake_init(self, *args, **kwargs):
        seen["listeners"] = kwargs.get("process_listeners")

    monkeypatch.setattr(roslaunch_parent.ROSLaunchParent, "__init__", fake_init)
    recorder = launch_events.ExitRecorder(tmp_path / "e.jsonl")
    launch_events._install(recorder)
    made = roslaunch_parent.ROSLaunchParent("run", [], process_listeners=None)
    assert seen["listeners"] == [recorder] and recorder.parent is made
