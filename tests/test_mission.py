"""End-to-end missions (thesis 6.1, 6.2): simulator + U-Net + allocation + guidance + policy, against goldens.

Each case is one headless `agri_uav/mission.py` run with its own ROS master (lockstep, as fast as the CPU allows);
the cases and their recorded results are agri_uav/goldens.py's and tests/goldens/.
"""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from launch_dump import launch_params

from agri_uav import goldens
from agri_uav import mission as mission_tool


ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.e2e
@pytest.mark.parametrize("name", list(goldens.CASES))
def test_golden_mission_flies_as_recorded(tmp_path: Path, name: str) -> None:
    """Each golden case (thesis 6.1 and 6.2: the vineyard row, scattered targets, position noise 0.7 m, GPS noise,
    the RL policy) reaches all five targets once, and flies, to the last digit, the summary and the debug stream
    it was recorded with (`make goldens`): lockstep makes a mission independent of the wall clock and the load."""
    got = goldens.fly(name, tmp_path / "mission")
    log = tmp_path / "mission" / "launch.log"
    assert got is not None, f"no summary; launch log tail:\n{log.read_text()[-3000:] if log.exists() else ''}"
    s = got["summary"]
    shown = json.dumps({k: s[k] for k in ("success", "targets_reached", "revisits", "done_reason",
                                          "localization_error_m", "mission_time_s")})
    assert s["success"] and s["targets_reached"] == 5 and s["revisits"] == 0, shown
    assert s["seed_range"] == "evaluation" and s["schema_version"] == 2, shown
    assert s["lockstep_pipeline"] is ("--lockstep-pipeline" in goldens.CASES[name]), shown
    assert s["fallbacks"] and not any(s["fallbacks"].values()), f"bounded waits ran out: {s['fallbacks']}"
    assert all(t["reach_error_m"] is not None and t["reach_error_m"] < 0.3 for t in s["per_target"]), s["per_target"]
    if "--sigma" not in goldens.CASES[name] and "--gps-noise" not in goldens.CASES[name]:
        assert s["localization_error_m"]["mean"] <= 0.3, shown
    # where the CPU went (a wall-clock figure, so not in the golden): every node of the launch was read
    cpu = json.loads((tmp_path / "mission" / "summary.json").read_text())["cpu_ms_per_sim_s"]
    for node in ("uav_sim_bridge", "actuate_RL_choice", "iris_follow_targets", "mission_bag", "rosmaster"):
        assert node in cpu and cpu[node] >= 0, (node, cpu)
    assert cpu["uav_sim_bridge"] > 0 and cpu["actuate_RL_choice"] > 0, cpu
    diff = goldens.differences(goldens.load(name), got)
    assert not diff, f"{name} no longer flies as recorded (make goldens if that is meant):\n" + "\n".join(diff)


@pytest.mark.e2e
def test_a_mission_in_a_namespace_flies_as_its_golden(tmp_path: Path) -> None:
    """mission.launch ns:=m1 (nodes, topics and the parameter catalogue under /m1): the same mission, to the last
    digit, as the golden one flown in the root namespace. Nothing of it depends on living at the root."""
    got = goldens.fly("vineyard_row-10000", tmp_path / "mission", ns="m1")
    log = tmp_path / "mission" / "launch.log"
    assert got is not None, f"no summary; launch log tail:\n{log.read_text()[-3000:] if log.exists() else ''}"
    assert got["debug_stream"]["messages"] > 100, got["debug_stream"]  # the bag's topics are under /m1
    diff = goldens.differences(goldens.load("vineyard_row-10000"), got)
    assert not diff, "the mission in /m1 differs from the root one:\n" + "\n".join(diff)
    from drone_ml_main.results import plots  # the figures find /m1 in the bag

    data = plots.load_bag(tmp_path / "mission" / "mission.bag")
    assert len(data.debug) >= got["debug_stream"]["messages"] and len(data.pose_t) > 100 and data.status


def test_bad_arguments_stop_before_anything_starts(capsys: pytest.CaptureFixture) -> None:
    for argv in (["--scenario", "moon"], ["--policy", "random"], ["--sigma", "-1"]):
        with pytest.raises(SystemExit) as exc:
            mission_tool.parse(argv)
        assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "unknown SCENARIO 'moon'" in err and "unknown POLICY 'random'" in err and "SIGMA must be >= 0" in err


