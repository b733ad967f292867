"""A mission's bag replayed into rviz (rviz_capture's BagReplay and its `replay` command): real screenshots of
mission.rviz show the Iris and its camera frames where the bag's tf puts them, moving as it moves.

The bag: a 12 s bridge flight (uav_sim_bridge's lockstep_pilot.launch: climb to 2.5 m, fly off in the body frame,
step to (3, 1, 3)) recorded with the very topic list mission.launch gives its recorder (roslaunch resolves it), so
it holds what a mission's bag holds of the vehicle: /tf (map -> base_link), /tf_static (base_link -> the frontal and
downward camera links and optical frames) and the frontal camera_info. Each replay has a fresh master of its own,
/use_sim_time and ``rosbag play --clock``, played in segments: rviz's clock stops with each, so a screenshot shows
the bag as it stood at the segment's end, and the tf there is read from the bag and projected into the screenshot
through mission.rviz's orbit view (rviz_capture.view_pixel).

Controls: the same bag without /tf_static draws the Iris and base_link's axes but not the camera frames' axes and
names; without /tf nothing is drawn where the vehicle flew.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Dict, Iterator, List, Tuple

import psutil
import pytest
import rosgraph

from drone_ml_main.launcher import RosLaunch, stop_process
from drone_ml_main.results import rviz_capture as rc

pytestmark = pytest.mark.e2e  # roslaunches a bridge flight, starts masters and rviz

VEHICLE = ("/tf", "/tf_static", "/depth_camera_frontal/rgb/camera_info")  # what the replay needs of the bag
CAMERA_FRAMES = ("depth_camera_frontal_link", "depth_camera_downward_link")
FIRST, SECOND = 5.0, 11.5  # s into the bag: hovering over the spawn point at 2.5 m, then 3.5 m away
Shot = Tuple[Path, Dict[str, float]]


def mission_recorder_topics(out: Path) -> List[str]:
    """The topics mission.launch's rosbag record is given (a default mission into ``out``), as roslaunch resolves
    them."""
    done = subprocess.run(["roslaunch", "--args", "/mission_bag", "drone_ml_main", "mission.launch", f"out:={out}"],
                          capture_output=True, text=True, timeout=120, check=True)
    words = done.stdout.split()
    at = next(i for i, w in enumerate(words) if w.endswith("/record"))
    topics, skip = [], False
    for word in words[at + 1:]:
        if skip or word == "-O":  # the option and its value
            skip = not skip
        elif word.startswith("/"):
            topics.append(word)
    return topics


@pytest.fixture(scope="module")
def flight_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bridge flight's bag, recorded with mission.launch's recorder topics."""
    out = tmp_path_factory.mktemp("flight")
    topics = mission_recorder_topics(out)
    missing = [t for t in VEHICLE if t not in topics]
    assert not missing, f"mission.launch's recorder must also record {missing} for a replay in rviz; it has {topics}"
    launch = out / "flight.launch"
    launch.write_text(
        '<launch><include file="$(find uav_sim_bridge)/launch/lockstep_pilot.launch">'
        f'<arg name="out" value="{out}/trajectory.json"/><arg name="duration" value="12.0"/>'
        # on a loaded machine the recorder's subscriptions connect over a few seconds of wall time, and the lockstep
        # flight takes about as long: the pilot lets the recorder connect first
        '<arg name="start_delay" value="5.0"/></include>'
        f'<node pkg="rosbag" type="record" name="mission_bag" args="-O {out}/mission.bag {" ".join(topics)}"/>'
        "</launch>\n")
    with RosLaunch([str(launch)], log_path=out / "launch.log") as flight:
        flight.process.wait(timeout=300)  # the pilot ends the launch (required); the recorder closes the bag
    bag = out / "mission.bag"
    assert bag.is_file(), f"no bag; launch log tail:\n{(out / 'launch.log').read_text()[-3000:]}"
    import rosbag

    with rosbag.Bag(str(bag)) as b:
        counts = {t: i.message_count for t, i in b.get_type_and_topic_info().topics.items()}
    assert all(counts.get(t, 0) > 0 for t in VEHICLE), f"the bag lacks {VEHICLE}: {counts}"
    return bag


