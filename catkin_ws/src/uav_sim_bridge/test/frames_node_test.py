#!/usr/bin/env python3
"""rostest: the frames as REP-105 and docs/ros-interface.md name them, for one vehicle spawned off the world origin.

Ground truth (~ground_truth/odom) and Gazebo's model states are in ``world``; mavros's local_position is in
``map``, the FCU's local frame, whose origin /tf_static places in the world (world -> map): on the ground below
the spawn point. Through a flight, the true position equals the local position moved by that transform (the FCU
believes the true state here: no GPS noise)."""
import threading
import unittest

import rospy
import rostest
import tf2_ros
from gazebo_msgs.srv import GetModelState
from mavros_msgs.msg import ExtendedState
from nav_msgs.msg import Odometry
from geometry_msgs.msg import PoseStamped

from uav_common import frames
from uav_sim_bridge import rviz_markers
from uav_sim_bridge.testing import MavrosVehicle
from uav_sim_bridge.world import WorldConfig
from uav_sim_bridge.world.terrain import make_terrain_grid


TARGET = (2.0, -1.0, 4.0)  # m, in map
TRUTH_TOPIC = "/uav_sim_bridge/ground_truth/odom"


def xyz(p):
    return (p.x, p.y, p.z)


def xyzw(q):
    return (q.x, q.y, q.z, q.w)


class FramesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.lock = threading.Lock()
        cls.truth, cls.local = {}, {}  # stamp (ns) -> message: the node sends both of one instant together
        cls.subs = [rospy.Subscriber(TRUTH_TOPIC, Odometry, cls.on_msg, cls.truth, queue_size=100),
                    rospy.Subscriber("/mavros/local_position/pose", PoseStamped, cls.on_msg, cls.local,
                                     queue_size=100)]
        cls.buffer = tf2_ros.Buffer()
        cls.listener = tf2_ros.TransformListener(cls.buffer)
        grid = make_terrain_grid(WorldConfig(seed=int(rospy.get_param("~seed"))))
        cls.origin = rviz_markers.local_origin(grid, float(rospy.get_param("~x")), float(rospy.get_param("~y")))

    @classmethod
    def on_msg(cls, msg, into):
        with cls.lock:
            into[msg.header.stamp.to_nsec()] = msg

    def pairs(self):
        """(truth, local) of the instants both were seen at, in time order."""
        with self.lock:
            both = sorted(set(self.truth) & set(self.local))
            return [(self.truth[k], self.local[k]) for k in both]

    def world_to_map(self):
        return self.buffer.lookup_transform("world", "map", rospy.Time(0), rospy.Duration(30.0))

    def test_1_world_to_map_is_the_local_origin(self):
        tf = self.world_to_map()
        self.assertEqual((tf.header.frame_id, tf.child_frame_id), ("world", "map"))
        t, q = xyz(tf.transform.translation), xyzw(tf.transform.rotation)
        for got, want in zip(t, self.origin):
            self.assertAlmostEqual(got, want, delta=1e-4, msg=(t, self.origin))
        self.assertLess(self.origin[2], -0.01, "the spawn point is meant to be below the ground at the world origin")
        for got, want in zip(q, frames.IDENTITY_QUAT):
            self.assertAlmostEqual(got, want, places=9)

    def test_2_documented_frame_ids(self):
        truth = rospy.wait_for_message(TRUTH_TOPIC, Odometry, timeout=30.0)
        self.assertEqual((truth.header.frame_id, truth.child_frame_id), ("world", "base_link"))
        local = rospy.wait_for_message("/mavros/local_position/pose", PoseStamped, timeout=30.0)
        self.assertEqual(local.header.frame_id, "map")
        self.buffer.lookup_transform("map", "base_link", rospy.Time(0), rospy.Duration(30.0))
        rospy.wait_for_service("/gazebo/get_model_state", timeout=30.0)
        get = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)
        for name in ("", "world", "map"):  # map means the world in gazebo_ros's services
            answer = get(model_name="iris", relative_entity_name=name)
            self.assertTrue(answer.success, answer.status_message)
            self.assertEqual(answer.header.frame_id, "world", name)
            self.assertAlmostEqual(answer.pose.position.x, self.origin[0], delta=0.05, msg=answer.pose)
            self.assertAlmostEqual(answer.pose.position.y, self.origin[1], delta=0.05, msg=answer.pose)
        cube = get(model_name="target_0", relative_entity_name="world").pose
        for _ in range(50):  # the Iris may still be settling on its spawn point: read it around the relative pose
            before = get(model_name="iris", relative_entity_name="world").pose
            seen = get(model_name="target_0", relative_entity_name="iris")
            iris = get(model_name="iris", relative_entity_name="world").pose
            if max(abs(a - b) for a, b in zip(xyz(before.position), xyz(iris.position))) < 1e-6:
                break
        self.assertTrue(seen.success, seen.status_message)
        self.assertEqual(seen.header.frame_id, "iris")
        back = frames.transform_point(xyz(iris.position), xyzw(iris.orientation), xyz(seen.pose.position))
        for got, want in zip(back, xyz(cube.position)):
            self.assertAlmostEqual(got, want, delta=1e-3, msg=(back, cube.position))
        refused = get(model_name="iris", relative_entity_name="no_such_model")
        self.assertFalse(refused.success)

    def test_3_truth_is_local_position_moved_by_world_to_map(self):
        uav = MavrosVehicle("/mavros", self)
        try:
            uav.set_position_target(*TARGET)
            uav.start_stream(20.0)
            uav.sim_sleep(1.0)
            uav.set_mode("OFFBOARD")
            uav.arm(True)
            uav.wait_hold(TARGET, 0.1, 0.1, 120.0)
            uav.stop_stream()
            uav.set_mode("AUTO.LAND")
            uav.wait_for(lambda: uav.extended_state.landed_state == ExtendedState.LANDED_STATE_ON_GROUND, 120.0,
                         "landed_state ON_GROUND")
        finally:
            uav.close()
        origin = xyz(self.world_to_map().transform.translation)
        pairs = self.pairs()
        flying = [(truth, local) for truth, local in pairs if local.pose.position.z > 1.0]
        self.assertGreater(len(flying), 20, f"too few instants in the air: {len(flying)} of {len(pairs)}")
        for truth, local in pairs:
            moved = frames.world_from_local(xyz(local.pose.position), origin)
            for got, want in zip(xyz(truth.pose.pose.position), moved):
                self.assertAlmostEqual(got, want, delta=1e-6, msg=(truth.header.stamp, truth.pose.pose, moved))
            for got, want in zip(xyzw(truth.pose.pose.orientation), xyzw(local.pose.orientation)):
                self.assertAlmostEqual(got, want, delta=1e-9)
        top = max(local.pose.position.z for _, local in flying)
        self.assertAlmostEqual(top, TARGET[2], delta=0.3)


if __name__ == "__main__":
    rospy.init_node("frames_test")
    rostest.rosrun("uav_sim_bridge", "frames", FramesTest)
