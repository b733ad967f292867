"""The fault matrix of the README ("Faults"): a mission whose node dies or hangs ends within a minute, with a
summary that says why and keeps the targets reached before the fault.

Each case flies a real mission (tools/mission.py) until the first target is reached (OUT/progress.json appears),
then hurts one node by PID: SIGKILL (roslaunch sees a required node die) or SIGSTOP (a hung control node: the
simulator's lockstep gate gives up, the policy node notices that no frame is answered any more).
"""
from __future__ import annotations

import importlib.util
import json
import os
import signal
import threading
import time
import xmlrpc.client
from pathlib import Path
from typing import Dict

import pytest
import rosgraph

from drone_ml_main import thesis_mode


ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("mission_tool", ROOT / "tools" / "mission.py")
mission_tool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mission_tool)

FIRST_REACH_WAIT_S = 240.0  # wall s: start-up, take-off, scan and the first target on a loaded 2-core machine
CLEAN_END_S = 60.0  # wall s from the fault to the summary


def _node_pid(out: Path, node: str) -> int:
    master = rosgraph.Master("/test_faults", master_uri=(out / "ros_master_uri").read_text().strip())
    uri = master.lookupNode(node)
    code, msg, pid = xmlrpc.client.ServerProxy(uri).getPid("/test_faults")
    assert code == 1, msg
    return int(pid)


def _fly_and_hurt(tmp_path: Path, node: str, sig: int, *extra: str) -> Dict:
    out = tmp_path / "mission"
    args = mission_tool.parse(["--scenario", "vineyard_row", "--seed", "10000", "--out", str(out), "--no-plots",
                               "--timeout", "600", *extra])
    result: Dict = {}
    flight = threading.Thread(target=lambda: result.update(summary=mission_tool.run_mission(args)))
    flight.start()
    deadline = time.monotonic() + FIRST_REACH_WAIT_S
    while not (out / "progress.json").exists() and flight.is_alive() and time.monotonic() < deadline:
        time.sleep(0.5)
    assert (out / "progress.json").exists(), "no target reached before the fault could be injected"
    pid = _node_pid(out, node)
    hurt = time.monotonic()
    os.kill(pid, sig)
    try:
        while not (out / "summary.json").exists() and time.monotonic() - hurt < CLEAN_END_S + 30.0:
            time.sleep(0.2)
        result["to_summary_s"] = time.monotonic() - hurt
    finally:
        if sig == signal.SIGSTOP:
            os.kill(pid, signal.SIGCONT)  # let it be shut down like the others
        flight.join(timeout=120.0)
    assert not flight.is_alive(), "the mission did not end after its summary"
    return result


@pytest.mark.parametrize("node", ["actuate_RL_choice", "iris_follow_targets", "uav_sim_bridge"])
def test_a_killed_node_ends_the_mission_with_its_record(tmp_path: Path, node: str) -> None:
    """The policy node's case flies in thesis mode: its record also shows the switches the mission ran with."""
    thesis = node == "iris_follow_targets"
    got = _fly_and_hurt(tmp_path, f"/{node}", signal.SIGKILL, *(["--thesis-mode"] if thesis else []))
    s = got["summary"]
    shown = json.dumps({k: s.get(k) for k in ("success", "done_reason", "targets_reached")})
    assert s["success"] is False and s["done_reason"] == f"node_died:{node}", shown
    assert s["targets_reached"] >= 1 and s["per_target"], shown
    assert got["to_summary_s"] < CLEAN_END_S, got["to_summary_s"]
    assert json.loads((tmp_path / "mission" / "summary.json").read_text())["done_reason"] == s["done_reason"]
    assert s["thesis_mode"] is thesis and s["switches"] == thesis_mode.effective(thesis), s["switches"]


def test_a_frozen_control_node_ends_the_mission_as_a_lockstep_stall(tmp_path: Path) -> None:
    got = _fly_and_hurt(tmp_path, "/actuate_RL_choice", signal.SIGSTOP)
    s = got["summary"]
    shown = json.dumps({k: s.get(k) for k in ("success", "done_reason", "targets_reached", "fallbacks")})
    assert s["success"] is False and s["done_reason"] == "lockstep_stall", shown
    assert s["targets_reached"] >= 1 and s["fallbacks"]["lockstep_gate"] >= 1, shown
    assert got["to_summary_s"] < CLEAN_END_S, got["to_summary_s"]
