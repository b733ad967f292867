"""Relative names: in the root namespace every name drone_ml_main resolves is the one it always had
(docs/ros-interface.md "Interfaces"); in a vehicle's namespace (PX4's uav1) every one moves into it but Gazebo's,
which stay global."""
import pytest

from drone_ml_main import protocol
from drone_ml_main.control.sim_services import GAZEBO_GET_MODEL_STATE, GAZEBO_SET_MODEL_STATE, GAZEBO_UNPAUSE_PHYSICS
from drone_ml_main.names import VehicleNames, resolve


MAVROS = VehicleNames().mavros
# (the name a node uses, the node, what it resolved to in the root namespace before the names were relative)
ROOT_NAMES = [
    (protocol.FRONTAL_IMAGE_TOPIC, "/actuate_RL_choice", "/depth_camera_frontal/rgb/image_raw"),
    (protocol.FRONTAL_DEPTH_TOPIC, "/actuate_RL_choice", "/depth_camera_frontal/depth/image_raw"),
    (protocol.FRONTAL_DEPTH_INFO_TOPIC, "/actuate_RL_choice", "/depth_camera_frontal/depth/camera_info"),
    (protocol.DOWNWARD_DEPTH_TOPIC, "/actuate_RL_choice", "/depth_camera_downward/depth/image_raw"),
    (protocol.FRONTAL_IMAGE_TOPIC, "/take_snapshots", "/depth_camera_frontal/rgb/image_raw"),
    ("~debug", "/actuate_RL_choice", "/actuate_RL_choice/debug"),
    (protocol.DEBUG_TOPIC, "/iris_follow_targets", "/actuate_RL_choice/debug"),
    (protocol.DEBUG_TOPIC, "/mission_markers", "/actuate_RL_choice/debug"),
    (protocol.STATUS_TOPIC, "/iris_follow_targets", "/RL_episode_status"),
    (protocol.ACTION_TOPIC, "/actuate_RL_choice", "/RL_choice"),
    (protocol.GROUND_TRUTH_TOPIC, "/mission_markers", "/uav_sim_bridge/ground_truth/odom"),
    (protocol.SIMULATOR_NODE + "/lockstep_timeouts", "/iris_follow_targets", "/uav_sim_bridge/lockstep_timeouts"),
    ("mission_markers", "/mission_markers", "/mission_markers"),
    (MAVROS("state"), "/actuate_RL_choice", "/mavros/state"),
    (MAVROS("setpoint_raw/local"), "/actuate_RL_choice", "/mavros/setpoint_raw/local"),
    (MAVROS("cmd/arming"), "/waypoint_mission", "/mavros/cmd/arming"),
    (GAZEBO_SET_MODEL_STATE, "/actuate_RL_choice", "/gazebo/set_model_state"),
]


@pytest.mark.parametrize("name, node, was", ROOT_NAMES, ids=[f"{n}@{node}" for n, node, _ in ROOT_NAMES])
def test_in_the_root_namespace_every_name_is_unchanged(name, node, was):
    assert resolve(name, node) == was


@pytest.mark.parametrize("name, node, was", ROOT_NAMES, ids=[f"{n}@{node}" for n, node, _ in ROOT_NAMES])
def test_in_a_vehicle_namespace_every_name_but_gazebos_moves_into_it(name, node, was):
    got = resolve(name, "/uav1" + node)
    assert got == (was if was.startswith("/gazebo/") else "/uav1" + was)


def test_gazebo_services_stay_global_and_the_debug_topic_is_the_control_nodes():
    for service in (GAZEBO_SET_MODEL_STATE, GAZEBO_GET_MODEL_STATE, GAZEBO_UNPAUSE_PHYSICS):
        assert resolve(service, "/uav1/actuate_RL_choice") == service
    for ns in ("", "/uav1", "/fleet/uav2"):
        control_node_debug = resolve("~debug", f"{ns}/actuate_RL_choice")
        assert resolve(protocol.DEBUG_TOPIC, f"{ns}/iris_follow_targets") == control_node_debug
    assert resolve(protocol.DEBUG_TOPIC) == "/actuate_RL_choice/debug"  # a root-namespace bag's name


def test_names_from_the_nodes_params():
    assert VehicleNames.from_params(lambda name, default: default) == VehicleNames(
        protocol.MAVROS_NS, protocol.MODEL_NAME, protocol.MAP_FRAME, protocol.BASE_FRAME)
    assert (protocol.MAVROS_NS, protocol.MODEL_NAME, protocol.MAP_FRAME, protocol.BASE_FRAME) == (
        "mavros", "iris", "map", "base_link")
    params = {"~mavros_ns": "fcu/", "~model_name": "iris_1", "~map_frame": "uav1/map", "~base_frame": "uav1/base_link"}
    names = VehicleNames.from_params(lambda name, default: params.get(name, default))
    assert (names.model_name, names.map_frame, names.base_frame) == ("iris_1", "uav1/map", "uav1/base_link")
    assert names.mavros("state") == "fcu/state"
    assert VehicleNames(mavros_ns="").mavros("state") == "state"  # mavros's names in the node's namespace itself
    assert resolve(VehicleNames(mavros_ns="/uav1/mavros").mavros("state"), "/x") == "/uav1/mavros/state"


@pytest.mark.parametrize("kwargs, message", [
    ({"model_name": " "}, "~model_name"),
    ({"map_frame": "/map"}, "~map_frame"),
    ({"base_frame": ""}, "~base_frame"),
])
def test_bad_names_are_refused_naming_the_param(kwargs, message):
    with pytest.raises(ValueError, match=message):
        VehicleNames(**kwargs)


def test_outside_a_node_the_names_are_the_defaults():
    assert VehicleNames.from_ros() == VehicleNames()
