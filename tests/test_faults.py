"""The fault matrix of docs/mission.md ("Faults"): a mission whose node dies or hangs ends within a minute, with a
summary that says why and keeps the targets reached before the fault.

Each case flies a real mission (agri_uav/mission.py) until the first target is reached (OUT/progress.json appears),
then hurts one node by PID: SIGKILL (roslaunch sees a required node die) or SIGSTOP (a hung control node: the
simulator's lockstep gate gives up, the policy node notices that no frame is answered any more), or floods the
simulator's MAVLink ports (which must change nothing).

Bad input files cost no flight: a mission whose U-Net weights, agent or parameter catalogue is unusable is refused
before anything starts, with the file and what is wrong in its summary; a file that only a node finds unusable
ends the mission at start-up with that node's own words.
"""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import threading
import time
import xmlrpc.client
from pathlib import Path
from typing import Dict, List, Tuple

import pytest
import rosgraph

from drone_ml_main import params, thesis_mode
from drone_ml_main.launcher import RosLaunch
from drone_ml_main.rl import policies
from drone_ml_main.segmentation import unet

from agri_uav import goldens
from agri_uav import mission as mission_tool


ROOT = Path(__file__).resolve().parents[1]

FIRST_REACH_WAIT_S = 240.0  # wall s: start-up, take-off, scan and the first target on a loaded 2-core machine
CLEAN_END_S = 60.0  # wall s from the fault to the summary
REFUSAL_S = 30.0  # wall s for a mission refused before its start (the files loaded once, nothing launched)


def _node_pid(out: Path, node: str) -> int:
    master = rosgraph.Master("/test_faults", master_uri=(out / "ros_master_uri").read_text().strip())
    uri = master.lookupNode(node)
    code, msg, pid = xmlrpc.client.ServerProxy(uri).getPid("/test_faults")
    assert code == 1, msg
    return int(pid)


def _fly_to_first_target(tmp_path: Path, *extra: str) -> Tuple[Path, threading.Thread, Dict]:
    """Start the golden vineyard_row-10000 mission in a thread and return once its first target is reached:
    (its folder, the thread, the dict the thread puts the summary in)."""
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
    return out, flight, result


def _fly_and_hurt(tmp_path: Path, node: str, sig: int, *extra: str) -> Dict:
    out, flight, result = _fly_to_first_target(tmp_path, *extra)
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
    _assert_bag_readable(out / "mission.bag")
    return result


def _assert_bag_readable(bag_path: Path) -> None:
    """The recorder was stopped cleanly: the bag opens (indexed, not a .bag.active) and holds the flight so far."""
    import rosbag

    assert bag_path.exists() and not bag_path.with_name(bag_path.name + ".active").exists(), \
        sorted(p.name for p in bag_path.parent.iterdir())
    with rosbag.Bag(str(bag_path)) as bag:
        poses = bag.get_message_count(topic_filters=["/mavros/local_position/pose"])
    assert poses > 10, f"{bag_path}: {poses} pose messages"


@pytest.mark.e2e
@pytest.mark.parametrize("node", ["actuate_RL_choice", "iris_follow_targets", "uav_sim_bridge"])
def test_a_killed_node_ends_the_mission_with_its_record(tmp_path: Path, node: str) -> None:
    """The policy node's case flies in thesis mode: its record also shows the switches the mission ran with."""
    thesis = node == "iris_follow_targets"
    got = _fly_and_hurt(tmp_path, f"/{node}", signal.SIGKILL, *(["--thesis-mode"] if thesis else []))
    s = got["summary"]
    shown = json.dumps({k: s.get(k) for k in ("success", "done_reason", "targets_reached")})
    assert s["success"] is False and s["done_reason"] == f"node_died:{node}", shown
    assert s["fault"] == f"{node} was killed by SIGKILL", s.get("fault")
    assert s["targets_reached"] >= 1 and s["per_target"], shown
    assert got["to_summary_s"] < CLEAN_END_S, got["to_summary_s"]
    assert json.loads((tmp_path / "mission" / "summary.json").read_text())["done_reason"] == s["done_reason"]
    assert s["thesis_mode"] is thesis and s["switches"] == thesis_mode.effective(thesis), s["switches"]


