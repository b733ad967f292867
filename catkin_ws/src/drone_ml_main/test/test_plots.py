"""drone_ml_main.results.plots: the chapter-6 figures from a small synthetic mission bag written here with rosbag.

The bag holds a few seconds of every topic the figures read (control-node debug messages at 10 Hz with noise, a row
switch and memory / visual guidance frames; cube poses; episode status; FCU and true poses). Each PNG is opened and
checked to be a real picture of the expected size with non-uniform content.
"""
import json
import math

import cv2
import numpy as np
import pytest


rosbag = pytest.importorskip("rosbag")
import rospy  # noqa: E402
from gazebo_msgs.msg import ModelStates  # noqa: E402
from geometry_msgs.msg import Pose, PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from drone_ml_main.protocol_messages import control_debug, episode_status  # noqa: E402
from drone_ml_main.results import plots  # noqa: E402


TRUE = [(4.0, -6.0), (7.5, -2.0), (11.0, 2.0), (14.5, 6.0), (18.0, 10.0)]
EXPECTED = ["fig6_1_targets_xy.png", "fig6_2_workspace.png", "fig6_3_error.png", "fig6_4_x_command.png",
            "fig6_5_y_yaw_command.png", "fig6_6_z_command.png"]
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


def write_bag(path, sigma=0.5, duration=6.0, seed=0):
    rng = np.random.default_rng(seed)
    with rosbag.Bag(str(path), "w") as bag:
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
    assert {f["figure"] for f in index["figures"]} == {"6.1", "6.2", "6.3", "6.4", "6.5", "6.6", "6.14", "6.15",
                                                     "6.16"}
    assert index["noise"] is True
    assert index["image_size"] == list(plots.IMAGE_SIZE)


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
    (out / NOISE_FIG).write_bytes(b"stale")  # an older noisy run's histogram must go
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
