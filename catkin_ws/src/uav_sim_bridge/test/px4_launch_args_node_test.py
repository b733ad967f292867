#!/usr/bin/env python3
"""rostest: PX4's launch arguments. The spawn pose (x, y, z, R, P, Y) places the vehicle in the world and the FCU's
local origin below it (as PX4's EKF origin is where it boots); paused starts the physics paused."""
import math
import time
import unittest

import rospy
import rostest
from gazebo_msgs.srv import GetModelState
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import NavSatFix
from std_srvs.srv import Empty

from uav_common.frames import yaw_of

HOME_LAT, HOME_LON = 47.397742, 8.545594  # the world origin (the launch file's default home_lat/home_lon)


class LaunchArgsTest(unittest.TestCase):
    def test_spawn_pose_local_origin_and_paused_start(self):
        rospy.wait_for_service("/gazebo/get_model_state", timeout=30.0)
        get_model = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)
        model = get_model(model_name="iris")
        time.sleep(1.0)
        self.assertEqual(get_model(model_name="iris").header.stamp, model.header.stamp,
                         "paused:=true: no simulated time may pass before unpausing")
        p, q = model.pose.position, model.pose.orientation
        self.assertAlmostEqual(p.x, 3.0, places=3)
        self.assertAlmostEqual(p.y, -2.0, places=3)
        self.assertAlmostEqual(yaw_of((q.x, q.y, q.z, q.w)), 1.5708, places=3)

        rospy.ServiceProxy("/gazebo/unpause_physics", Empty)()
        clock = rospy.wait_for_message("/clock", Clock, timeout=10.0)
        self.assertGreaterEqual(clock.clock, model.header.stamp)

        local = rospy.wait_for_message("/mavros/local_position/pose", PoseStamped, timeout=30.0)
        lq = local.pose.orientation
        self.assertLess(math.hypot(local.pose.position.x, local.pose.position.y), 0.01, local.pose)
        self.assertLess(local.pose.position.z, 0.2, local.pose)
        # Once unpaused the Iris settles on the uneven terrain and may turn by a fraction of a milliradian (how far
        # depends on how much sim time has passed when the message arrives), so the FCU's yaw is compared with the
        # model's yaw now, and the spawn yaw is only required to have survived the settling.
        mq = get_model(model_name="iris").pose.orientation
        local_yaw, model_yaw = yaw_of((lq.x, lq.y, lq.z, lq.w)), yaw_of((mq.x, mq.y, mq.z, mq.w))
        self.assertAlmostEqual(local_yaw, model_yaw, delta=0.002, msg=(local_yaw, model_yaw))
        self.assertAlmostEqual(local_yaw, 1.5708, delta=0.005, msg=local_yaw)

        fix = rospy.wait_for_message("/mavros/global_position/global", NavSatFix, timeout=30.0)
        north = math.radians(fix.latitude - HOME_LAT) * 6378137.0
        east = math.radians(fix.longitude - HOME_LON) * 6378137.0 * math.cos(math.radians(HOME_LAT))
        self.assertAlmostEqual(north, -2.0, delta=0.05)
        self.assertAlmostEqual(east, 3.0, delta=0.05)


if __name__ == "__main__":
    rospy.init_node("px4_launch_args_test")
    rostest.rosrun("uav_sim_bridge", "px4_launch_args", LaunchArgsTest)