def without(bag: Path, topic: str, out: Path) -> Path:
    """A copy of ``bag`` without ``topic`` (connection headers kept: /tf_static stays latched)."""
    import rosbag

    with rosbag.Bag(str(bag)) as src, rosbag.Bag(str(out), "w") as dst:
        for name, msg, t, header in src.read_messages(return_connection_header=True):
            if name != topic:
                dst.write(name, msg, t, connection_header=header)
    return out


def frames_at(bag: Path, t: float) -> Dict[str, Tuple[float, float, float]]:
    """Where base_link and the camera links are in map, as rviz has them after ``t`` s of the bag: the last
    map -> base_link of /tf by then, composed with /tf_static."""
    import rosbag

    with rosbag.Bag(str(bag)) as b:
        end = b.get_start_time() + t
        pose, static = None, {}
        for topic, msg, stamp in b.read_messages(topics=["/tf", "/tf_static"]):
            for tr in msg.transforms:
                if topic == "/tf_static":
                    static[tr.child_frame_id] = tr.transform
                elif tr.child_frame_id == "base_link" and stamp.to_sec() <= end:
                    pose = tr.transform
    assert pose is not None, f"no map -> base_link in {bag} by {t} s"
    base = (pose.translation.x, pose.translation.y, pose.translation.z)
    out = {"base_link": base}
    for name in CAMERA_FRAMES:
        off = static[name].translation
        out[name] = tuple(b + r for b, r in zip(base, rotate(pose.rotation, (off.x, off.y, off.z))))
    return out


def rotate(q, v: Tuple[float, float, float]) -> Tuple[float, float, float]:
    """The vector ``v`` rotated by the unit quaternion ``q`` (x, y, z, w)."""
    x, y, z, w = q.x, q.y, q.z, q.w
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (v[0] + w * tx + y * tz - z * ty, v[1] + w * ty + z * tx - x * tz, v[2] + w * tz + x * ty - y * tx)


@pytest.fixture(scope="module")
def display() -> Iterator[str]:
    """One private Xvfb (1600 x 1000: the regions measured) for every replay here, stopped by its PID."""
    with rc.Xvfb() as xvfb:
        yield xvfb.display


def _shot_until(replay: rc.BagReplay, name: str, at: Tuple[float, float], done: Callable[[Dict[str, float]], bool],
                timeout: float = 20.0) -> Shot:
    """Screenshots until ``done`` holds for the marks near ``at`` (bounded: rviz draws at 10 Hz, and the last tf
    of a segment may be one frame late); the last one and those marks."""
    deadline = time.monotonic() + timeout
    while True:
        path = replay.snapshot(name)
        marks = rc.marks_near(path, at)
        if done(marks) or time.monotonic() > deadline or not replay.alive():
            return path, marks
        time.sleep(0.5)


def drawn(marks: Dict[str, float]) -> bool:
    return marks.get("axes", 0) >= 20 and marks.get("dark", 0) >= 8


def text_near(path: Path, at: Tuple[float, float]) -> Dict[str, float]:
    """The frame names' pixels on a line 240 px wide through ``at`` (names are centred on their frames)."""
    return rc.marks_near(path, at, half_w=120, half_h=10)


