#!/usr/bin/env python3
"""rostest: offboard flight, failsafes, arming rules, RTL, mission and Gazebo services through mavros names; the
simulator node's documented interface against the one the master knows it has."""
import ast
import importlib.util
import itertools
import math
import re
import time
from typing import Dict, Set

import rosgraph
import rospy
import rostest
from gazebo_msgs.msg import ModelState
from gazebo_msgs.srv import GetModelState, SetModelState
from geometry_msgs.msg import PoseStamped
from mavros_msgs.msg import CommandCode, ExtendedState, ParamValue, PositionTarget, Waypoint, WaypointReached
from mavros_msgs.srv import WaypointClear, WaypointPush
from std_srvs.srv import Empty

from uav_sim_bridge.ros_messages import MASK_POSITION_YAW
from uav_sim_bridge.testing import MavrosTestBase


ON_GROUND = ExtendedState.LANDED_STATE_ON_GROUND
NODE = "/uav_sim_bridge"
CAMERAS = ("depth_camera_frontal", "depth_camera_downward")  # advertised with ~cameras false too
# What rospy itself gives every node (not the simulator's interface): its log topic and logger services, and
# the /clock subscription of a node under /use_sim_time.
ROSPY_OWN = {"publications": {"/rosout"}, "subscriptions": {"/clock"},
             "services": {f"{NODE}/get_loggers", f"{NODE}/set_logger_level"}}


def documented_interface() -> Dict[str, Set[str]]:
    """The names sim_node's module docstring lists under Published / Subscribed / Services, resolved as the node
    in the root namespace with the default ~mavros_ns resolves them (one vehicle, the primary)."""
    path = importlib.util.find_spec("uav_sim_bridge.sim_node").origin
    with open(path) as source:
        doc = ast.get_docstring(ast.parse(source.read()))
    sections = {"Published": "publications", "Subscribed": "subscriptions", "Services": "services"}
    lists: Dict[str, list] = {kind: [] for kind in sections.values()}
    kind = None
    for line in doc.splitlines():
        if line and not line[0].isspace():  # a heading: the list below it is of this kind, or of none
            kind = next((k for word, k in sections.items() if line.startswith(word)), None)
            lists.setdefault(kind, []).append(",")  # one list ends where the next heading begins
        elif kind is not None:
            lists[kind].append(line.strip())
    resolved: Dict[str, Set[str]] = {kind: set() for kind in sections.values()}
    for kind in resolved:
        for name in _names(" ".join(lists[kind]), kind):
            if name.startswith("<camera>/"):
                resolved[kind] |= {f"/{camera}/{name[len('<camera>/'):]}" for camera in CAMERAS}
            elif name.startswith("~"):
                resolved[kind].add(f"{NODE}/{name[1:]}")
            else:
                resolved[kind].add(name if name.startswith("/") else f"/mavros/{name}")
    return resolved


def _names(text: str, kind: str) -> Set[str]:
    """The names of a docstring list: comma-separated, each maybe followed by a (remark), which may span lines."""
    while re.search(r"\([^()]*\)", text):  # remarks, nested ones too
        text = re.sub(r"\s*\([^()]*\)", "", text)
    names = {item.strip().rstrip(".") for item in text.split(",") if item.strip()}
    bad = [n for n in names if not re.fullmatch(r"[~/]?[A-Za-z0-9_<>/]+", n)]
    assert not bad, f"not a name in sim_node's {kind} list: {bad}"
    return names


