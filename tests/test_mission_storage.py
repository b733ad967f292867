"""`make mission` never loses its record silently (agri_uav/mission.py): a disk too full for the mission, an OUT that
cannot be written, a write OUT refuses on the way and a bag cut short each end in the documented exit code (3) and
a summary that says so (where one can be written), never in a traceback or a success with a truncated record.

The bad input is real: small tmpfs mounts as OUT (filled to the last byte, or read-only), a path under a regular
file, bags written with the rosbag API and then cut or left short. One short golden mission is flown (module
fixture): its summary carries the run checks, which the golden comparison leaves out, and its bag serves the
plots-on-a-full-disk case.
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Dict, Iterator, List, Sequence, Tuple

import pytest

from agri_uav import goldens
from agri_uav import mission as mission_tool


CASE = "vineyard_row-10000"  # the shortest golden mission
STATUS = "/RL_episode_status"


@contextlib.contextmanager
def tmpfs(where: Path, options: str) -> Iterator[Path]:
    """A tmpfs mounted at ``where`` for the test (skipped where mounting is not allowed), unmounted after."""
    where.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip()}): needs root with CAP_SYS_ADMIN")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], check=True, capture_output=True)


def fill(folder: Path) -> None:
    """Write zeros into folder/filler until its filesystem says ENOSPC (to the last byte)."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        for block in (b"\0" * 65536, b"\0"):
            with pytest.raises(OSError) as full:
                while True:
                    os.write(fd, block)
            assert full.value.errno == errno.ENOSPC
    finally:
        os.close(fd)


def main(capsys: pytest.CaptureFixture, *argv: str) -> Tuple[int, str, str]:
    rc = mission_tool.main(["--scenario", "vineyard_row", "--seed", "10000", "--no-plots", *argv])
    printed = capsys.readouterr()
    return rc, printed.out, printed.err


def recorder_topics(out: Path) -> List[str]:
    """The topics mission.launch gives its recorder (roslaunch resolves them) for a default mission into out."""
    args = mission_tool.parse(["--out", str(out)])
    return mission_tool.recorder_topics(mission_tool.launch_arguments(args, out), "/mission_bag")


def write_bag(path: Path, topics: Sequence[str], until: float, statuses: Sequence[Tuple[float, float]]) -> None:
    """A real bag: one String per 0.5 s sim on each topic but the status topic from 10 s to ``until``, and an
    EpisodeStatus with (t, t_episode) of each of ``statuses`` (those before ``until``)."""
    import rosbag
    import rospy
    from std_msgs.msg import String

    from drone_ml_main.msg import EpisodeStatus

    with rosbag.Bag(str(path), "w") as bag:
        for k in range(int((until - 10.0) / 0.5) + 1):
            t = 10.0 + 0.5 * k
            for topic in topics:
                if topic != STATUS:
                    bag.write(topic, String(data=f"{t}"), rospy.Time.from_sec(t))
        for t, t_episode in statuses:
            if t <= until:
                bag.write(STATUS, EpisodeStatus(t=t, t_episode=t_episode), rospy.Time.from_sec(t))


# reset, scan done (the episode clock starts at 20 s), three reaches, the last status at 60 s: episode_time_s 40
STATUSES = [(10.0, 0.0), (20.0, 0.0), (30.0, 10.0), (45.0, 25.0), (60.0, 40.0)]


# --- before the start: the disk and the folder -------------------------------------------------------------------

def test_a_disk_below_the_margin_refuses_the_mission_with_its_numbers(tmp_path: Path, capsys) -> None:
    """A 20 MB tmpfs as OUT, under the default margin (a long mission's bag plus what rosbag keeps free): exit 3
    before anything starts, the free and needed MB in the message and in the fault summary."""
    with tmpfs(tmp_path / "disk", "size=20m") as out:
        rc, printed, err = main(capsys, "--out", str(out))
        s = json.loads((out / "summary.json").read_text())
        assert not (out / "launch.log").exists() and not (out / "ros_master_uri").exists()  # nothing started
    need = mission_tool.default_min_free_mb(False)
    assert rc == 3 and s["success"] is False and s["done_reason"] == "storage:low_space", (rc, s)
    assert f"has 20.0 MB free on its filesystem, under the {need:.1f} MB a mission needs" in s["fault"], s["fault"]
    assert f"mission: refused before the start: {s['fault']}" in err and "Traceback" not in err, err
    assert s["storage"]["free_mb"] == 20.0 and s["storage"]["min_free_mb"] == need, s["storage"]
    assert s["storage"]["bag_min_space_mb"] < need and s["storage"]["write_errors"] == []
    assert "success False (storage:low_space)" in printed