def test_the_mission_takes_every_shipped_agent_as_a_policy() -> None:
    from drone_ml_main.rl import policies

    assert mission_tool.AGENT_POLICIES is policies.AGENT_POLICIES  # one home: rl.names, which needs no torch
    assert set(policies.KNOWN_POLICIES) | {"waypoint"} == set(mission_tool.POLICIES)
    assert mission_tool.parse(["--policy", "dqn_thesis_ros"]).policy == "dqn_thesis_ros"


def test_the_missions_namespace_is_its_launch_files_ns_argument() -> None:
    """--rviz waits for the debug stream and starts rviz in that namespace (mission.rviz's topics are relative)."""
    assert mission_tool.launch_ns([]) == "" and mission_tool.launch_ns(["sim_prefix:=x"]) == ""
    assert mission_tool.launch_ns(["ns:=/m1/", "seed:=3"]) == "m1"
    assert mission_tool.launch_ns(["ns:=m1", "ns:=m2"]) == "m2"  # roslaunch takes the last one too


IMAGE_TOPICS = ("/depth_camera_frontal/rgb/image_raw", "/prediction_img", "/contour_img")


class _Launched(Exception):
    """Raised by the stand-in RosLaunch with the arguments agri_uav/mission.py gave it."""


@pytest.mark.e2e
def test_record_images_reaches_the_bag_topic_list(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture) -> None:
    """`--record-images` (make mission RECORD_IMAGES=1) sets mission.launch's record_images, which adds the frontal
    image, the U-Net mask and the contour image to the recorder's topics; off, the recorder is as it was."""
    def launch(args, log_path, ros_home=None, events_path=None):
        raise _Launched(args)

    monkeypatch.setattr(mission_tool, "RosLaunch", launch)
    for flags, value in (([], "false"), (["--record-images"], "true")):
        with pytest.raises(_Launched) as launched:
            mission_tool.fly(mission_tool.parse(["--out", str(tmp_path)] + flags), tmp_path)
        assert f"record_images:={value}" in launched.value.args[0]
    launch_file = ROOT / "catkin_ws" / "src" / "drone_ml_main" / "launch" / "mission.launch"
    for value in ("false", "true"):
        cmd = subprocess.run(["roslaunch", "--args", "mission_bag", str(launch_file), f"record_images:={value}"],
                             capture_output=True, text=True, timeout=60, check=True).stdout.split()
        assert "/actuate_RL_choice/debug" in cmd and "/gazebo/model_states" in cmd
        assert all((topic in cmd) == (value == "true") for topic in IMAGE_TOPICS), cmd
    with pytest.raises(SystemExit) as exc:  # the waypoint mission has no control node, so no U-Net images
        mission_tool.parse(["--policy", "waypoint", "--record-images"])
    assert exc.value.code == 2 and "--record-images needs the control node" in capsys.readouterr().err


@pytest.mark.e2e
def test_lockstep_pipeline_reaches_the_simulator(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture) -> None:
    """`--lockstep-pipeline` (make mission PIPELINE=1) sets mission.launch's lockstep_pipeline, which becomes the
    simulator's ~lockstep_pipeline; without it the simulator runs plain lockstep. The waypoint mission, which has no
    control node answering frames, refuses it before anything starts."""
    def launch(args, log_path, ros_home=None, events_path=None):
        raise _Launched(args)

    monkeypatch.setattr(mission_tool, "RosLaunch", launch)
    launch_file = ROOT / "catkin_ws" / "src" / "drone_ml_main" / "launch" / "mission.launch"
    for flags, value in (([], "false"), (["--lockstep-pipeline"], "true")):
        with pytest.raises(_Launched) as launched:
            mission_tool.fly(mission_tool.parse(["--out", str(tmp_path)] + flags), tmp_path)
        launch_args = [a for a in launched.value.args[0] if a.startswith("lockstep_pipeline:=")]
        assert launch_args == ([f"lockstep_pipeline:={value}"] if flags else []), launched.value.args[0]
        dump = launch_params(launch_file, *launch_args)
        assert f"/uav_sim_bridge/lockstep_pipeline: {value}" in dump, dump[-2000:]
    with pytest.raises(SystemExit) as exc:
        mission_tool.parse(["--policy", "waypoint", "--lockstep-pipeline"])
    assert exc.value.code == 2 and "--lockstep-pipeline needs the lockstep camera frames" in capsys.readouterr().err


