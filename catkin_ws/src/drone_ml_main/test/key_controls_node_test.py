#!/usr/bin/env python3
"""rostest: key strings arm, take off, move along each axis in the commanded direction, and 'g -5 -2 4' reaches
the point and ends in AUTO.LOITER (thesis figure 2.21b); malformed strings change nothing."""
import math

import rospy
import rostest
from std_msgs.msg import String

from uav_common import frames
from uav_sim_bridge.testing import MavrosTestBase


class KeyControlsTest(MavrosTestBase):
    def setUp(self):
        super().setUp()
        self.keys = rospy.Publisher("/key_control", String, queue_size=10, latch=False)
        self.wait_for(lambda: self.keys.get_num_connections() > 0, 30.0, "publish_key_controls subscribed")
        rospy.sleep(0.5)

    def key(self, text: str) -> None:
        self.keys.publish(String(data=text))

    def xyz(self):
        p = self.pose.pose.position
        return (p.x, p.y, p.z)

    def yaw(self) -> float:
        o = self.pose.pose.orientation
        return frames.yaw_of((o.x, o.y, o.z, o.w))

    def test_keys_fly_the_drone(self):
        self.key("g 0 0 2")  # arms, OFFBOARD, takes off to (0, 0, 2), then AUTO.LOITER
        self.wait_for(lambda: self.state.armed, 30.0, "armed by 'g 0 0 2'")
        self.wait_hold((0.0, 0.0, 2.0), 0.07, 0.04, 120.0)
        self.wait_for(lambda: self.state.mode == "AUTO.LOITER", 30.0, "AUTO.LOITER after reaching the point")
        # bad input is ignored: the vehicle keeps holding
        self.key("g 1 two")
        self.key("zz")
        self.sim_sleep(1.0)
        self.assertLessEqual(self.position_error((0.0, 0.0, 2.0)), 0.1, self.describe())
        # each axis in the commanded direction (heading east: body forward = +x, left = +y)
        for press, axis, sign in (("w", 0, +1), ("s", 0, -1), ("a", 1, +1), ("d", 1, -1), ("Up", 2, +1),
                                  ("Down", 2, -1)):
            start = self.xyz()
            self.key(press)
            if press in ("s", "d", "Down"):
                self.key(press)  # the first opposite press stops the axis, the second reverses it
            self.sim_sleep(2.0)
            moved = self.xyz()[axis] - start[axis]
            self.key("q")
            self.sim_sleep(1.5)
            self.assertGreater(sign * moved, 0.5, f"'{press}' moved axis {axis} by {moved:.2f} m; {self.describe()}")
            self.assertEqual(self.state.mode, "OFFBOARD", self.describe())
        yaw0 = self.yaw()
        self.key("Left")
        self.sim_sleep(2.0)
        self.key("q")
        turned = frames.wrap_pi(self.yaw() - yaw0)
        self.assertGreater(turned, math.radians(30.0), f"'Left' turned {math.degrees(turned):.1f} deg")
        self.key("g -5 -2 4")  # thesis figure 2.21b
        self.wait_hold((-5.0, -2.0, 4.0), 0.07, 0.04, 120.0)
        self.wait_for(lambda: self.state.mode == "AUTO.LOITER", 30.0, "AUTO.LOITER at (-5, -2, 4)")


if __name__ == "__main__":
    rospy.init_node("key_controls_test")
    rostest.rosrun("drone_ml_main", "key_controls", KeyControlsTest)
