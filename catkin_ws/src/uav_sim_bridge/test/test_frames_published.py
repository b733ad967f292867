"""The frames the node gives its ground truth, model states and transforms (REP-105), on a real Simulator and the
node's own handlers, without a ROS master: model states in ``world``, world -> map on /tf_static at the FCU's
local origin, so that a local position moved by it is the true position."""
from __future__ import annotations

import threading
from typing import List

import pytest
from gazebo_msgs.srv import GetModelStateRequest

from uav_common import frames
from uav_sim_bridge.log_limit import KindLimiter
from uav_sim_bridge.ros.cameras import CamerasMixin
from uav_sim_bridge.ros.gazebo_services import GazeboServicesMixin
from uav_sim_bridge.ros.telemetry import TelemetryMixin
from uav_sim_bridge.sim_core import SimConfig, Simulator

SPAWN = (3.0, -2.0, 0.0, 0.0, 0.0, 0.7)  # x, y, z, R, P, Y: off the world origin, on a slope (seed 0)


class _StaticBroadcaster:
    """Records what tf2_ros.StaticTransformBroadcaster would latch on /tf_static."""

    def __init__(self) -> None:
        self.sent: List[object] = []

    def sendTransform(self, transforms) -> None:  # noqa: N802 (tf2_ros's name)
        self.sent = list(transforms)


class _Node(GazeboServicesMixin, TelemetryMixin, CamerasMixin):
    """The attributes of SimNode that these handlers read, around a real Simulator."""

    def __init__(self, sim: Simulator, frame_prefix: str = "") -> None:
        self.sim, self.lock, self.vehicles, self.frame_prefix = sim, threading.Lock(), 1, frame_prefix
        self.world_frame, self.map_frame, self.base_frame = "world", f"{frame_prefix}map", f"{frame_prefix}base_link"
        self.tf_static, self._static_tfs = _StaticBroadcaster(), []
        self._warn = KindLimiter(lambda message: None, burst=1, window_s=1.0)


@pytest.fixture(scope="module")
def node():
    sim = Simulator(SimConfig(seed=0, spawn=SPAWN))
    try:
        for _ in range(240):  # 1 s: the Iris settles on the terrain
            sim.step()
        yield _Node(sim)
    finally:
        sim.close()


def _xyz(p):
    return (p.x, p.y, p.z)


def _xyzw(q):
    return (q.x, q.y, q.z, q.w)


def test_world_to_map_is_the_local_origin_and_moves_local_positions_onto_the_truth(node) -> None:
    node._send_static_tf()
    tf = {(t.header.frame_id, t.child_frame_id): t for t in node.tf_static.sent}
    world_map = tf[("world", "map")].transform
    origin = _xyz(world_map.translation)
    ground = node.sim.terrain_height
    assert origin == pytest.approx((3.0, -2.0, ground(3.0, -2.0) - ground(0.0, 0.0)), abs=1e-12)
    assert origin[2] < -0.01  # the spawn point's ground is below the world origin's: the offset is not only x, y
    assert _xyzw(world_map.rotation) == frames.IDENTITY_QUAT
    assert ("base_link", "depth_camera_frontal_link") in tf  # the camera mounts still go out beside it
    true, local = node.sim.true_state(), node.sim.estimated_state()
    assert frames.world_from_local(local.position, origin) == pytest.approx(true.position, abs=1e-12)


def test_one_vehicle_at_the_world_origin_has_map_equal_to_world() -> None:
    """The goldens' case: the default spawn; the transform is the identity, the numbers consumers see unchanged."""
    sim = Simulator(SimConfig(seed=10000, cameras=()))
    try:
        node = _Node(sim)
        node._send_static_tf()
        (world_map,) = [t for t in node.tf_static.sent if t.child_frame_id == "map"]
        assert (world_map.header.frame_id, _xyz(world_map.transform.translation)) == ("world", (0.0, 0.0, 0.0))
    finally:
        sim.close()


@pytest.mark.parametrize("relative", ["", "world", "map", "/map", " world "])
def test_model_states_are_in_world_whatever_gazebo_alias_asks(node, relative: str) -> None:
    answer = node._srv_get_model_state(GetModelStateRequest(model_name="iris", relative_entity_name=relative))
    assert answer.success, answer.status_message
    assert answer.header.frame_id == "world"
    assert _xyz(answer.pose.position) == pytest.approx(node.sim.true_state().position, abs=1e-12)


def test_model_state_relative_to_another_model_is_in_that_models_frame(node) -> None:
    cube = node.sim.get_model("target_0")
    iris = node.sim.get_model("iris")
    answer = node._srv_get_model_state(GetModelStateRequest(model_name="target_0", relative_entity_name="iris"))
    assert answer.success, answer.status_message
    assert answer.header.frame_id == "iris"
    rel = _xyz(answer.pose.position)
    assert frames.transform_point(iris.position, iris.orientation, rel) == pytest.approx(cube.position, abs=1e-9)
    rel_q = _xyzw(answer.pose.orientation)
    assert frames.quat_multiply(iris.orientation, rel_q) == pytest.approx(cube.orientation, abs=1e-9)
    itself = node._srv_get_model_state(GetModelStateRequest(model_name="iris", relative_entity_name="iris"))
    assert _xyz(itself.pose.position) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_an_unknown_relative_entity_is_refused_saying_which(node) -> None:
    answer = node._srv_get_model_state(GetModelStateRequest(model_name="iris", relative_entity_name="uav7/map"))
    assert not answer.success
    assert answer.status_message.startswith("relative_entity_name: unknown model 'uav7/map'"), answer.status_message


class _Publisher:
    """Records what a rospy.Publisher (or tf2_ros.TransformBroadcaster) with one subscriber would send."""

    def __init__(self) -> None:
        self.sent: List[object] = []
        self.pub_tf = self

    def get_num_connections(self) -> int:
        return 1

    def publish(self, msg) -> None:
        self.sent.append(msg)

    def sendTransform(self, transform) -> None:  # noqa: N802 (tf2_ros's name)
        self.sent.append(transform)


TELEMETRY = ("pub_truth", "pub_pose", "pub_vel", "pub_vel_body", "pub_odom", "pub_imu", "pub_rel_alt", "pub_compass",
             "pub_raw_fix", "pub_raw_vel", "pub_vfr", "pub_global", "pub_global_local", "pub_alt", "pub_ext", "tf")


def test_ground_truth_is_in_world_and_the_local_pose_in_map(node) -> None:
    """What _publish_telemetry sends: ~ground_truth/odom in world (child base_link), local_position/pose and the
    map -> base_link transform in map; the truth is the local pose moved by world -> map."""
    node._init_telemetry(None)
    for name in TELEMETRY:
        setattr(node, name, _Publisher())
    node._publish_telemetry(node.sim.time)
    (truth,), (pose,), (map_base,) = node.pub_truth.sent, node.pub_pose.sent, node.tf.sent
    assert (truth.header.frame_id, truth.child_frame_id) == ("world", "base_link")
    assert pose.header.frame_id == "map"
    assert (map_base.header.frame_id, map_base.child_frame_id) == ("map", "base_link")
    moved = frames.world_from_local(_xyz(pose.pose.position), node.sim.origin)
    assert _xyz(truth.pose.pose.position) == pytest.approx(moved, abs=1e-12)
    assert truth.header.stamp == pose.header.stamp
