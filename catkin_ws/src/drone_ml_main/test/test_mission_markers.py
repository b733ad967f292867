"""mission_markers' pure marker / path functions, and the rviz side they feed (mission.rviz, rviz_capture checks).

No ROS master: only message classes are built.
"""
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from geometry_msgs.msg import Pose
from visualization_msgs.msg import Marker

from drone_ml_main.results import markers as mm
from drone_ml_main.results import rviz_capture as rc


TRUE = {0: (4.0, -6.0, 0.6), 1: (7.5, -2.0, 0.55), 2: (11.0, 2.0, 0.5), 3: (14.5, 6.0, 0.5), 4: (18.0, 10.0, 0.5)}


def _by_ns(arr, ns):
    return {m.id: m for m in arr.markers if m.ns == ns and m.action == Marker.ADD}


def test_markers_per_row_and_per_cube_with_target_colours():
    # rows 3 and 4 hold targets 5 and 4 (the 6.1.4 switch), row 2 is empty
    loc = [[4.1, -5.9], [7.4, -2.1], [0.0, 0.0], [18.1, 9.8], [14.4, 6.1]]
    arr = mm.build_markers(loc, TRUE, chosen=1, uav=[1.0, 2.0, 3.5])
    assert arr.markers[0].action == Marker.DELETEALL
    cubes = _by_ns(arr, mm.NS_TRUE)
    assert sorted(cubes) == [0, 1, 2, 3, 4]
    for k, m in cubes.items():
        assert m.type == Marker.CUBE and m.header.frame_id == "map"
        assert (m.scale.x, m.scale.y, m.scale.z) == (1.0, 1.0, 1.0)
        assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == TRUE[k]
        assert (m.color.r, m.color.g, m.color.b) == pytest.approx(mm.TARGET_RGB[k])
        assert 0.0 < m.color.a < 1.0
    spheres = _by_ns(arr, mm.NS_ROWS)
    assert sorted(spheres) == [0, 1, 3, 4]  # no sphere for the empty row
    expected_target = {0: 0, 1: 1, 3: 4, 4: 3}
    for row, m in spheres.items():
        k = expected_target[row]
        assert m.type == Marker.SPHERE
        assert (m.color.r, m.color.g, m.color.b) == pytest.approx(mm.TARGET_RGB[k])
        assert (m.pose.position.x, m.pose.position.y) == (loc[row][0], loc[row][1])
        assert m.pose.position.z == pytest.approx(TRUE[k][2])
    assert spheres[1].scale.x > spheres[0].scale.x  # the chosen row is larger
    texts = _by_ns(arr, mm.NS_TEXT)
    assert sorted(texts) == [0, 1, 3, 4]
    assert texts[3].type == Marker.TEXT_VIEW_FACING and texts[3].text.startswith("row 3: T5")
    assert "(chosen)" in texts[1].text and "(7.40, -2.10)" in texts[1].text
    assert texts[3].pose.position.z > spheres[3].pose.position.z
    uav = _by_ns(arr, mm.NS_UAV)
    assert list(uav) == [0] and (uav[0].pose.position.x, uav[0].pose.position.z) == (1.0, 3.5)
    # ids unique per namespace (rviz replaces by (ns, id))
    keys = [(m.ns, m.id) for m in arr.markers if m.action == Marker.ADD]
    assert len(keys) == len(set(keys))


def test_markers_without_truth_or_rows():
    arr = mm.build_markers(None, None)
    assert len(arr.markers) == 1 and arr.markers[0].action == Marker.DELETEALL
    arr = mm.build_markers([[1.0, 2.0], [0.0, 0.0], [100.0, 100.0]], {})
    spheres = _by_ns(arr, mm.NS_ROWS)
    assert list(spheres) == [0]  # the reached flag [100, 100] is no position
    assert (spheres[0].color.r, spheres[0].color.g, spheres[0].color.b) == pytest.approx(mm.TARGET_RGB[0])
    assert spheres[0].pose.position.z == pytest.approx(0.5)
    arr = mm.build_markers([[1.0, 2.0]], {}, uav=[float("nan"), 0.0, 1.0])
    assert not _by_ns(arr, mm.NS_UAV)


def test_true_targets_from_model_states():
    poses = []
    for x in (1.0, 2.0, 3.0, 4.0):
        p = Pose()
        p.position.x, p.position.y, p.position.z = x, -x, 0.5
        poses.append(p)
    names = ["iris", "target_1", "target_x", "target_0"]
    assert mm.true_targets_from_model_states(names, poses) == {1: (2.0, -2.0, 0.5), 0: (4.0, -4.0, 0.5)}