@pytest.mark.e2e
def test_a_frozen_control_node_ends_the_mission_as_a_lockstep_stall(tmp_path: Path) -> None:
    got = _fly_and_hurt(tmp_path, "/actuate_RL_choice", signal.SIGSTOP)
    s = got["summary"]
    shown = json.dumps({k: s.get(k) for k in ("success", "done_reason", "targets_reached", "fallbacks")})
    assert s["success"] is False and s["done_reason"] == "lockstep_stall", shown
    assert s["targets_reached"] >= 1 and s["fallbacks"]["lockstep_gate"] >= 1, shown
    assert got["to_summary_s"] < CLEAN_END_S, got["to_summary_s"]


def _flood(ports: Tuple[int, ...], seconds: float, stop: threading.Event, acks: List[int]) -> int:
    """A hostile MAVLink peer on each port: MISSION_COUNT 65535 and datagrams of random bytes, as fast as it can
    for ``seconds`` wall; the MISSION_ACK types it is answered with go into ``acks``. Returns the datagrams sent."""
    from pymavlink import mavutil

    conns = [mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=250, source_component=190)
             for port in ports]
    rng = random.Random(16)
    sent = 0
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end and not stop.is_set():
            for conn in conns:
                conn.mav.mission_count_send(1, 1, 65535, 0)
                conn.write(bytes(rng.randrange(256) for _ in range(rng.randrange(1, 280))))
                sent += 2
                while (msg := conn.recv_match(type="MISSION_ACK", blocking=False)) is not None:
                    acks.append(int(msg.type))
            time.sleep(0.002)
    finally:
        for conn in conns:
            conn.close()
    return sent


@pytest.mark.e2e
def test_a_mavlink_flood_changes_nothing_in_the_mission(tmp_path: Path) -> None:
    """MISSION_COUNT 65535 and random bytes on both MAVLink links (PX4 SITL's GCS and API ports) during the
    offboard flight: every upload is refused with MAV_MISSION_NO_SPACE (PX4's answer), the junk is dropped, and
    the mission flies, to the last digit, as its golden record."""
    out, flight, result = _fly_to_first_target(tmp_path)
    stop, acks = threading.Event(), []
    try:
        sent = _flood((18570, 14580), 15.0, stop, acks)
    finally:
        stop.set()
        flight.join(timeout=600.0)
    assert not flight.is_alive(), "the mission did not end"
    log = (out / "launch.log").read_text(errors="replace")
    assert "MAVLink link" not in log or "cannot bind" not in log, "the ports were taken: the flood hit another sim"
    from pymavlink.dialects.v20 import common as M

    assert sent > 1000 and acks and set(acks) == {M.MAV_MISSION_NO_SPACE}, (sent, sorted(set(acks)))
    got = goldens.record("vineyard_row-10000", result["summary"], out)
    assert goldens.differences(goldens.load("vineyard_row-10000"), got) == []


# --- bad input files -------------------------------------------------------------------------------------------

def _refused(tmp_path: Path, capsys: pytest.CaptureFixture, *extra: str) -> Dict:
    """`make mission` with a damaged package file in place: exit 3 at once, nothing started, the summary says why
    in the one line the tool printed."""
    out = tmp_path / "mission"
    started = time.monotonic()
    rc = mission_tool.main(["--scenario", "vineyard_row", "--seed", "10000", "--out", str(out), "--no-plots", *extra])
    took = time.monotonic() - started
    s = json.loads((out / "summary.json").read_text())
    err = capsys.readouterr().err
    assert rc == 3 and s["success"] is False and took < REFUSAL_S, (rc, s, took)
    assert f"mission: refused before the start: {s['fault']}" in err and "Traceback" not in err, err
    assert "\n" not in s["fault"]
    assert not (out / "launch.log").exists() and not (out / "ros_master_uri").exists()  # no roslaunch, no node
    return s