@pytest.fixture(scope="module")
def full_replay(flight_bag: Path, display: str, tmp_path_factory: pytest.TempPathFactory) -> Dict[str, object]:
    """The whole bag replayed: a screenshot after FIRST s and one after SECOND s, with the frames' pixels then."""
    out = tmp_path_factory.mktemp("replay")
    shots: Dict[str, object] = {}
    with rc.BagReplay(flight_bag, out, display=display, markers=False, settle_s=1.0) as replay:
        for name, start, end in (("first", 0.0, FIRST), ("second", FIRST, SECOND)):
            replay.play(start, end - start, timeout=120.0)
            frames = frames_at(flight_bag, end)
            at = rc.view_pixel(frames["base_link"])
            shots[name] = {"frames": frames, "at": at, "shot": _shot_until(replay, name, at, drawn)}
        master = rosgraph.Master("/test_rviz_replay", master_uri=replay.env["ROS_MASTER_URI"])
        shots["use_sim_time"] = master.getParam("/use_sim_time")
        shots["clock_subscribers"] = next((nodes for topic, nodes in master.getSystemState()[1] if topic == "/clock"),
                                          [])
    return shots


def test_the_iris_and_its_frames_are_drawn_where_the_bags_tf_puts_them_and_move_with_it(full_replay) -> None:
    """At each shot the Iris (dark) and TF axes sit at the projected base_link, the frame names are centred on the
    projected camera links, and between the shots the drawn marks moved by what tf projects to (within 6 px)."""
    # rviz runs on the bag's clock (rosbag play --clock, /use_sim_time set before it started): it listens to /clock
    assert full_replay["use_sim_time"] is True
    assert any("rviz" in node for node in full_replay["clock_subscribers"]), full_replay["clock_subscribers"]
    first, second = full_replay["first"], full_replay["second"]
    (shot1, seen1), (shot2, seen2) = first["shot"], second["shot"]
    a, b = first["at"], second["at"]
    assert math.dist(a, b) > 40, f"the flight should cross the view: {first['frames']} -> {second['frames']}"
    assert drawn(seen1), f"no Iris / TF axes at {a} (base_link {first['frames']['base_link']}) in {shot1}: {seen1}"
    assert drawn(seen2), f"no Iris / TF axes at {b} (base_link {second['frames']['base_link']}) in {shot2}: {seen2}"
    left = rc.marks_near(shot2, a)
    assert left["axes"] + left["dark"] <= 2, f"{shot2} still shows the vehicle where it was ({a}): {left}"
    # the pixels moved as tf did: the drawn marks' centroid, against the projected base_link
    moved = (seen2["mark_x"] - seen1["mark_x"], seen2["mark_y"] - seen1["mark_y"])
    assert math.dist(moved, (b[0] - a[0], b[1] - a[1])) < 6, f"marks moved {moved}, tf {b[0] - a[0], b[1] - a[1]}"
    for shot in (first, second):  # the camera frames' names (the longest: a line ~60 px wide) sit on their frames
        cams = [rc.view_pixel(shot["frames"][n]) for n in CAMERA_FRAMES]
        text = text_near(shot["shot"][0], shot["at"])
        middle = (text["text_x0"] + text["text_x1"]) / 2
        assert abs(middle - sum(c[0] for c in cams) / len(cams)) < 8, (shot["shot"][0], cams, text)


def test_the_camera_frames_drawn_are_the_bags_tf_static(full_replay, flight_bag: Path, display: str,
                                                       tmp_path: Path) -> None:
    """Without /tf_static: the Iris and base_link's axes, but not the four camera frames' axes and names."""
    bag = without(flight_bag, "/tf_static", tmp_path / "no_tf_static.bag")
    with rc.BagReplay(bag, tmp_path / "replay", display=display, markers=False, settle_s=1.0) as replay:
        replay.play(0.0, FIRST, timeout=120.0)
        at = full_replay["first"]["at"]
        shot, bare = _shot_until(replay, "no_tf_static", at, lambda m: m.get("dark", 0) >= 8)
    full_shot, full = full_replay["first"]["shot"]
    assert bare["dark"] >= 8 and bare["axes"] >= 4, f"no Iris / base_link axes at {at} in {shot}: {bare}"
    assert full["axes"] >= bare["axes"] + 12, f"camera frames' axes: {full_shot}: {full}, {shot}: {bare}"
    names, bare_names = text_near(full_shot, at), text_near(shot, at)
    wide, narrow = names["text_x1"] - names["text_x0"], bare_names["text_x1"] - bare_names["text_x0"]
    # "depth_camera_downward_optical_frame" and the other camera names, against "base_link" alone
    assert wide >= 40 and narrow <= wide / 3, f"camera frames' names: {full_shot}: {names}, {shot}: {bare_names}"


