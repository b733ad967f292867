"""A mission bag read into the vehicle's map frame: the simulator's ground truth and model states (world) moved by
the bag's /tf_static world -> map, the statuses' cubes (already map) left as they are."""
from pathlib import Path

import numpy as np
from gazebo_msgs.msg import ModelStates
from geometry_msgs.msg import Pose, TransformStamped
from nav_msgs.msg import Odometry
from tf2_msgs.msg import TFMessage

import rospy
from drone_ml_main.results.mission_data import _Streams, mission_topics


def _models(x: float, y: float) -> ModelStates:
    pose = Pose()
    pose.position.x, pose.position.y = x, y
    return ModelStates(name=["iris", "target_0"], pose=[Pose(), pose])


def test_world_poses_move_into_map_and_map_ones_stay() -> None:
    topics = mission_topics()
    streams = _Streams()
    moved = TransformStamped()
    moved.header.frame_id, moved.child_frame_id = "world", "map"
    moved.transform.translation.x, moved.transform.translation.y, moved.transform.translation.z = 3.0, -2.0, 0.5
    other = TransformStamped()
    other.header.frame_id, other.child_frame_id = "world", "uav2/map"
    other.transform.translation.x = 100.0
    streams.add(topics, "/tf_static", TFMessage(transforms=[other, moved]), rospy.Time(0))
    truth = Odometry()
    truth.header.stamp = rospy.Time(1)
    truth.pose.pose.position.x, truth.pose.pose.position.y, truth.pose.pose.position.z = 5.0, 1.0, 3.5
    streams.add(topics, topics["odom"], truth, rospy.Time(1))
    streams.add(topics, topics["models"], _models(7.0, 0.0), rospy.Time(2))
    streams._add_status({"t": 0.5, "result": "reset_done", "true_targets": [[4.0, 2.0]]})
    data = streams.mission_data(Path("x.bag"), None)
    assert data.truth_xyz.tolist() == [[2.0, 3.0, 3.0]]
    assert data.targets_t.tolist() == [0.5, 2.0]
    assert data.targets_xy[0, 0].tolist() == [4.0, 2.0], "a status's cubes are map coordinates already"
    assert data.targets_xy[1, 0].tolist() == [4.0, 2.0], "model states are world coordinates: moved into map"
    assert np.isnan(data.targets_xy[1, 1]).all()