@pytest.mark.parametrize("damage,what", [
    ("truncated", "corrupt or truncated U-Net weights file, torch cannot read it"),
    ("garbage", "corrupt or truncated U-Net weights file, torch cannot read it"),
    ("missing", "no U-Net weights at"),
    ("folder", "is a folder, not a U-Net weights file"),
])
def test_unusable_unet_weights_refuse_the_mission(tmp_path: Path, capsys, monkeypatch, damage: str,
                                                  what: str) -> None:
    bad = tmp_path / "unet_weights.pt"
    if damage == "truncated":
        bad.write_bytes(unet.DEFAULT_MODEL_PATH.read_bytes()[:1000])
    elif damage == "garbage":
        bad.write_bytes(bytes(range(256)) * 16)
    elif damage == "folder":
        bad.mkdir()
    # as if the package's segmentation_model/model file were damaged
    monkeypatch.setitem(unet.SHIPPED_MODELS, unet.DEFAULT_MODEL_NAME, unet.ShippedUNet(bad, 4, 1))
    s = _refused(tmp_path, capsys)
    assert s["done_reason"] == "bad_input:unet_weights" and str(bad) in s["fault"] and what in s["fault"], s


def test_an_unknown_unet_refuses_the_mission_naming_the_shipped_ones(tmp_path: Path, capsys) -> None:
    s = _refused(tmp_path, capsys, "--unet", "thesis65")
    assert s["done_reason"] == "bad_input:unet_weights" and s["unet"] == "thesis65", s
    assert "no U-Net weights at thesis65: no such shipped U-Net (shipped: small, thesis64)" in s["fault"], s


def _agents_copy(tmp_path: Path, name: str) -> Path:
    folder = tmp_path / "agents"
    folder.mkdir()
    for suffix in (".zip", ".zip.sha256", ".json"):
        shutil.copy(policies.agent_path(name).with_name(name + suffix), folder / (name + suffix))
    return folder / f"{name}.zip"


@pytest.mark.parametrize("name,rehash,what", [
    ("dqn_thesis", False, "has SHA-256 "),  # a damaged download: refused unread, before it is unpickled
    ("rl", True, "wasn't a zip-file"),  # damaged, then its hash recorded anew: the load itself fails
])
def test_a_corrupt_agent_refuses_the_mission(tmp_path: Path, capsys, monkeypatch, name: str, rehash: bool,
                                             what: str) -> None:
    zip_path = _agents_copy(tmp_path, name)
    zip_path.write_bytes(zip_path.read_bytes()[:4096])
    if rehash:
        policies.record_agent_hash(zip_path)
    monkeypatch.setattr(policies, "DEFAULT_AGENTS_DIR", zip_path.parent)  # as if the package's config/agents
    s = _refused(tmp_path, capsys, "--policy", name)
    assert s["done_reason"] == "bad_input:agent" and str(zip_path) in s["fault"] and what in s["fault"], s
    assert s["policy"] == name


@pytest.mark.parametrize("edit,what", [
    (lambda text: text.replace("\ncct: 7.0 ", "\n# cct deleted "), "missing 'cct' (every key of"),
    (lambda text: text.replace("yaw_lim: 15.0", "yaw_lim: fifteen"), ": 'yaw_lim' is 'fifteen', expected a number > 0"),
    (lambda text: text.replace("nst_eval: 10 ", "nst_eval: 0 "), ": 'nst_eval' is 0, expected an integer >= 1"),
], ids=["missing_key", "not_a_number", "no_steps"])
def test_a_broken_parameter_catalogue_refuses_the_mission(tmp_path: Path, capsys, monkeypatch, edit, what) -> None:
    shipped = params.DEFAULT_PARAM_PATH.read_text(encoding="utf-8")
    bad = tmp_path / "Iris_param.yaml"
    bad.write_text(edit(shipped), encoding="utf-8")
    assert bad.read_text(encoding="utf-8") != shipped
    monkeypatch.setattr(params, "DEFAULT_PARAM_PATH", bad)  # as if the package's config/Iris_param.yaml
    s = _refused(tmp_path, capsys, "--policy", "waypoint")  # the catalogue is checked for every mission
    assert s["done_reason"] == "bad_input:params" and s["fault"].startswith(f"parameter file {bad}: "), s
    assert what in s["fault"], s["fault"]


