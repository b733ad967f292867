"""drone_ml_main.results.plots: the chapter-6 figures from a small synthetic mission bag written here with rosbag.

The bag holds a few seconds of every topic the figures read (control-node debug messages at 10 Hz with noise, a row
switch and memory / visual guidance frames; cube poses; episode status; FCU and true poses; optionally the camera
images). Each PNG is opened and checked to be a real picture of the expected size with non-uniform content. The
6.10 snapshots and the 6.12 split are checked on a hand-made mission whose reaches and reallocation are known.
"""
import json
import math

import cv2
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.patches import Ellipse


rosbag = pytest.importorskip("rosbag")
import rospy  # noqa: E402
from gazebo_msgs.msg import ModelStates  # noqa: E402
from geometry_msgs.msg import Pose, PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from drone_ml_main.protocol_messages import control_debug, episode_status  # noqa: E402
from drone_ml_main.results import camera_frames, plots  # noqa: E402
from uav_common.sensor_messages import bgr_image, mono8_image  # noqa: E402


TRUE = [(4.0, -6.0), (7.5, -2.0), (11.0, 2.0), (14.5, 6.0), (18.0, 10.0)]
EXPECTED = ["fig6_1_targets_xy.png", "fig6_2_workspace.png", "fig6_3_error.png", "fig6_4_x_command.png",
            "fig6_5_y_yaw_command.png", "fig6_6_z_command.png", "fig6_10_snapshots.png", "fig6_12_error_ellipses.png"]
WINDOW_FIG = "fig6_28_y_yaw_window.png"
NOISE_FIG = "fig6_14_noise_hist.png"