def test_a_margin_above_the_free_space_refuses_the_mission(tmp_path: Path, capsys) -> None:
    free_mb = shutil.disk_usage(tmp_path).free / mission_tool.MB
    rc, _, err = main(capsys, "--out", str(tmp_path), "--min-free-mb", f"{free_mb + 1e6:.0f}")
    s = json.loads((tmp_path / "summary.json").read_text())
    assert rc == 3 and s["done_reason"] == "storage:low_space" and "Traceback" not in err, (rc, s)
    assert abs(s["storage"]["free_mb"] - free_mb) < 1000.0 and s["storage"]["min_free_mb"] > free_mb, s["storage"]
    with pytest.raises(SystemExit) as bad:
        mission_tool.parse(["--min-free-mb", "-1"])
    assert bad.value.code == 2 and "--min-free-mb must be >= 0" in capsys.readouterr().err


def test_out_under_a_regular_file_refuses_without_a_traceback(tmp_path: Path, capsys) -> None:
    """OUT cannot even be created: exit 3, the reason on stderr and the summary printed (it cannot be saved)."""
    (tmp_path / "a_file").write_text("not a folder\n")
    out = tmp_path / "a_file" / "out"
    rc, printed, err = main(capsys, "--out", str(out))
    assert rc == 3 and "Traceback" not in err, err
    assert f"mission: refused before the start: OUT {out} cannot be written: [Errno 20] Not a directory" in err, err
    assert f"mission: cannot write {out / 'summary.json'}" in err, err
    assert "success False (storage:unwritable)" in printed and not out.exists(), printed


def test_a_read_only_out_refuses_without_a_traceback(tmp_path: Path, capsys) -> None:
    with tmpfs(tmp_path / "ro", "ro,size=1m") as out:
        rc, printed, err = main(capsys, "--out", str(out))
        assert not any(out.iterdir())
    assert rc == 3 and "Traceback" not in err, err
    assert f"OUT {out} cannot be written: [Errno 30] Read-only file system" in err, err
    assert "success False (storage:unwritable)" in printed, printed


def test_a_disk_full_to_the_last_byte_refuses_even_without_a_margin(tmp_path: Path, capsys) -> None:
    """--min-free-mb 0 lets any free space through; a disk with none left fails the probe write (ENOSPC)."""
    with tmpfs(tmp_path / "full", "size=1m") as out:
        fill(out)
        rc, printed, err = main(capsys, "--out", str(out), "--min-free-mb", "0")
        assert not (out / "summary.json").exists() and not (out / "launch.log").exists()
    assert rc == 3 and "Traceback" not in err, err
    assert "cannot be written: [Errno 28] No space left on device" in err, err
    assert "cannot write" in err and "summary.json: [Errno 28] No space left on device" in err, err
    assert "success False (storage:unwritable)" in printed, printed


@pytest.mark.e2e
def test_the_recorder_never_stops_before_the_check_would_refuse(tmp_path: Path) -> None:
    """mission.launch's rosbag record gets --min-space from the tool, never more than the margin: any disk the
    check lets through holds what the recorder needs to keep recording; the waypoint mission's too."""
    for argv, min_space in (([], 32), (["--min-free-mb", "20"], 20), (["--min-free-mb", "0"], 0),
                            (["--record-images"], 32), (["--policy", "waypoint", "--min-free-mb", "20"], 20)):
        args = mission_tool.parse(["--out", str(tmp_path), *argv])
        cmd = subprocess.run(["roslaunch", "--args", "/mission_bag",
                              *mission_tool.launch_arguments(args, tmp_path)],
                             capture_output=True, text=True, timeout=60, check=True).stdout.split()
        assert f"--min-space={min_space}M" in cmd, cmd
        assert min_space <= mission_tool.required_free_mb(args) == args.min_free_mb, argv
    assert mission_tool.parse([]).min_free_mb < mission_tool.parse(["--record-images"]).min_free_mb


# --- after the flight: the bag ---------------------------------------------------------------------------------

@pytest.mark.e2e
def test_a_whole_bag_passes_its_check(tmp_path: Path) -> None:
    topics = recorder_topics(tmp_path)
    assert STATUS in topics and "/actuate_RL_choice/debug" in topics, topics
    write_bag(tmp_path / "mission.bag", topics, 60.5, STATUSES)
    got = mission_tool.check_bag(tmp_path / "mission.bag", topics, STATUS, 40.0)
    assert got["ok"] and got["reason"] is None and got["missing_topics"] == [], got
    assert got["mission_end_t"] == 60.0 and got["end_t"] == 60.5, got


