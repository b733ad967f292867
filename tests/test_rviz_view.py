"""rviz with mission.rviz, as `make demo`'s screenshots show it: real screenshots of real rviz (on the tests'
display, or a private Xvfb) show the terrain and trees of the scene markers and the Iris of robot_description.

The scene comes from uav_sim_bridge's rviz.launch (robot_description and scene_markers, no rviz of its own); the
vehicle's frame is a static map -> base_link put on the line of sight of mission.rviz's orbit view, so the Iris is at
the view's centre, then moved out of sight: the dark pixels there are the Iris's, not the terrain's.
"""
from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, Tuple

import pytest
import yaml

from drone_ml_main.launcher import RosLaunch, stop_process, wait_for_master_topic
from drone_ml_main.names import resolve_in
from drone_ml_main.results import rviz_capture as rc

pytestmark = pytest.mark.e2e  # roslaunches the rviz scene


OUT_OF_SIGHT = (10.0, 1.0, -40.0)  # m, map: under the terrain
POSE_NODE = """
import sys, rospy, tf2_ros
from geometry_msgs.msg import TransformStamped
rospy.init_node("iris_pose", anonymous=True)
t = TransformStamped()
t.header.stamp = rospy.Time.now()
t.header.frame_id, t.child_frame_id = "map", "base_link"
t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = map(float, sys.argv[1:4])
t.transform.rotation.w = 1.0
tf2_ros.StaticTransformBroadcaster().sendTransform(t)
rospy.spin()
"""


def on_line_of_sight(fraction: float) -> Tuple[float, float, float]:
    """The point ``fraction`` of the way from mission.rviz's focal point to its eye (rviz's orbit view: the eye at
    distance d, yaw and pitch from the focal point), m in map: it is drawn at the view's centre."""
    view = yaml.safe_load(rc.CONFIG_PATH.read_text())["Visualization Manager"]["Views"]["Current"]
    focal, d, yaw, pitch = view["Focal Point"], view["Distance"], view["Yaw"], view["Pitch"]
    k = fraction * d
    return (focal["X"] + k * math.cos(yaw) * math.cos(pitch), focal["Y"] + k * math.sin(yaw) * math.cos(pitch),
            focal["Z"] + k * math.sin(pitch))


def _pose(env: Dict[str, str], xyz: Tuple[float, float, float]) -> subprocess.Popen:
    """A node latching map -> base_link at ``xyz`` (a later one replaces it in rviz's static tf)."""
    return subprocess.Popen([sys.executable, "-c", POSE_NODE, *map(str, xyz)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)


def _shot_until(cap: rc.RvizCapture, name: str, done, timeout: float = 60.0) -> Tuple[Path, Dict[str, float]]:
    """Screenshots until ``done(metrics)`` holds (bounded); the last one and its scene_view_metrics."""
    deadline = time.monotonic() + timeout
    while True:
        path = cap.snapshot(name)
        metrics = rc.scene_view_metrics(path)
        if done(metrics) or time.monotonic() > deadline or not cap.alive():
            return path, metrics
        time.sleep(1.0)


def _scene_launch(tmp_path: Path, ns: str) -> RosLaunch:
    """uav_sim_bridge's rviz.launch without rviz, at the root or inside ``<group ns>`` (as a mission.launch ns:=
    puts it), seed 10000."""
    args = ["rviz:=false", "seed:=10000", "cubes:=false"]
    if not ns:
        return RosLaunch(["uav_sim_bridge", "rviz.launch", *args], log_path=tmp_path / "launch.log")
    wrapper = tmp_path / "scene_in_ns.launch"
    includes = "".join(f'<arg name="{a.split(":=")[0]}" value="{a.split(":=")[1]}"/>' for a in args)
    wrapper.write_text(f'<launch><group ns="{ns}"><include file="$(find uav_sim_bridge)/launch/rviz.launch">'
                       f"{includes}</include></group></launch>\n")
    return RosLaunch([str(wrapper)], log_path=tmp_path / "launch.log")


@pytest.mark.parametrize("ns", ["", "m1"])
def test_the_mission_view_shows_the_terrain_and_the_iris(tmp_path: Path, ns: str) -> None:
    """In the root namespace (make demo) and in a mission's (rviz started in it finds its scene and description)."""
    with _scene_launch(tmp_path, ns) as launch:
        assert wait_for_master_topic(launch.env, resolve_in("scene_markers/scene", ns), 60.0), \
            (tmp_path / "launch.log").read_text()[-2000:]
        pose = _pose(launch.env, on_line_of_sight(0.6))  # 9.6 m from the eye
        try:  # headless: the regions measured are those of a 1600 x 1000 screen
            with rc.RvizCapture(tmp_path / "rviz", launch.env, markers=False, settle_s=2.0, headless=True,
                                ns=ns) as cap:
                shot, seen = _shot_until(cap, "iris", lambda m: m.get("terrain", 0) > 0.5
                                         and m.get("dark_at_centre", 0) > 60)
                stop_process(pose)
                pose = _pose(launch.env, OUT_OF_SIGHT)
                away, gone = _shot_until(cap, "away", lambda m: m.get("dark_at_centre", 1e9) < seen["dark_at_centre"]
                                         / 4)
        finally:
            stop_process(pose)
    log = (tmp_path / "rviz" / "rviz.log").read_text()[-2000:]
    assert seen.get("terrain", 0) > 0.5, f"no terrain in the 3D view of {shot}: {seen}; rviz log:\n{log}"
    assert seen["dark_at_centre"] > 60, f"no Iris at the view's centre in {shot}: {seen}; rviz log:\n{log}"
    assert gone["dark_at_centre"] < seen["dark_at_centre"] / 4, \
        f"the dark pixels at the centre stayed when the Iris left ({shot}: {seen}, {away}: {gone})"
    assert gone["terrain"] > 0.5, f"{away}: {gone}"
    assert rc.image_has_content(shot, rc.VIEW_REGION)