def _debug(t, sigma, rng):
    """One control-node debug record at sim time t (s): scan until 3 s, then chase target 0."""
    k = int(round(t * 10))
    filled = min(5, max(0, k // 3))  # rows fill up one by one
    loc = [[0.0, 0.0]] * 5
    for r in range(filled):
        x, y = TRUE[r]
        loc[r] = [round(x - 0.4 * math.exp(-t / 2.0), 4), round(y + 0.3 * math.sin(t), 4)]
    if t >= 4.0:  # thesis 6.1.4: rows 3 and 4 swap their targets
        loc[3], loc[4] = loc[4], loc[3]
    noise = [round(float(v), 4) for v in rng.normal(0.0, sigma, 2)] if sigma > 0 else [0.0, 0.0]
    uav = [0.3 * t + noise[0], -0.4 * t + noise[1], min(3.5, 1.0 * t)]
    chase = t >= 3.0
    mode = None if not chase else ("memory_yaw" if t < 3.5 else ("visual_far" if t < 4.2 else "visual_near"))
    pid = [round(-2.0 + 0.8 * (t - 3.5), 4), round(1.5 - 0.5 * (t - 3.5), 4), round(6.0 - (t - 3.5), 4)] \
        if chase and t >= 3.5 else None
    return {"t": round(t, 4), "phase": "chase" if chase else ("scan" if t > 1.0 else "reset"),
            "target": 0 if chase else -1, "mode": mode, "targ_LOC": loc, "pixel_coord": [[-1.0, -1.0]] * 5,
            "seen": 2, "seen_xy": [list(TRUE[0]), list(TRUE[1])],
            "cmd": [round(0.5 * math.sin(t), 4), round(0.2 * math.cos(t), 4), round(0.1 * t, 4)],
            "vz_cmd": round(max(-1.0, 3.5 - uav[2]), 4), "h_avg": round(uav[2] + 0.05, 4) if t > 0.5 else None,
            "uav": [round(c, 4) for c in uav], "yaw": round(0.05 * t, 4), "noise": noise, "pid_state": pid}


def _images(k, t):
    """The three camera images of frame k stamped t (s): pixel value k, so a test can tell which frame was taken."""
    rgb = np.full((6, 4, 3), k % 256, dtype=np.uint8)
    mask = np.zeros((6, 4), dtype=np.uint8)
    mask[1:3, 1:3] = 1  # the U-Net mask is 0 / 1
    return {"/depth_camera_frontal/rgb/image_raw": bgr_image(rgb, t, "cam"),
            "/prediction_img": mono8_image(mask, t, "cam"),
            "/contour_img": bgr_image(255 - rgb, t, "cam")}


def write_bag(path, sigma=0.5, duration=6.0, seed=0, images=False, ns=""):
    """A mission bag; ``ns``: the namespace it was flown in (mission.launch ns), all but Gazebo's topic under it."""
    rng = np.random.default_rng(seed)
    with rosbag.Bag(str(path), "w") as plain:
        class _Bag:
            @staticmethod
            def write(topic, msg, t):
                plain.write(topic if not ns or topic.startswith("/gazebo/") else f"/{ns}{topic}", msg, t)

        bag = _Bag()

        def stamp(t):
            return rospy.Time.from_sec(10.0 + t)

        n = int(duration * 50)
        for i in range(n):  # poses at 50 Hz
            t = i / 50.0
            ps = PoseStamped()
            ps.header.stamp = stamp(t)
            ps.header.frame_id = "map"
            ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = 0.3 * t, -0.4 * t, min(3.5, t)
            ps.pose.orientation.w = 1.0
            bag.write("/mavros/local_position/pose", ps, stamp(t))
            od = Odometry()
            od.header.stamp = stamp(t)
            od.header.frame_id = "map"
            od.pose.pose.position.x, od.pose.pose.position.y = 0.3 * t + 0.02, -0.4 * t - 0.02
            od.pose.pose.position.z = min(3.5, t) - 0.03
            od.pose.pose.orientation.w = 1.0
            bag.write("/uav_sim_bridge/ground_truth/odom", od, stamp(t))
        for s in range(int(duration) + 1):  # cube poses at 1 Hz
            ms = ModelStates()
            ms.name = ["iris"] + [f"target_{i}" for i in range(5)]
            for name in ms.name:
                p = Pose()
                if name.startswith("target_"):
                    p.position.x, p.position.y = TRUE[int(name[-1])]
                    p.position.z = 0.5
                p.orientation.w = 1.0
                ms.pose.append(p)
            bag.write("/gazebo/model_states", ms, stamp(float(s)))
        base = {"t_episode": 0.0, "episode": 1, "done_reason": None, "state_cam": [[0.0, 0.0]] * 6}
        status = dict(base, seq=1, action=100, result="reset_done", t=10.5, targets_reached=0,
                      true_targets=[list(p) for p in TRUE])
        bag.write("/RL_episode_status", episode_status(status, stamp(0.5), "map"), stamp(0.5))
        reached = dict(base, seq=2, action=0, result="reached", t=15.5, target=0, targets_reached=1)
        bag.write("/RL_episode_status", episode_status(reached, stamp(5.5), "map"), stamp(5.5))
        for k in range(int(duration * 10)):  # debug at 10 Hz
            t = k / 10.0
            d = _debug(t, sigma, rng)
            d["t"] = round(10.0 + t, 4)
            bag.write("/actuate_RL_choice/debug", control_debug(d, stamp(t), "map"), stamp(t))
            for topic, msg in (_images(k, stamp(t).to_sec()).items() if images else ()):
                bag.write(topic, msg, stamp(t))
    return path


def assert_real_png(path, size=plots.IMAGE_SIZE):
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert img is not None, f"{path} is not a readable image"
    assert (img.shape[1], img.shape[0]) == tuple(size), f"{path.name}: {img.shape[1]}x{img.shape[0]}, want {size}"
    assert float(img.std()) > 15.0, f"{path.name} is (nearly) uniform"
    packed = img.reshape(-1, 3).astype(np.int32)
    colours = np.unique((packed[:, 0] << 16) | (packed[:, 1] << 8) | packed[:, 2]).size
    assert colours > 50, f"{path.name} has only {colours} colours"
    # something drawn in the plot area, not only on the margins: the central region is not blank either
    h, w = img.shape[:2]
    centre = img[h // 4: 3 * h // 4, w // 8: 5 * w // 8]
    assert float(centre.std()) > 10.0, f"{path.name}: the plot area is blank"


@pytest.fixture(scope="module")
def noisy_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("noisy")
    bag = write_bag(d / "mission.bag", sigma=0.5)
    (d / "summary.json").write_text(json.dumps({"noise_sigma": 0.5}))
    files = plots.make_plots(bag)
    return d, files


def test_noisy_bag_gives_every_figure(noisy_run):
    d, files = noisy_run
    out = d / "plots"
    noise_figs = [NOISE_FIG, "fig6_15_noisy_position.png", "fig6_16_noise_ratio.png"]
    assert [p.name for p in files] == EXPECTED + noise_figs
    for name in EXPECTED + noise_figs:
        assert (out / name).is_file()
        assert_real_png(out / name)
    index = json.loads((out / "index.json").read_text())
    assert index["files"] == EXPECTED + noise_figs
    assert {f["figure"] for f in index["figures"]} == {"6.1", "6.2", "6.3", "6.4", "6.5", "6.6", "6.10", "6.12",
                                                     "6.14", "6.15", "6.16"}
    assert index["noise"] is True
    assert index["image_size"] == list(plots.IMAGE_SIZE)
    # 6.10: the first frame (no scan_done in this bag) and the one reach; 6.12: split at the row swap
    assert [(s["panel"], s["t"], s["event"], s["reached"]) for s in index["snapshots"]] == [
        ("a", 10.0, "start", []), ("b", 15.5, "target 1 reached", [1])]
    assert index["located_t"] == pytest.approx(14.0)
    assert index["window"] is None and index["snapshot_frames"] == []
    assert not (out / plots.FRAMES_DIR).exists()


def test_row_switch_is_found_and_matching_follows_the_cubes(noisy_run):
    d, _ = noisy_run
    data = plots.load_bag(d / "mission.bag")
    series = plots.target_series(data, "time")
    # rows 3 and 4 swap at t = 14 s: targets 4 and 5 (indices 3, 4) change rows there
    switched = {(k, a, b) for t, k, a, b in series.switches}
    assert (3, 3, 4) in switched and (4, 4, 3) in switched
    assert all(abs(t - 14.0) < 0.11 for t, _, _, _ in series.switches)
    # per-time matching keeps the error small through the swap; the end matching does not before it
    last = series.t.size - 1
    assert np.nanmax(np.abs(series.error[last])) < 0.5
    end = plots.target_series(data, "end")
    before = np.flatnonzero((end.t > 12.0) & (end.t < 13.9))
    assert np.nanmax(np.abs(end.error[before, 3])) > 2.0
    assert series.end_rows == [0, 1, 2, 4, 3]


def test_noise_free_bag_has_no_histogram(tmp_path):
    bag = write_bag(tmp_path / "mission.bag", sigma=0.0, duration=3.0)
    out = tmp_path / "figs"
    (out).mkdir()
    (out / NOISE_FIG).write_bytes(b"stale")  # an older noisy run's histogram must go, and its window figure
    (out / WINDOW_FIG).write_bytes(b"stale")
    assert plots.main([str(bag), "--out", str(out)]) == 0
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == sorted(EXPECTED)
    for name in EXPECTED:
        assert_real_png(out / name)
    assert json.loads((out / "index.json").read_text())["noise"] is False


def test_missing_and_empty_bags_are_clear_errors(tmp_path, capsys):
    assert plots.main([str(tmp_path / "nope.bag")]) == 1
    assert "no mission bag" in capsys.readouterr().err
    (tmp_path / "zero.bag").write_bytes(b"")
    assert plots.main([str(tmp_path / "zero.bag")]) == 1
    assert "empty" in capsys.readouterr().err
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all")
    assert plots.main([str(tmp_path / "junk.bag")]) == 1
    assert "rosbag" in capsys.readouterr().err
    with rosbag.Bag(str(tmp_path / "nodebug.bag"), "w") as bag:
        bag.write("/RL_choice_dummy", String(data="x"), rospy.Time.from_sec(1.0))
    with pytest.raises(ValueError, match="no /actuate_RL_choice/debug"):
        plots.make_plots(tmp_path / "nodebug.bag")
    assert plots.main([]) == 2


def test_a_bag_of_a_mission_in_a_namespace_reads_as_the_root_ones(tmp_path):
    """mission.launch ns:=m1 records /m1/actuate_RL_choice/debug, ...: the plots find the mission's namespace in
    the bag and read the same data, images included; a bag of two missions is refused, naming both."""
    root = plots.load_bag(write_bag(tmp_path / "root.bag", sigma=0.3, duration=3.0, images=True))
    inside = write_bag(tmp_path / "m1.bag", sigma=0.3, duration=3.0, images=True, ns="m1")
    data = plots.load_bag(inside)
    assert data.debug == root.debug and data.status == root.status and len(data.debug) == 30
    assert np.array_equal(data.pose_xyz, root.pose_xyz) and np.array_equal(data.truth_xyz, root.truth_xyz)
    with rosbag.Bag(str(inside)) as bag:
        assert camera_frames.image_topics_in(bag) == camera_frames.image_topics("m1")
    assert camera_frames.image_topics("m1")["mask"] == "/m1/prediction_img"
    assert len(camera_frames.save_frames(inside, [11.0], ["a"], tmp_path / "frames")) == 3
    with rosbag.Bag(str(tmp_path / "two.bag"), "w") as bag:
        for ns in ("m1", "m2"):
            bag.write(f"/{ns}/actuate_RL_choice/debug", control_debug(_debug(0.0, 0.0, None), rospy.Time(1), "map"))
    with pytest.raises(ValueError, match="more than one namespace: /m1, /m2"):
        plots.load_bag(tmp_path / "two.bag")


def test_memory_yaw_error_and_normal_curve():
    data = plots.MissionData(bag=None, debug=[
        {"t": 0.0, "mode": "memory_yaw", "target": 0, "targ_LOC": [[0.0, 5.0]] + [[0.0, 0.0]] * 4,
         "uav": [0.0, 0.0, 3.0], "yaw": 0.0},
        {"t": 0.1, "mode": "visual_near", "target": 0, "targ_LOC": [[0.0, 5.0]], "uav": [0, 0, 3], "yaw": 0.0}],
        pose_t=np.zeros(0), pose_xyz=np.zeros((0, 3)), truth_t=np.zeros(0), truth_xyz=np.zeros((0, 3)),
        targets_t=np.zeros(0), targets_xy=np.zeros((0, 5, 2)), status=[])
    err = plots.memory_yaw_error(data)
    assert err[0] == pytest.approx(math.pi / 2) and math.isnan(err[1])
    # the % curve integrates to 100 % over the bins
    xs = np.linspace(-5, 5, 2001)
    total = np.trapz(plots.normal_percent(xs, 0.7, 0.1), xs) / 0.1
    assert total == pytest.approx(100.0, rel=1e-3)


# --- 6.28: the y / yaw window -------------------------------------------------------------------------------------


def test_window_writes_figure_6_28(tmp_path):
    bag = write_bag(tmp_path / "mission.bag", sigma=0.0, duration=6.0)
    out = tmp_path / "figs"
    assert plots.main([str(bag), "--out", str(out), "--window", "12, 14.5"]) == 0
    assert_real_png(out / WINDOW_FIG)
    index = json.loads((out / "index.json").read_text())
    assert index["window"] == [12.0, 14.5]
    assert index["files"] == EXPECTED + [WINDOW_FIG]
    assert {"figure": "6.28", "file": WINDOW_FIG, "title": "y and yaw rate commands over a time window"} \
        in index["figures"]
    # the window's data: only its frames and statuses
    data = plots.load_bag(bag)
    part = plots.window_data(data, 12.0, 14.5)
    assert part.debug_t[0] == pytest.approx(12.0) and part.debug_t[-1] == pytest.approx(14.5)
    assert len(part.debug) == 26 and part.status == []


@pytest.mark.parametrize("text,reason", [
    ("100", "two numbers"), ("a,b", "two numbers"), ("1,2,3", "two numbers"), ("", "two numbers"),
    ("nan,3", "two numbers"), ("120,100", "T1 must be after T0"), ("5,5", "T1 must be after T0"),
])
def test_window_that_is_not_t0_t1_is_refused(text, reason, tmp_path, capsys):
    with pytest.raises(ValueError, match=reason):
        plots.parse_window(text)
    with pytest.raises(SystemExit) as exit_info:  # argparse: a bad argument, before the bag is read
        plots.main([str(tmp_path / "nope.bag"), "--window", text])
    assert exit_info.value.code == 2
    assert reason in capsys.readouterr().err


@pytest.mark.parametrize("window,reason", [
    ("0,12", "outside the run: its frames span 10.0 s to 12.9 s"), ("11,20", "outside the run"),
    ("11.01,11.05", "fewer than two frames"),
])
def test_window_outside_the_run_is_refused(window, reason, tmp_path, capsys):
    bag = write_bag(tmp_path / "mission.bag", sigma=0.0, duration=3.0)
    assert plots.main([str(bag), "--out", str(tmp_path / "figs"), "--window", window]) == 1
    assert reason in capsys.readouterr().err
    assert not (tmp_path / "figs").exists()  # refused before anything is written
    with pytest.raises(ValueError, match="T1 must be after T0"):
        plots.make_plots(bag, tmp_path / "figs", window=(12.0, 11.0))


# --- 6.10 and 6.12 on a hand-made mission ---------------------------------------------------------------------


ERR_0 = [(0.2, 0.1), (0.6, -0.2), (-0.1, 0.3), (0.4, 0.0), (0.0, -0.25),  # target 1's error before the swap ...
         (0.05, -0.1), (0.02, 0.08), (-0.04, 0.0), (0.0, 0.03), (0.01, 0.02)]  # ... and from it on
ERR_1 = [(0.3, 0.5)] * 5 + [(-0.1, 0.0)] * 5
SWAP_T = 5.0  # s: rows 0 and 1 exchange targets 1 and 2 here (thesis 6.1.4)


def _mission():
    """Ten frames at 1 Hz: row 4 fills at 1 s, rows 0 and 1 swap their targets at SWAP_T; scan done at 2 s, row 1
    (target 1 since the swap) reached at 6 s, row 0 (target 2) at 8 s."""
    debug = []
    for i in range(10):
        est = [np.add(TRUE[0], ERR_0[i]), np.add(TRUE[1], ERR_1[i])] + [np.array(p) for p in TRUE[2:]]
        rows = [est[0], est[1]] if i < SWAP_T else [est[1], est[0]]
        rows += [est[2], est[3], est[4] if i >= 1 else np.zeros(2)]
        debug.append({"t": float(i), "phase": "chase", "targ_LOC": [list(r) for r in rows],
                      "uav": [0.5 * i, -0.5 * i, 3.5], "yaw": 0.1 * i})
    truth_t = np.arange(0.0, 9.01, 0.5)
    status = [{"t": 0.0, "result": "reset_done"}, {"t": 2.0, "result": "scan_done"},
              {"t": 6.0, "result": "reached", "target": 1}, {"t": 8.0, "result": "reached", "target": 0}]
    return plots.MissionData(
        bag=None, debug=debug, pose_t=truth_t, pose_xyz=np.c_[0.5 * truth_t, -0.5 * truth_t, 3.5 + 0 * truth_t],
        truth_t=truth_t, truth_xyz=np.c_[0.5 * truth_t, -0.5 * truth_t, 3.5 + 0 * truth_t],
        targets_t=np.zeros(1), targets_xy=np.array([TRUE], dtype=float), status=status)


def test_error_ellipses_split_at_the_last_reallocation(tmp_path):
    data = _mission()
    series = plots.target_series(data, "time")
    assert {(t, k) for t, k, _, _ in series.switches} == {(SWAP_T, 0), (SWAP_T, 1)}
    assert series.located_t[4] == 1.0  # the last target's first row came before the swap
    assert plots.located_time(series) == SWAP_T
    before, after = series.t < SWAP_T, series.t >= SWAP_T
    for frames, lo, hi in ((before, 0, 5), (after, 5, 10)):
        centres, semi = plots.max_errors(series, frames)
        np.testing.assert_allclose(centres, TRUE)
        np.testing.assert_allclose(semi[0], np.abs(ERR_0[lo:hi]).max(axis=0), atol=1e-9)
        np.testing.assert_allclose(semi[1], np.abs(ERR_1[lo:hi]).max(axis=0), atol=1e-9)
        np.testing.assert_allclose(semi[2:], 0.0, atol=1e-9)
    np.testing.assert_allclose(plots.max_errors(series, before)[1][0], [0.6, 0.3], atol=1e-9)
    np.testing.assert_allclose(plots.max_errors(series, after)[1][0], [0.05, 0.1], atol=1e-9)
    # the ellipses drawn are those: full widths 2 * max |error x|, heights 2 * max |error y| (at least 0.02 m)
    fig, ax = plt.subplots()
    plots._draw_error_ellipses(ax, series, before)
    sizes = [(p.width, p.height) for p in ax.patches if isinstance(p, Ellipse)]
    plt.close(fig)
    assert sizes[:2] == [pytest.approx((1.2, 0.6)), pytest.approx((0.6, 1.0))]
    assert_real_png(plots.plot_error_ellipses(data, series, tmp_path, plots._defaults()))


def test_snapshots_are_the_scan_end_and_the_reaches(tmp_path):
    data = _mission()
    series = plots.target_series(data, "time")
    shots = plots.snapshots(data, series)
    reach_times = [s["t"] for s in data.status if s["result"] == "reached"]
    assert [s.t for s in shots] == [2.0] + reach_times
    # the reached row is the target it held then: row 1 held target 1 after the swap
    assert [(s.event, s.reached) for s in shots] == [("start", ()), ("target 1 reached", (0,)),
                                                    ("target 2 reached", (0, 1))]
    assert_real_png(plots.plot_snapshots(data, series, tmp_path, plots._defaults(), shots))
    # without a scan_done the start is the first frame; a reset starts the reached cubes anew
    data.status = [s for s in data.status if s["result"] != "scan_done"] + [{"t": 8.5, "result": "reset_done"},
                                                                           {"t": 9.0, "result": "reached",
                                                                            "target": 0}]
    shots = plots.snapshots(data, series)
    assert [s.t for s in shots] == [0.0, 6.0, 8.0, 9.0]
    assert shots[-1].reached == (1,)
    assert plots.panel_names(28)[:3] == ["a", "b", "c"] and plots.panel_names(28)[-2:] == ["27", "28"]


def test_bag_with_images_gives_the_snapshot_frames(tmp_path):
    bag = write_bag(tmp_path / "mission.bag", sigma=0.0, duration=6.0, images=True)
    out = tmp_path / "plots"
    (out / plots.FRAMES_DIR).mkdir(parents=True)
    (out / plots.FRAMES_DIR / "z_rgb.png").write_bytes(b"stale")  # an older run's frame must go
    plots.make_plots(bag, out)
    index = json.loads((out / "index.json").read_text())
    frames = sorted(p.name for p in (out / plots.FRAMES_DIR).iterdir())
    assert frames == sorted(f"{panel}_{kind}.png" for panel in "ab" for kind in camera_frames.IMAGE_KINDS)
    assert sorted(index["snapshot_frames"]) == sorted(f"{plots.FRAMES_DIR}/{name}" for name in frames)
    # each is the last frame stamped at or before its snapshot: the first frame (k = 0) and the reach at 15.5 s
    stamps = [rospy.Time.from_sec(10.0 + k / 10.0).to_sec() for k in range(60)]
    last = max(k for k, t in enumerate(stamps) if t <= 15.5)
    for panel, k in (("a", 0), ("b", last)):
        rgb = cv2.imread(str(out / plots.FRAMES_DIR / f"{panel}_rgb.png"), cv2.IMREAD_COLOR)
        contour = cv2.imread(str(out / plots.FRAMES_DIR / f"{panel}_contour.png"), cv2.IMREAD_COLOR)
        mask = cv2.imread(str(out / plots.FRAMES_DIR / f"{panel}_mask.png"), cv2.IMREAD_GRAYSCALE)
        assert rgb.shape == (6, 4, 3) and np.all(rgb == k) and np.all(contour == 255 - k)
        assert set(np.unique(mask)) == {0, 255} and np.all(mask[1:3, 1:3] == 255)
    # a bag without images leaves no frames behind
    plain = write_bag(tmp_path / "plain.bag", sigma=0.0, duration=1.0)
    assert camera_frames.save_frames(plain, [10.0, 15.5], ["a", "b"], out / plots.FRAMES_DIR) == []
    assert not (out / plots.FRAMES_DIR).exists()
    with pytest.raises(ValueError, match="2 names for 1 moments"):
        camera_frames.save_frames(plain, [10.0], ["a", "b"], out / plots.FRAMES_DIR)