@pytest.mark.e2e
def test_a_truncated_bag_is_reported(tmp_path: Path) -> None:
    topics = recorder_topics(tmp_path)
    bag = tmp_path / "mission.bag"
    write_bag(bag, topics, 60.5, STATUSES)
    with open(bag, "r+b") as f:
        f.truncate(bag.stat().st_size // 2)
    got = mission_tool.check_bag(bag, topics, STATUS, 40.0)
    assert not got["ok"] and "is not a readable, indexed bag" in got["reason"], got


@pytest.mark.e2e
def test_a_bag_whose_recorder_stopped_early_is_reported(tmp_path: Path) -> None:
    """What rosbag leaves when it stops recording under its --min-space: a whole, indexed bag that ends before
    the mission did (the summary's episode_time_s, placed in sim time by the bag's own statuses)."""
    topics = recorder_topics(tmp_path)
    write_bag(tmp_path / "mission.bag", topics, 35.0, STATUSES)
    got = mission_tool.check_bag(tmp_path / "mission.bag", topics, STATUS, 40.0)
    assert not got["ok"] and "before the mission's end at 60.00 s" in got["reason"], got
    assert got["end_t"] == 35.0 and got["mission_end_t"] == 60.0, got


@pytest.mark.e2e
def test_a_bag_missing_a_topic_or_never_closed_is_reported(tmp_path: Path) -> None:
    topics = recorder_topics(tmp_path)
    write_bag(tmp_path / "mission.bag", [t for t in topics if t != "/RL_choice"], 60.5, STATUSES)
    got = mission_tool.check_bag(tmp_path / "mission.bag", topics, STATUS, 40.0)
    assert not got["ok"] and got["missing_topics"] == ["/RL_choice"] and "/RL_choice" in got["reason"], got
    (tmp_path / "mission.bag").rename(tmp_path / "mission.bag.active")  # as a killed recorder leaves it
    got = mission_tool.check_bag(tmp_path / "mission.bag", topics, STATUS, 40.0)
    assert not got["ok"] and "the recorder never closed it" in got["reason"], got


@pytest.mark.e2e
def test_enospc_after_the_flight_is_reported_not_raised(tmp_path: Path, capsys) -> None:
    """The policy node wrote its summary and the bag is whole, then the disk filled: adding the run checks to
    OUT/summary.json fails with ENOSPC; the summary comes back with the failed write named, exit 3."""
    with tmpfs(tmp_path / "disk", "size=2m") as out:
        args = mission_tool.parse(["--out", str(out), "--no-plots"])
        write_bag(out / "mission.bag", recorder_topics(out), 60.5, STATUSES)
        (out / "summary.json").write_text(json.dumps({"success": True, "episode_time_s": 40.0}))
        fill(out)
        storage = {"free_mb": 2.0, "min_free_mb": 1.0, "bag_min_space_mb": 1, "write_errors": []}
        s = mission_tool.conclude(args, out, False, storage, None, tmp_path / "no_events.jsonl")
        assert json.loads((out / "summary.json").read_text()) == {"success": True, "episode_time_s": 40.0}
    err = capsys.readouterr().err
    assert s["bag_check"]["ok"] and s["success"] and "Traceback" not in err, (s, err)
    assert len(s["storage"]["write_errors"]) == 1 and "[Errno 28] No space left on device" in err, err
    assert mission_tool.exit_code(s) == 3
    s["storage"]["write_errors"] = []
    assert mission_tool.exit_code(s) == 0  # the same run with the summary saved
    s["bag_check"] = mission_tool.check_bag(tmp_path / "none.bag", [])
    assert mission_tool.exit_code(s) == 3  # a successful flight without its bag


@pytest.mark.e2e
def test_a_policy_node_that_could_not_write_its_summary_is_the_fault(tmp_path: Path, capsys) -> None:
    """The disk filled before the policy node wrote its summary: it stops with its line (logfatal, exit 1), as
    roslaunch records and logs it; the fault summary cannot be saved either, yet comes back with the node's words,
    exit 3."""
    with tmpfs(tmp_path / "disk", "size=2m") as out:
        args = mission_tool.parse(["--out", str(out), "--no-plots"])
        write_bag(out / "mission.bag", recorder_topics(out), 60.5, STATUSES)
        words = "cannot write the summary: [Errno 28] No space left on device"
        (out / "launch.log").write_text(
            f"[FATAL] [1798199424.169125, 60.400000]: iris_follow_targets: {words}\n"
            "\x1b[31m=====REQUIRED process [iris_follow_targets-5] has died!\n"
            "process has died [pid 17503, exit code 1, cmd iris_follow_targets.py __name:=iris_follow_targets].\n")
        events = tmp_path / "launch_events.jsonl"  # roslaunch's ProcessListener record (launch_events)
        events.write_text(json.dumps({"process": "iris_follow_targets-5", "node": "iris_follow_targets",
                                      "exit_code": 1, "required": True}) + "\n")
        fill(out)
        s = mission_tool.conclude(args, out, False, {"write_errors": []}, None, events)
        assert not (out / "summary.json").exists()
    err = capsys.readouterr().err
    assert s["done_reason"] == "node_died:iris_follow_targets" and s["success"] is False, s
    assert s["fault"] == f"iris_follow_targets exited with code 1: {words}", s["fault"]
    assert s["storage"]["write_errors"] and "Traceback" not in err and mission_tool.exit_code(s) == 3, (s, err)


# --- one flown mission -------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> Dict:
    """The golden vineyard_row-10000 mission through `make mission`'s main (no plots): exit code, folder, summary."""
    out = tmp_path_factory.mktemp("storage") / "mission"
    rc = mission_tool.main(goldens.CASES[CASE] + ["--out", str(out), "--no-plots", "--timeout", "900"])
    summary_file = out / "summary.json"
    log = out / "launch.log"
    assert summary_file.exists(), f"no summary; launch log tail:\n{log.read_text()[-3000:] if log.exists() else ''}"
    return {"rc": rc, "out": out, "summary": json.loads(summary_file.read_text())}


@pytest.mark.e2e
def test_a_mission_records_its_run_checks_and_still_flies_its_golden(flown: Dict) -> None:
    s = flown["summary"]
    assert flown["rc"] == 0 and s["success"], (flown["rc"], {k: s.get(k) for k in mission_tool.RUN_CHECK_KEYS})
    assert set(mission_tool.RUN_CHECK_KEYS) == set(goldens.RUN_CHECK_KEYS) and all(
        k in s for k in mission_tool.RUN_CHECK_KEYS), s.keys()
    bag = s["bag_check"]
    assert bag["ok"] and bag["missing_topics"] == [] and bag["messages"] > 1000, bag
    assert bag["mission_end_t"] - mission_tool.BAG_END_TOLERANCE_S <= bag["end_t"], bag
    assert s["storage"]["free_mb"] >= s["storage"]["min_free_mb"] and s["storage"]["write_errors"] == [], s
    if hasattr(mission_tool.RosLaunch, "sockets_beyond_loopback"):  # the nodes listen on loopback (mission.launch)
        assert s["sockets_beyond_loopback"] == [], s["sockets_beyond_loopback"]
    else:
        assert s["sockets_beyond_loopback"] is None
    got = goldens.record(CASE, s, flown["out"])
    assert goldens.differences(goldens.load(CASE), got) == []  # the run checks stay out of the golden


@pytest.mark.e2e
def test_the_flown_bag_cut_in_half_is_reported(flown: Dict, tmp_path: Path) -> None:
    bag = tmp_path / "mission.bag"
    shutil.copy(flown["out"] / "mission.bag", bag)
    topics = recorder_topics(tmp_path)
    assert mission_tool.check_bag(bag, topics, STATUS, flown["summary"]["episode_time_s"])["ok"]
    with open(bag, "r+b") as f:
        f.truncate(bag.stat().st_size // 2)
    got = mission_tool.check_bag(bag, topics, STATUS, flown["summary"]["episode_time_s"])
    assert not got["ok"] and "is not a readable, indexed bag" in got["reason"], got


@pytest.mark.e2e
def test_plots_on_a_full_disk_are_a_failed_write_not_a_traceback(flown: Dict, tmp_path: Path, capsys) -> None:
    """The figures of a whole bag into an OUT with no space left: the failed write is named in the summary's
    storage record and the exit code is 3, though the flight succeeded."""
    with tmpfs(tmp_path / "disk", "size=4m") as out:
        shutil.copy(flown["out"] / "mission.bag", out / "mission.bag")
        summary = dict(flown["summary"], storage=dict(flown["summary"]["storage"], write_errors=[]))
        fill(out)
        mission_tool.make_plots(mission_tool.parse(["--out", str(out)]), summary)
    err = capsys.readouterr().err
    assert "Traceback" not in err and "mission: no plots" in err, err
    assert any("No space left on device" in e for e in summary["storage"]["write_errors"]), summary["storage"]
    assert summary["success"] and summary["bag_check"]["ok"] and mission_tool.exit_code(summary) == 3