@pytest.mark.e2e
def test_ns_puts_the_whole_mission_in_a_namespace() -> None:
    """mission.launch ns:=m1: every node and every parameter under /m1 (the catalogue, thesis_mode, switches and
    the noise under /m1/mission), except the global /use_sim_time; the recorder gets the full names under /m1 (a
    bag stores names as given). Without ns the nodes are at the root and the catalogue under /mission."""
    launch_file = ROOT / "catkin_ws" / "src" / "drone_ml_main" / "launch" / "mission.launch"

    def roslaunch(*args: str) -> str:
        return subprocess.run(["roslaunch", *args], capture_output=True, text=True, timeout=60, check=True).stdout

    nodes = roslaunch("--nodes", str(launch_file), "ns:=m1").split()
    assert nodes and all(n.startswith("/m1/") for n in nodes), nodes
    keys = [line.split(":")[0] for line in launch_params(launch_file, "ns:=m1").splitlines()
            if line.startswith("/")]
    assert "/m1/mission/cct" in keys and "/m1/mission/thesis_mode" in keys and "/m1/actuate_RL_choice/unpause" in keys
    assert [k for k in keys if not k.startswith("/m1/")] == ["/use_sim_time"]
    recorder = roslaunch("--args", "/m1/mission_bag", str(launch_file), "ns:=m1")
    assert 'ROS_NAMESPACE="/m1"' in recorder and " /m1/RL_episode_status " in recorder, recorder  # bags keep names
    root = [line.split(":")[0] for line in launch_params(launch_file).splitlines()
            if line.startswith("/")]
    assert "/mission/cct" in root and "/actuate_RL_choice/unpause" in root
    assert not any(k.startswith("/m1") for k in root)
    assert " /RL_episode_status " in roslaunch("--args", "/mission_bag", str(launch_file))


@pytest.mark.e2e
def test_unet_names_the_control_nodes_model_and_the_summarys(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`make mission UNET=thesis64`: the tool passes unet:=thesis64, which mission.launch hands to the control node
    as ~model (a shipped name or a file, segmentation.unet.checkpoint_path) and to the policy node for the
    summary; the default is the small shipped U-Net."""
    def launch(args, log_path, ros_home=None, events_path=None):
        raise _Launched(args)

    monkeypatch.setattr(mission_tool, "RosLaunch", launch)
    for argv, name in (([], "small"), (["--unet", "thesis64"], "thesis64")):
        with pytest.raises(_Launched) as launched:
            mission_tool.fly(mission_tool.parse(["--out", str(tmp_path), *argv]), tmp_path)
        assert f"unet:={name}" in launched.value.args[0], launched.value.args[0]
    # a file is handed on as an absolute path: the nodes start in ROS_HOME, not in the caller's folder
    monkeypatch.chdir(tmp_path)
    assert mission_tool.parse(["--unet", "mine/u.pt"]).unet == str(tmp_path / "mine" / "u.pt")
    assert mission_tool.parse(["--unet", "thesis64"]).unet == "thesis64"
    launch_file = ROOT / "catkin_ws" / "src" / "drone_ml_main" / "launch" / "mission.launch"
    for extra, name in (([], "small"), (["unet:=thesis64"], "thesis64")):
        params = launch_params(launch_file, *extra)
        assert f"/actuate_RL_choice/model: {name}" in params and f"/iris_follow_targets/unet: {name}" in params, params


@pytest.mark.e2e
def test_launch_args_reach_the_launch_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture) -> None:
    """`--launch-arg NAME:=VALUE` (repeatable) goes to mission.launch as is, e.g. a profiler in front of the
    simulator (sim_prefix) or of the control node (control_prefix); text without := is refused."""
    def launch(args, log_path, ros_home=None, events_path=None):
        raise _Launched(args)

    monkeypatch.setattr(mission_tool, "RosLaunch", launch)
    prefix = "python3 -m cProfile -o /tmp/sim.prof"
    with pytest.raises(_Launched) as launched:
        mission_tool.fly(mission_tool.parse(["--out", str(tmp_path), "--launch-arg", f"sim_prefix:={prefix}",
                                             "--launch-arg", "clock_rate:=50"]), tmp_path)
    assert f"sim_prefix:={prefix}" in launched.value.args[0] and "clock_rate:=50" in launched.value.args[0]
    launch_file = ROOT / "catkin_ws" / "src" / "drone_ml_main" / "launch" / "mission.launch"
    params = launch_params(launch_file, "clock_rate:=50")
    assert "/uav_sim_bridge/clock_rate: 50" in params, params
    with pytest.raises(SystemExit) as exc:
        mission_tool.parse(["--launch-arg", "sim_prefix"])
    assert exc.value.code == 2 and "is not NAME:=VALUE" in capsys.readouterr().err