class _Launches(RosLaunch):
    """RosLaunch that adds a launch file after the mission's and remembers each roslaunch it started."""

    extra: List[str] = []
    started: List[int] = []

    def __init__(self, args, **kwargs) -> None:
        super().__init__(list(args[:2]) + self.extra + list(args[2:]), **kwargs)

    def __enter__(self) -> "_Launches":
        super().__enter__()
        self.started.append(self.process.pid)
        return self


def _run_with(tmp_path: Path, monkeypatch, launch_args: List[str]) -> Dict:
    monkeypatch.setattr(_Launches, "extra", launch_args)
    monkeypatch.setattr(_Launches, "started", [])
    monkeypatch.setattr(mission_tool, "RosLaunch", _Launches)
    args = mission_tool.parse(["--scenario", "vineyard_row", "--seed", "10000", "--out", str(tmp_path / "mission"),
                               "--no-plots", "--timeout", "120"])
    started = time.monotonic()
    s = mission_tool.run_mission(args)
    assert time.monotonic() - started < CLEAN_END_S, s
    (pgid,) = _Launches.started
    with pytest.raises(ProcessLookupError):  # roslaunch and everything it started are gone
        os.killpg(pgid, 0)
    return s


@pytest.mark.e2e
def test_weights_a_node_refuses_end_the_mission_with_its_words(tmp_path: Path, monkeypatch) -> None:
    """The checks passed (the package's weights are fine) but the control node is handed a damaged file, as its
    ~model parameter: it stops at start-up, and the summary carries its exit code and its one line."""
    bad = tmp_path / "damaged.pt"
    bad.write_bytes(unet.DEFAULT_MODEL_PATH.read_bytes()[:1000])
    override = tmp_path / "model.launch"
    override.write_text(f'<launch><param name="/actuate_RL_choice/model" value="{bad}"/></launch>\n')
    s = _run_with(tmp_path, monkeypatch, [str(override)])
    assert s["success"] is False and s["done_reason"] == "node_died:actuate_RL_choice", s
    assert s["fault"].startswith(f"actuate_RL_choice exited with code 2: {bad}: corrupt or truncated U-Net "), s
    assert s["targets_reached"] == 0


@pytest.mark.e2e
def test_a_recorder_that_never_subscribes_stops_the_start(tmp_path: Path, monkeypatch) -> None:
    """The physics starts only once the recorder is connected (so a bag holds the run from its first frame); one
    that never comes ends the mission at start-up with its name, rather than a bag that silently misses frames."""
    override = tmp_path / "recorder.launch"
    override.write_text('<launch><param name="/actuate_RL_choice/wait_for_subscribers" value="no_such_recorder"/>'
                        '<param name="/actuate_RL_choice/subscriber_wait" value="3.0"/></launch>\n')
    s = _run_with(tmp_path, monkeypatch, [str(override)])
    assert s["success"] is False and s["done_reason"] == "node_died:actuate_RL_choice", s
    assert s["fault"].startswith("actuate_RL_choice exited with code 2: /no_such_recorder not subscribed to "), s


@pytest.mark.e2e
def test_a_launch_roslaunch_cannot_read_ends_with_its_error(tmp_path: Path, monkeypatch) -> None:
    s = _run_with(tmp_path, monkeypatch, ["no_such_file.launch"])
    assert s["success"] is False and s["done_reason"] == "ended_without_summary", s
    assert s["fault"].startswith("roslaunch: ") and "no_such_file.launch" in s["fault"], s