class BridgeFlightTest(MavrosTestBase):
    def setUp(self):
        super().setUp()
        self.reset_world()

    def takeoff_offboard(self, target=(0.0, 0.0, 2.0)):
        self.set_position_target(*target)
        self.start_stream(20.0)
        self.sim_sleep(1.0)
        self.set_mode("OFFBOARD")
        self.arm(True)
        self.wait_hold(target, 0.07, 0.04, 90.0)

    def land_and_disarm(self):
        self.set_mode("AUTO.LAND")
        self.wait_for(lambda: self.extended_state.landed_state == ON_GROUND, 120.0, "landed_state ON_GROUND")
        self.wait_for(lambda: not self.state.armed, 60.0, "auto-disarm after landing")

    def test_0_interface_is_the_documented_one(self):
        """Every topic the node publishes and subscribes and every service it offers, as the master knows them,
        is listed in sim_node's docstring, and everything listed there is live."""
        publications, subscriptions, services = rosgraph.Master("/bridge_flight_test").getSystemState()
        live = {kind: {name for name, nodes in entries if NODE in nodes} - ROSPY_OWN[kind]
                for kind, entries in (("publications", publications), ("subscriptions", subscriptions),
                                      ("services", services))}
        documented = documented_interface()
        self.assertGreaterEqual(len(documented["subscriptions"]), 11, documented)
        self.assertGreaterEqual(len(documented["services"]), 25, documented)
        for kind in live:
            self.assertEqual(sorted(live[kind] - documented[kind]), [], f"{kind} live but not in the docstring")
            self.assertEqual(sorted(documented[kind] - live[kind]), [], f"{kind} in the docstring but not live")

    def test_1_offboard_point_follow_and_land(self):
        """Thesis 2.5.2 / fig. 2.21: (0, 0, 2) then (-5, -2, 4), held in a 0.07 m box, slower than 0.04 m/s."""
        self.assertEqual(self.extended_state.landed_state, ON_GROUND, self.describe())
        self.takeoff_offboard((0.0, 0.0, 2.0))
        self.set_position_target(-5.0, -2.0, 4.0)
        self.wait_hold((-5.0, -2.0, 4.0), 0.07, 0.04, 120.0)
        self.sim_sleep(2.0)
        self.assertLessEqual(self.position_error((-5.0, -2.0, 4.0)), 0.07, self.describe())
        self.bad_setpoints_are_refused((-5.0, -2.0, 4.0))
        self.set_position_target(-5.0, -2.0, 4.0)
        self.start_stream(20.0)
        self.sim_sleep(0.5)
        self.set_mode("OFFBOARD")  # still answering services
        self.stop_stream()
        self.land_and_disarm()

    def bad_setpoints_are_refused(self, hold):
        """A stream of bad setpoints alone (NaN, inf, 1e9 m): each is refused, so the FCU sees no setpoint at all
        and its offboard-loss failsafe follows after COM_OF_LOSS_T (POSCTL, v1.16's COM_OBL_RC_ACT 0), while the
        vehicle holds where it was instead of flying toward 1e9."""
        values = itertools.cycle((float("nan"), float("inf"), 1e9))
        sent = [0]
        dropped_before = rospy.get_param("/uav_sim_bridge/setpoints_dropped", 0)

        def send_bad():
            bad = PositionTarget(coordinate_frame=PositionTarget.FRAME_LOCAL_NED, type_mask=MASK_POSITION_YAW)
            bad.position.x, bad.position.y, bad.position.z = next(values), 0.0, 3.0
            bad.header.stamp = rospy.Time.now()
            self.setpoint_pub.publish(bad)
            sent[0] += 1

        worst = [0.0]  # m, the largest distance from hold seen in any pose message

        def on_pose(msg):
            p = msg.pose.position
            worst[0] = max(worst[0], abs(p.x - hold[0]), abs(p.y - hold[1]), abs(p.z - hold[2]))

        watch = rospy.Subscriber("/mavros/local_position/pose", PoseStamped, on_pose)
        self.stop_stream()  # the valid stream stops: only bad setpoints arrive from now on
        self.start_stream(20.0, send=send_bad)
        try:
            self.wait_for(lambda: self.state.mode == "POSCTL", 30.0,
                          "offboard-loss failsafe under a stream of bad setpoints only")
            self.sim_sleep(2.0)
        finally:
            self.stop_stream()
            watch.unregister()
        self.assertTrue(self.state.armed, self.describe())
        self.assertLessEqual(worst[0], 0.1, f"moved {worst[0]:.3f} m: a bad setpoint obeyed; {self.describe()}")
        # every one of them was refused, and counted: ~setpoints_dropped follows once a second of sim time
        self.wait_for(lambda: rospy.get_param("/uav_sim_bridge/setpoints_dropped", 0) - dropped_before >= sent[0],
                      10.0, f"~setpoints_dropped to count all {sent[0]} bad setpoints")

    def test_2_arming_refusals_and_force_disarm(self):
        # Disarmed, PX4 takes any mode; arming then says no: OFFBOARD without a stream, AUTO.LAND (not armable).
        self.set_mode("OFFBOARD")
        self.arm(True, expect=False)
        self.set_mode("AUTO.LAND")
        self.arm(True, expect=False)
        self.assertFalse(self.set_mode_srv(base_mode=0, custom_mode="NOT_A_MODE").mode_sent)  # mavros cannot name it
        self.set_mode("AUTO.LOITER")
        self.takeoff_offboard((0.0, 0.0, 2.5))
        # Disarm is refused in the air; the force disarm (21196) is not.
        self.arm(False, expect=False)
        res = self.command_srv(command=400, param1=0.0, param2=21196.0)
        self.assertTrue(res.success, self.describe())
        self.wait_for(lambda: not self.state.armed, 10.0, "force disarm")
        self.stop_stream()
        self.wait_for(lambda: self.extended_state.landed_state == ON_GROUND, 60.0, "fall to the ground")

    def test_3_offboard_loss_failsafe_and_rtl(self):
        self.assertTrue(self.param_set_srv(param_id="COM_OBL_RC_ACT", value=ParamValue(integer=5)).success)
        self.assertTrue(self.param_set_srv(param_id="RTL_RETURN_ALT", value=ParamValue(real=4.0)).success)
        got = self.param_get_srv(param_id="RTL_RETURN_ALT")
        self.assertTrue(got.success)
        self.assertAlmostEqual(got.value.real, 4.0, places=3)
        self.assertFalse(self.param_get_srv(param_id="NO_SUCH_PARAM").success)
        self.takeoff_offboard((3.0, 2.0, 2.5))
        self.stop_stream()  # the offboard client dies: PX4 holds after COM_OF_LOSS_T
        self.wait_for(lambda: self.state.mode == "AUTO.LOITER", 30.0, "offboard-loss failsafe to AUTO.LOITER")
        self.sim_sleep(2.0)
        self.assertLessEqual(self.position_error((3.0, 2.0, 2.5)), 0.5, self.describe())
        self.set_mode("AUTO.RTL")
        self.wait_for(lambda: self.pose.pose.position.z >= 3.8, 60.0, "RTL climb to RTL_RETURN_ALT")
        self.wait_for(lambda: self.extended_state.landed_state == ON_GROUND, 180.0, "RTL landing")
        p = self.pose.pose.position
        self.assertLess(math.hypot(p.x, p.y), 0.5, f"RTL landed away from home; {self.describe()}")
        self.wait_for(lambda: not self.state.armed, 60.0, "auto-disarm after RTL")

    def test_4_mission_and_gazebo_services(self):
        rospy.wait_for_service("/mavros/mission/push", 30.0)
        push = rospy.ServiceProxy("/mavros/mission/push", WaypointPush)
        clear = rospy.ServiceProxy("/mavros/mission/clear", WaypointClear)
        self.assertTrue(clear().success)
        wps = [Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=CommandCode.NAV_TAKEOFF, z_alt=3.0, autocontinue=True),
               Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=CommandCode.NAV_WAYPOINT, x_lat=4.0, y_long=0.0,
                        z_alt=3.0, param2=0.5, autocontinue=True),
               Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=CommandCode.NAV_WAYPOINT, x_lat=4.0, y_long=4.0,
                        z_alt=3.0, param2=0.5, autocontinue=True),
               Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=CommandCode.NAV_LAND, x_lat=4.0, y_long=4.0,
                        z_alt=0.0, autocontinue=True)]
        self.assertTrue(push(start_index=0, waypoints=wps).success)
        reached = []
        closest = {1: 1e9, 2: 1e9}

        def on_pose(msg):
            for i, (x, y) in ((1, (4.0, 0.0)), (2, (4.0, 4.0))):
                d = math.hypot(msg.pose.position.x - x, msg.pose.position.y - y)
                if msg.pose.position.z > 2.0:
                    closest[i] = min(closest[i], d)

        subs = [rospy.Subscriber("/mavros/mission/reached", WaypointReached, lambda m: reached.append(m.wp_seq)),
                rospy.Subscriber("/mavros/local_position/pose", PoseStamped, on_pose)]
        self.set_mode("AUTO.MISSION")
        self.arm(True)
        self.wait_for(lambda: 3 in reached, 180.0, f"mission item 3 (NAV_LAND) reached; reached so far {reached}")
        self.wait_for(lambda: self.extended_state.landed_state == ON_GROUND, 120.0, "mission NAV_LAND")
        self.wait_for(lambda: not self.state.armed, 60.0, "auto-disarm after the mission")
        for s in subs:
            s.unregister()
        self.assertEqual(reached, sorted(reached), f"mission items reached out of order: {reached}")
        self.assertEqual(sorted(set(reached)), [0, 1, 2, 3], f"items reached: {reached}")
        # each waypoint was flown over within its acceptance radius (param2 = 0.5 m)
        self.assertLess(closest[1], 0.6, f"closest approach to (4, 0): {closest[1]:.2f} m")
        self.assertLess(closest[2], 0.6, f"closest approach to (4, 4): {closest[2]:.2f} m")
        p = self.pose.pose.position
        self.assertLess(math.hypot(p.x - 4.0, p.y - 4.0), 0.5, f"landed away from the LAND item; {self.describe()}")

        # Gazebo-named services: get/set model state, unknown model refused, pause/unpause stops the clock.
        get = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)
        set_ = rospy.ServiceProxy("/gazebo/set_model_state", SetModelState)
        cube = get(model_name="target_0", relative_entity_name="map")
        self.assertTrue(cube.success, cube.status_message)
        moved = ModelState(model_name="target_0", reference_frame="map")
        moved.pose.position.x, moved.pose.position.y, moved.pose.position.z = 10.0, 5.0, cube.pose.position.z
        moved.pose.orientation.w = 1.0
        self.assertTrue(set_(model_state=moved).success)
        after = get(model_name="target_0", relative_entity_name="map")
        self.assertAlmostEqual(after.pose.position.x, 10.0, places=3)
        bad = set_(model_state=ModelState(model_name="no_such_model"))
        self.assertFalse(bad.success)
        self.assertIn("no_such_model", bad.status_message)
        pause = rospy.ServiceProxy("/gazebo/pause_physics", Empty)
        unpause = rospy.ServiceProxy("/gazebo/unpause_physics", Empty)
        pause()
        t0 = rospy.get_time()
        time.sleep(1.0)
        self.assertAlmostEqual(rospy.get_time(), t0, delta=0.05, msg="sim time advanced while paused")
        unpause()
        self.sim_sleep(0.5, timeout=10.0)


if __name__ == "__main__":
    rospy.init_node("bridge_flight_test")
    rostest.rosrun("uav_sim_bridge", "bridge_flight", BridgeFlightTest)