def test_path_decimator_and_path():
    dec = mm.PathDecimator(min_dist=0.5, max_dt=1.0, max_poses=10)
    kept = [dec.add(0.1 * i, 0.01 * i, 0.0, 3.0) for i in range(30)]  # 1 cm per 0.1 s: time-based keeps
    assert sum(kept) == 3 and kept[0]
    assert dec.add(3.0, 5.0, 0.0, 3.0)  # a jump is kept at once
    assert not dec.add(3.05, 5.1, 0.0, 3.0)
    for i in range(40):
        dec.add(4.0 + i, float(i), 0.0, 3.0)
    assert len(dec.points) <= 10 and dec.points[-1][1] == 39.0 and dec.points[0][0] == 0.0
    dec.add(1.0, 0.0, 0.0, 0.0)  # sim time going back (a new run): the path starts again
    assert len(dec.points) == 1
    path = mm.build_path([(0.0, 0, 0, 0), (1.5, 1, 2, 3)], frame_id="map")
    assert path.header.frame_id == "map" and len(path.poses) == 2
    assert path.poses[1].header.stamp.to_sec() == pytest.approx(1.5)
    assert (path.poses[1].pose.position.x, path.poses[1].pose.position.z) == (1.0, 3.0)
    with pytest.raises(ValueError):
        mm.PathDecimator(max_poses=1)


def test_target_colours_match_the_plots():
    import matplotlib.colors as mcolors

    from drone_ml_main.results import plots

    for k, name in enumerate(plots.TARGET_COLOURS):
        r, g, b = mcolors.to_rgb(name)
        # same hue family: the dominant channel(s) agree (green is drawn darker in rviz)
        assert np.argmax([r, g, b]) == np.argmax(mm.TARGET_RGB[k]) or max(r, g, b) == 0.0
    assert mm.target_colour(7)[:3] == mm.UNMATCHED_RGB


# --- the rviz config and the capture helpers --------------------------------------------------------------


def test_mission_rviz_config():
    cfg = yaml.safe_load(rc.CONFIG_PATH.read_text())
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "map"
    displays = {d["Name"]: d for d in vm["Displays"]}
    by_class = {}
    for d in vm["Displays"]:
        by_class.setdefault(d["Class"], []).append(d)
    images = [(d["Name"], d["Image Topic"]) for d in by_class["rviz/Image"]]
    assert images == list(rc.IMAGE_DISPLAYS)
    assert {d["Topic"] for d in by_class["rviz/PointCloud2"]} == {"depth_camera_frontal/depth/points",
                                                                 "depth_camera_downward/depth/points"}
    assert all(not d["Unreliable"] for d in by_class["rviz/PointCloud2"])  # rospy publishers are TCP only
    assert by_class["rviz/MarkerArray"][0]["Marker Topic"] == "mission_markers"
    # the demo's view shows the drone (the Iris URDF the simulator launch loads) and the terrain and trees
    assert [d["Robot Description"] for d in by_class["rviz/RobotModel"]] == ["robot_description"]
    assert "scene_markers/scene" in [d["Marker Topic"] for d in by_class["rviz/MarkerArray"]]
    assert by_class["rviz/Path"][0]["Topic"] == "mission_path"
    assert by_class["rviz/TF"][0]["Frames"]["All Enabled"] is True
    assert all(d["Enabled"] for d in displays.values())
    assert cfg["Preferences"]["PromptSaveOnExit"] is False
    geom = cfg["Window Geometry"]
    assert (geom["Width"], geom["Height"]) == rc.WINDOW_SIZE
    # the docked layout is the generated one (so renaming a display means regenerating it)
    assert geom["QMainWindow State"] == rc.window_state_hex()
    state = bytes.fromhex(geom["QMainWindow State"])
    for name, _ in rc.IMAGE_DISPLAYS:
        assert name.encode("utf-16-be") in state


@pytest.mark.parametrize("config", [rc.CONFIG_PATH, rc.PACKAGE_DIR.parent / "uav_sim_bridge" / "config" /
                                    "scene.rviz"])
def test_rviz_configs_name_every_topic_relative_so_rviz_in_a_namespace_shows_that_mission(config):
    topics = [(d["Name"], d[key]) for d in yaml.safe_load(config.read_text())["Visualization Manager"]["Displays"]
              for key in ("Topic", "Marker Topic", "Image Topic") if key in d]
    assert topics and all(not t.startswith("/") for _, t in topics), topics


