#!/usr/bin/env python3
"""rostest: two vehicles in one world (multi_uav.launch n:=2). Each has its own namespace, Gazebo model, frames
and MAVLink instance, and both fly offboard at once, each to its own setpoint, without disturbing the other."""
import os
import time
import unittest

import rospy
import rostest
from gazebo_msgs.srv import GetModelState
from mavros_msgs.msg import ExtendedState
from tf2_msgs.msg import TFMessage

from uav_sim_bridge.testing import MavrosVehicle


os.environ.setdefault("MAVLINK20", "1")  # before pymavlink.mavutil picks its dialect
from pymavlink import mavutil  # noqa: E402


SPACING = 3.0  # m, multi_uav.launch's default: uav1 spawns 3 m north (+y) of uav0
TARGETS = ((1.0, 0.0, 3.0), (0.0, -1.0, 5.0))  # each vehicle's own local frame (ENU, origin below its spawn)


class MultiUavTest(unittest.TestCase):
    def setUp(self):
        self.uavs = [MavrosVehicle(f"/uav{i}/mavros", self) for i in range(2)]

    def tearDown(self):
        for uav in self.uavs:
            uav.close()

    def test_1_names_models_frames(self):
        get_model = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)
        for i in range(2):
            model = get_model(model_name=f"iris_{i}")
            self.assertTrue(model.success, model.status_message)
            self.assertAlmostEqual(model.pose.position.y, SPACING * i, delta=0.05, msg=model.pose)
            self.assertEqual(self.uavs[i].pose.header.frame_id, f"uav{i}/map")
        static = rospy.wait_for_message("/tf_static", TFMessage, timeout=30.0)
        pairs = {(t.header.frame_id, t.child_frame_id): t.transform.translation for t in static.transforms}
        self.assertIn(("world", "uav1/map"), pairs, sorted(pairs))
        self.assertAlmostEqual(pairs[("world", "uav1/map")].y, SPACING, delta=1e-6)

    def test_2_mavlink_instances(self):
        """Instance i's API link streams to 14540 + i with system id i + 1 (PX4 SITL's -i)."""
        for i in range(2):
            conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{14540 + i}", source_system=245)
            try:
                hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=20.0)
                self.assertIsNotNone(hb, f"no HEARTBEAT on udp 14540+{i}")
                self.assertEqual(hb.get_srcSystem(), i + 1)
            finally:
                conn.close()

    def test_3_both_fly_at_once(self):
        for uav, target in zip(self.uavs, TARGETS):
            uav.set_position_target(*target)
            uav.start_stream(20.0)
        self.uavs[0].sim_sleep(1.0)
        for uav in self.uavs:
            uav.set_mode("OFFBOARD")
            uav.arm(True)
        deadline = time.monotonic() + 120.0
        for uav, target in zip(self.uavs, TARGETS):
            uav.wait_hold(target, 0.1, 0.1, max(1.0, deadline - time.monotonic()))
        get_model = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)
        world = [get_model(model_name=f"iris_{i}").pose.position for i in range(2)]
        for i, (p, target) in enumerate(zip(world, TARGETS)):  # each local frame sits below its own spawn point
            self.assertAlmostEqual(p.x, target[0], delta=0.15, msg=(i, p))
            self.assertAlmostEqual(p.y, SPACING * i + target[1], delta=0.15, msg=(i, p))
        for uav in self.uavs:
            uav.stop_stream()
            uav.set_mode("AUTO.LAND")
        for uav in self.uavs:
            uav.wait_for(lambda: uav.extended_state.landed_state == ExtendedState.LANDED_STATE_ON_GROUND, 120.0,
                         "landed_state ON_GROUND")


if __name__ == "__main__":
    rospy.init_node("multi_uav_test")
    rostest.rosrun("uav_sim_bridge", "multi_uav", MultiUavTest)
