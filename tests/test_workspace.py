"""Workspace-level checks: interface packages carry the upstream layouts, the build wires the venv into every
node, scripts are thin entry points, and the ROS command-line tools see our packages."""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest


ROOT = Path(__file__).resolve().parents[1]
WS = ROOT / "catkin_ws"
VENV_PY = ROOT / ".venv" / "bin" / "python3"


def ros_env() -> dict:
    """The environment `source catkin_ws/devel/setup.bash` gives."""
    out = subprocess.run(["bash", "-c", f"source {WS}/devel/setup.bash && env -0"], capture_output=True, check=True)
    return dict(line.split("=", 1) for line in out.stdout.decode().split("\0") if "=" in line)


def ros_cmd(*args: str) -> str:
    out = subprocess.run(list(args), capture_output=True, text=True, env=ros_env(), timeout=60)
    assert out.returncode == 0, f"{' '.join(args)} failed: {out.stderr}"
    return out.stdout


def top_level_fields(text: str) -> list:
    """(type, name) of the unindented lines of a rosmsg/rossrv show output, with '---' kept."""
    fields = []
    for line in text.splitlines():
        if line.strip() == "---":
            fields.append(("---", "---"))
        elif line and not line.startswith(" ") and "=" not in line:
            t, n = line.split()[:2]
            fields.append((t, n))
    return fields


def test_drone_state_layout_is_thesis_figure_2_16() -> None:
    assert top_level_fields(ros_cmd("rosmsg", "show", "drone_ml_main/DroneState")) == [
        ("geometry_msgs/Vector3", "position"),
        ("geometry_msgs/Quaternion", "attitude"),
        ("geometry_msgs/Vector3", "attitude_eul"),
        ("geometry_msgs/Vector3", "linear_vel"),
        ("geometry_msgs/Vector3", "angular_vel"),
        ("std_msgs/Float64", "rel_alt"),
        ("geographic_msgs/GeoPoint", "GLOBAL_position"),
    ]


def test_position_target_upstream_layout_and_constants() -> None:
    out = ros_cmd("rosmsg", "show", "mavros_msgs/PositionTarget")
    assert top_level_fields(out) == [
        ("std_msgs/Header", "header"), ("uint8", "coordinate_frame"), ("uint16", "type_mask"),
        ("geometry_msgs/Point", "position"), ("geometry_msgs/Vector3", "velocity"),
        ("geometry_msgs/Vector3", "acceleration_or_force"), ("float32", "yaw"), ("float32", "yaw_rate"),
    ]
    from mavros_msgs.msg import PositionTarget

    assert (PositionTarget.FRAME_LOCAL_NED, PositionTarget.FRAME_BODY_NED) == (1, 8)
    assert (PositionTarget.IGNORE_PX, PositionTarget.IGNORE_VX, PositionTarget.IGNORE_AFX) == (1, 8, 64)
    assert (PositionTarget.FORCE, PositionTarget.IGNORE_YAW, PositionTarget.IGNORE_YAW_RATE) == (512, 1024, 2048)


def test_service_layouts() -> None:
    assert top_level_fields(ros_cmd("rossrv", "show", "mavros_msgs/SetMode")) == [
        ("uint8", "base_mode"), ("string", "custom_mode"), ("---", "---"), ("bool", "mode_sent")]
    assert top_level_fields(ros_cmd("rossrv", "show", "gazebo_msgs/SetModelState")) == [
        ("gazebo_msgs/ModelState", "model_state"), ("---", "---"), ("bool", "success"), ("string", "status_message")]
    assert top_level_fields(ros_cmd("rossrv", "show", "mavros_msgs/CommandLong")) == (
        [("bool", "broadcast"), ("uint16", "command"), ("uint8", "confirmation")]
        + [("float32", f"param{i}") for i in range(1, 8)] + [("---", "---"), ("bool", "success"), ("uint8", "result")])


def test_every_listed_interface_exists() -> None:
    import importlib

    wanted = {
        "mavros_msgs.msg": ["State", "ExtendedState", "PositionTarget", "AttitudeTarget", "Altitude", "HomePosition",
                            "Waypoint", "WaypointList", "ParamValue"],
        "mavros_msgs.srv": ["CommandBool", "CommandLong", "CommandTOL", "SetMode", "ParamGet", "ParamSet",
                            "WaypointPush", "WaypointClear", "StreamRate"],
        "gazebo_msgs.msg": ["ModelState", "ModelStates"],
        "gazebo_msgs.srv": ["SetModelState", "GetModelState"],
        "geographic_msgs.msg": ["GeoPoint"],
        "drone_ml_main.msg": ["DroneState", "ControlDebug", "EpisodeStatus"],
    }
    for module, names in wanted.items():
        mod = importlib.import_module(module)
        missing = [n for n in names if not hasattr(mod, n)]
        assert not missing, f"{module} lacks {missing}"
    from mavros_msgs.msg import ExtendedState, State

    assert ExtendedState.LANDED_STATE_ON_GROUND == 1 and ExtendedState.LANDED_STATE_IN_AIR == 2
    assert State.MODE_PX4_OFFBOARD == "OFFBOARD" and State.MODE_PX4_LOITER == "AUTO.LOITER"


def test_node_relays_run_the_venv_interpreter() -> None:
    """rosrun/roslaunch execute devel/lib/<pkg>/<script>: its interpreter line must be the venv's python."""
    relays = sorted((WS / "devel" / "lib").glob("*/*.py"))
    assert relays, "no node relays in devel/lib: was the workspace built?"
    for relay in relays:
        first = relay.read_text().splitlines()[0]
        assert first == f"#!{VENV_PY}", f"{relay} starts with {first!r}"
    # and that interpreter sees ROS and the pip packages together
    out = subprocess.run([str(VENV_PY), "-c", "import rospy, pybullet, torch, cv2, numpy; print(numpy.__version__)"],
                         capture_output=True, text=True, env=ros_env(), timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1].startswith("1."), "numpy must stay 1.x for Debian's ROS modules"


def test_scripts_are_thin_entry_points() -> None:
    scripts = sorted(WS.glob("src/*/scripts/*.py"))
    assert scripts
    for script in scripts:
        code = [ln for ln in script.read_text().splitlines()
                if ln.strip() and not ln.lstrip().startswith("#") and not ln.lstrip().startswith('"""')]
        assert len(code) <= 3, f"{script} has logic in it; move it into the package library"
        assert any(re.match(r"^main\(\)$", ln.strip()) for ln in code), f"{script} does not call main()"
        assert os.access(script, os.X_OK), f"{script} is not executable"


def test_rospack_finds_workspace_packages() -> None:
    for pkg in ("drone_ml_main", "uav_common", "uav_sim_bridge", "mavros_msgs", "gazebo_msgs", "geographic_msgs"):
        path = ros_cmd("rospack", "find", pkg).strip()
        assert Path(path) == WS / "src" / pkg


@pytest.mark.parametrize("link", ["drone_ml_main", "mavros_msgs", "gazebo_msgs", "geographic_msgs"])
def test_msg_folder_links_into_packages(link: str) -> None:
    target = (ROOT / "msg" / link).resolve()
    assert target == WS / "src" / link / "msg" and any(target.glob("*.msg"))