def test_rviz_starts_in_the_missions_namespace(tmp_path):
    shell = {"ROS_NAMESPACE": "/x"}
    assert rc.RvizCapture(tmp_path, env=shell, ns="/m1/")._child_env()["ROS_NAMESPACE"] == "/m1"
    assert "ROS_NAMESPACE" not in rc.RvizCapture(tmp_path, env=shell, ns="")._child_env()  # "": the root
    assert rc.RvizCapture(tmp_path, env=shell)._child_env()["ROS_NAMESPACE"] == "/x"  # None: as the shell says


def test_window_state_layout_bytes():
    state = bytes.fromhex(rc.window_state_hex())
    assert state[:8] == bytes.fromhex("000000ff00000000") and state[8] == 0xFD
    assert int.from_bytes(state[9:13], "big") == 2  # left and bottom docks


def test_image_has_content(tmp_path):
    uniform = np.full((100, 120, 3), 40, np.uint8)
    cv2.imwrite(str(tmp_path / "uniform.png"), uniform)
    assert not rc.image_has_content(tmp_path / "uniform.png")
    black = np.zeros((100, 120, 3), np.uint8)
    cv2.imwrite(str(tmp_path / "black.png"), black)
    assert not rc.image_has_content(tmp_path / "black.png")
    noise = np.random.default_rng(0).integers(0, 256, (100, 120, 3), dtype=np.uint8)
    cv2.imwrite(str(tmp_path / "noise.png"), noise)
    assert rc.image_has_content(tmp_path / "noise.png")
    half = uniform.copy()
    half[:, 60:] = noise[:, 60:]
    cv2.imwrite(str(tmp_path / "half.png"), half)
    assert rc.image_has_content(tmp_path / "half.png", region=(0.5, 0.0, 1.0, 1.0))
    assert not rc.image_has_content(tmp_path / "half.png", region=(0.0, 0.0, 0.45, 1.0))
    assert not rc.image_has_content(tmp_path / "missing.png")


def _screen(camera, mask):
    """A fake 1600 x 1000 mission.rviz screenshot: grey UI, the given content in the camera and mask panels."""
    img = np.full((1000, 1600, 3), 230, np.uint8)
    img[60:500, 300:1500] = np.random.default_rng(1).integers(0, 256, (440, 1200, 3), dtype=np.uint8)  # "3D view"
    regions = rc.panel_regions()
    for name, content in (("Frontal camera", camera), ("U-Net prediction_img", mask)):
        x0, y0, x1, y1 = regions[name]
        y0p, y1p, x0p, x1p = int(y0 * 1000), int(y1 * 1000), int(x0 * 1600), int(x1 * 1600)
        img[y0p:y1p, x0p:x1p] = cv2.resize(content, (x1p - x0p, y1p - y0p), interpolation=cv2.INTER_NEAREST)
    return img


def test_camera_panels_have_content_rejects_no_image(tmp_path):
    grass = np.zeros((168, 112, 3), np.uint8)
    grass[:] = (40, 140, 60)  # BGR green
    grass[60:90, 30:60] = (0, 0, 200)  # a red cube
    mask = np.zeros((168, 112, 3), np.uint8)
    mask[60:90, 30:60] = 255
    no_image = np.full((168, 112, 3), 255, np.uint8)
    cv2.putText(no_image, "No Image", (5, 90), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 2)
    cv2.imwrite(str(tmp_path / "good.png"), _screen(grass, mask))
    cv2.imwrite(str(tmp_path / "none.png"), _screen(no_image, no_image))
    nocube = grass.copy()
    nocube[60:90, 30:60] = (40, 140, 60)
    cv2.imwrite(str(tmp_path / "nocube.png"), _screen(nocube, np.zeros_like(mask)))
    assert rc.camera_panels_have_content(tmp_path / "good.png") == {"Frontal camera": True,
                                                                     "U-Net prediction_img": True}
    assert rc.camera_panels_have_content(tmp_path / "none.png") == {"Frontal camera": False,
                                                                     "U-Net prediction_img": False}
    assert rc.camera_panels_have_content(tmp_path / "nocube.png") == {"Frontal camera": False,
                                                                       "U-Net prediction_img": False}
    assert rc.camera_panels_have_content(tmp_path / "nocube.png", need_cubes=False) == {
        "Frontal camera": True, "U-Net prediction_img": True}
    assert rc.main(["check", str(tmp_path / "good.png")]) == 0
    assert rc.main(["check", str(tmp_path / "none.png")]) == 1


def test_free_display_is_free():
    n = rc.free_display()
    assert n >= 90
    assert not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists()