def test_without_tf_neither_the_iris_nor_a_frame_is_drawn_where_the_vehicle_flew(full_replay, flight_bag: Path,
                                                                                 display: str, tmp_path: Path) -> None:
    """Without /tf nothing links the camera frames and base_link to map: nothing is drawn where the vehicle was
    at either shot, and the only TF axes in the view are those rviz parks at the fixed frame's origin for frames it
    cannot place (its TF display shows them there, in error)."""
    bag = without(flight_bag, "/tf", tmp_path / "no_tf.bag")
    with rc.BagReplay(bag, tmp_path / "replay", display=display, markers=False, settle_s=1.0) as replay:
        replay.play(0.0, SECOND, timeout=120.0)
        time.sleep(2.0)  # some rviz frames after the last message: what it draws now, it draws for good
        shot = replay.snapshot("no_tf")
    x0, y0, x1, y1 = rc.VIEW_PIXELS
    view = rc.marks_near(shot, ((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0) // 2, (y1 - y0) // 2)
    origin = rc.marks_near(shot, rc.view_pixel((0.0, 0.0, 0.0)))
    for name in ("first", "second"):
        at = rc.marks_near(shot, full_replay[name]["at"])
        assert at["dark"] == 0 and at["axes"] == 0, f"drawn without /tf at the {name} shot's place in {shot}: {at}"
    assert view["axes"] == origin["axes"] and view["dark"] == origin["dark"], \
        f"TF axes or the Iris drawn away from map's origin without /tf in {shot}: {view}, at the origin {origin}"
    assert rc.image_has_content(shot, rc.VIEW_REGION)  # rviz itself drew: the grid


def test_the_replay_command_plays_the_bag_into_rviz_and_leaves_nothing_running(full_replay, flight_bag: Path,
                                                                                 display: str, tmp_path: Path) -> None:
    """`python -m drone_ml_main.results.rviz_capture replay --bag B` (make rviz-replay): a fresh master, rviz on
    $DISPLAY drawing the flight; Ctrl-C stops it and everything it started."""
    env = dict(os.environ, DISPLAY=display, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "drone_ml_main.results.rviz_capture", "replay", "--bag", str(flight_bag),
           "--no-markers", "--out", str(tmp_path / "replay")]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("playing "), line + (proc.stdout.read() if proc.poll() is not None else "")
        children = {p.pid: " ".join(p.cmdline()) for p in psutil.Process(proc.pid).children(recursive=True)}
        for what in ("rviz -d", "rosmaster --core", "rosbag play --clock"):  # rviz, its fresh master, the player
            assert any(what in c for c in children.values()), children
        deadline, seen = time.monotonic() + 30.0, {}
        x0, y0, x1, y1 = rc.VIEW_PIXELS
        while time.monotonic() < deadline and not seen.get("axes"):
            shot = rc.screenshot(tmp_path / "cli.png", display)
            seen = rc.marks_near(shot, ((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0) // 2, (y1 - y0) // 2)
            time.sleep(0.5)
        assert seen.get("axes", 0) >= 20 and seen.get("dark", 0) >= 8, f"the flight not drawn in {shot}: {seen}"
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=60) == 0, proc.stdout.read()
    finally:
        stop_process(proc)
    left = [f"{pid} {name}" for pid, name in children.items() if psutil.pid_exists(pid)
            and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE]
    assert not left, f"still running after the replay stopped: {left}"
