#!/usr/bin/env python3
"""rostest: the bridge as a PX4 SITL + mavros user's code sees it (run at rtf 1 and at rtf 0).

Written the way an offboard script or integration test for PX4 SITL is written, nothing bridge-specific: wait for
mavros to connect and publish the mission, set standard PX4 parameters, send one setpoint and switch to OFFBOARD
at once, fly waypoints tens of metres apart, land. The rtf-0 run adds attitude/thrust offboard (setpoint_raw and
setpoint_attitude), global setpoints, and missions with DO_CHANGE_SPEED and camera items over mavros and MAVLink.
"""
import math

import rospy
import rostest
from geographic_msgs.msg import GeoPoseStamped
from geometry_msgs.msg import PoseStamped, Quaternion, TwistStamped
from mavros_msgs.msg import (VFR_HUD, Altitude, AttitudeTarget, CameraImageCaptured, CommandCode, EstimatorStatus,
                             GlobalPositionTarget, HomePosition, Param, ParamValue, RCIn, State, StatusText, Thrust,
                             Waypoint, WaypointList, WaypointReached)
from mavros_msgs.srv import (CommandHome, CommandInt, CommandTriggerControl, ParamPull, ParamPush, WaypointClear,
                             WaypointPush, WaypointSetCurrent)
from pymavlink import mavutil
from sensor_msgs.msg import BatteryState, NavSatFix, TimeReference
from std_msgs.msg import Float64

from uav_common.frames import quat_from_euler
from uav_sim_bridge.testing import MavrosTestBase


MISSION_FRAME, REL_ALT = Waypoint.FRAME_MISSION, Waypoint.FRAME_GLOBAL_REL_ALT
ON_GROUND = 1


class Px4ClientTest(MavrosTestBase):
    def setUp(self):
        super().setUp()
        self.events = {"param_value": [], "statustext": [], "reached": [], "images": []}
        self._extra = [
            rospy.Subscriber("/mavros/param/param_value", Param, self.events["param_value"].append),
            rospy.Subscriber("/mavros/statustext/recv", StatusText, self.events["statustext"].append),
            rospy.Subscriber("/mavros/mission/reached", WaypointReached, self.events["reached"].append),
            rospy.Subscriber("/mavros/camera/image_captured", CameraImageCaptured, self.events["images"].append),
        ]
        self.pose_pub = rospy.Publisher("/mavros/setpoint_position/local", PoseStamped, queue_size=10)
        self.wait_for(lambda: all(s.get_num_connections() for s in self._extra), 10.0, "event topics connected")

    def tearDown(self):
        for s in self._extra:
            s.unregister()
        super().tearDown()

    # --- helpers --------------------------------------------------------------------------------------------

    def param_set(self, name, value, expect=True):
        pv = ParamValue(integer=value, real=0.0) if isinstance(value, int) else ParamValue(integer=0, real=value)
        res = self.param_set_srv(param_id=name, value=pv)
        self.assertEqual(res.success, expect, f"param/set {name}={value}: success={res.success}; {self.describe()}")
        return res

    def home(self):
        return rospy.wait_for_message("/mavros/home_position/home", HomePosition, timeout=30.0)

    def latlon(self, east, north):
        """Latitude, longitude of a local ENU point (the home position's tangent plane)."""
        h = self.home()
        lat = h.geo.latitude + math.degrees((north - h.position.y) / 6378137.0)
        lon = h.geo.longitude + math.degrees((east - h.position.x)
                                             / (6378137.0 * math.cos(math.radians(h.geo.latitude))))
        return lat, lon

    def pose_setpoint(self, x, y, z, yaw=0.0):
        sp = PoseStamped()
        sp.header.stamp = rospy.Time.now()
        sp.pose.position.x, sp.pose.position.y, sp.pose.position.z = x, y, z
        sp.pose.orientation = Quaternion(*quat_from_euler(0.0, 0.0, yaw))
        return sp

    @staticmethod
    def _stamped(pub, msg):
        msg.header.stamp = rospy.Time.now()
        pub.publish(msg)

    def land_and_disarm(self):
        self.set_mode("AUTO.LAND")
        self.wait_for(lambda: self.extended_state.landed_state == ON_GROUND, 180.0, "landed")
        self.wait_for(lambda: not self.state.armed, 60.0, "auto-disarm after landing")

    # --- tests ----------------------------------------------------------------------------------------------

    def test_1_connects_like_mavros(self):
        state = rospy.wait_for_message("/mavros/state", State, timeout=30.0)
        self.assertTrue(state.connected)
        wl = rospy.wait_for_message("/mavros/mission/waypoints", WaypointList, timeout=30.0)  # latched, empty
        self.assertEqual(len(wl.waypoints), 0, wl)
        self.assertGreater(self.home().geo.latitude, 47.0)
        names = rospy.get_param("/mavros/param")  # mavros pulls every parameter after connecting
        self.assertGreater(len(names), 1000)
        self.assertEqual(names["SYS_AUTOSTART"], 10015)  # the gazebo-classic Iris airframe
        rospy.wait_for_service("/mavros/param/pull", timeout=30.0)
        res = rospy.ServiceProxy("/mavros/param/pull", ParamPull)(force_pull=True)
        self.assertTrue(res.success and res.param_received == len(names), res)
        self.wait_for(lambda: len(self.events["param_value"]) >= len(names), 30.0, "param_value for every parameter")
        for topic, msg_type in (("global_position/compass_hdg", Float64), ("global_position/raw/fix", NavSatFix),
                                ("global_position/raw/gps_vel", TwistStamped), ("vfr_hud", VFR_HUD),
                                ("time_reference", TimeReference), ("estimator_status", EstimatorStatus),
                                ("rc/in", RCIn), ("altitude", Altitude), ("battery", BatteryState)):
            rospy.wait_for_message(f"/mavros/{topic}", msg_type, timeout=10.0)
        hdg = rospy.wait_for_message("/mavros/global_position/compass_hdg", Float64, timeout=10.0).data
        self.assertAlmostEqual(hdg, 90.0, delta=1.0)  # yaw 0 ENU (facing east) is heading 90 deg

    def test_2_sets_standard_px4_parameters(self):
        for name, value in (("COM_RCL_EXCEPT", 4), ("NAV_DLL_ACT", 0), ("COM_ARM_WO_GPS", 1),
                            ("CBRK_SUPPLY_CHK", 894281), ("NAV_RCL_ACT", 1), ("MPC_XY_CRUISE", 6.0)):
            res = self.param_set(name, value)
            got = res.value.integer if isinstance(value, int) else res.value.real
            self.assertAlmostEqual(got, value, places=4)
            self.wait_for(lambda n=name: any(p.param_id == n for p in self.events["param_value"]), 10.0,
                          f"param_value for {name}")
            self.assertEqual(rospy.get_param(f"/mavros/param/{name}"), value)
        # param/push sends what is on the parameter server (mavros semantics): known names only
        rospy.set_param("/mavros/param/MPC_XY_VEL_MAX", 9.0)
        rospy.set_param("/mavros/param/NO_SUCH_PARAM", 3)
        res = rospy.ServiceProxy("/mavros/param/push", ParamPush)()
        self.assertTrue(res.success and res.param_transfered >= 1000, res)
        self.assertAlmostEqual(self.param_get_srv(param_id="MPC_XY_VEL_MAX").value.real, 9.0, places=4)
        rospy.delete_param("/mavros/param/NO_SUCH_PARAM")
        self.param_set("MPC_XY_VEL_MAX", 12.0)
        self.param_set("NO_SUCH_PARAM", 1, expect=False)
        res = self.param_set("MPC_XY_CRUISE", 1.0, expect=False)  # PX4's range starts at 3 m/s
        self.assertAlmostEqual(res.value.real, 6.0, places=4)
        self.param_set("MPC_XY_CRUISE", 5.0)

    def test_3_offboard_after_one_setpoint_flies_a_path_and_lands(self):
        self.assertEqual(self.extended_state.landed_state, ON_GROUND, self.describe())
        self.pose_pub.publish(self.pose_setpoint(0.0, 0.0, 5.0))  # one setpoint, then OFFBOARD at once
        self.wait_for(lambda: self.pose_pub.get_num_connections() > 0, 10.0, "setpoint subscriber")
        self.pose_pub.publish(self.pose_setpoint(0.0, 0.0, 5.0))
        self.sim_sleep(0.05)
        self.set_mode("OFFBOARD")
        target = [(0.0, 0.0, 5.0)]
        self.start_stream(20.0, lambda: self.pose_pub.publish(self.pose_setpoint(*target[0])))
        self.arm(True)
        for wp in ((0.0, 0.0, 5.0), (25.0, 0.0, 5.0), (25.0, 25.0, 6.0), (0.0, 25.0, 5.0), (0.0, 0.0, 5.0)):
            target[0] = wp
            self.wait_for(lambda w=wp: self.position_error(w) < 0.5, 90.0, f"waypoint {wp}")
        self.stop_stream()
        self.land_and_disarm()


class Px4ClientExtendedTest(Px4ClientTest):
    """The rtf-0 run: the same, plus attitude/thrust offboard and missions over mavros and MAVLink."""

    def test_4_attitude_thrust_offboard_climbs_and_crosses_a_boundary(self):
        """PX4's attctl integration test: a tilted attitude at thrust 0.7 must climb and cross a boundary."""
        self.reset_world()
        att_pub = rospy.Publisher("/mavros/setpoint_raw/attitude", AttitudeTarget, queue_size=10)
        pose_pub = rospy.Publisher("/mavros/setpoint_attitude/attitude", PoseStamped, queue_size=10)
        thrust_pub = rospy.Publisher("/mavros/setpoint_attitude/thrust", Thrust, queue_size=10)
        self.wait_for(lambda: all(p.get_num_connections() for p in (att_pub, pose_pub, thrust_pub)), 10.0, "subs")
        sp = AttitudeTarget(type_mask=AttitudeTarget.IGNORE_ROLL_RATE | AttitudeTarget.IGNORE_PITCH_RATE
                            | AttitudeTarget.IGNORE_YAW_RATE, thrust=0.7)
        sp.orientation = Quaternion(*quat_from_euler(-0.25, 0.15, 0.0))
        self._stamped(att_pub, sp)
        self.sim_sleep(0.05)
        self.set_mode("OFFBOARD")  # one attitude setpoint is enough
        send = [lambda: self._stamped(att_pub, sp)]
        self.start_stream(20.0, lambda: send[0]())
        self.arm(True)
        p = lambda: self.pose.pose.position  # noqa: E731
        self.wait_for(lambda: p().x > 20.0 and p().y > 10.0 and p().z > 10.0, 60.0, "boundary x>20, y>10, z>10")
        # bad ones (zero quaternion, NaN, thrust > 1) are refused and the stream goes on
        for q, thrust in (((0, 0, 0, 0), 0.5), ((math.nan, 0, 0, 1), 0.5), ((0, 0, 0, 1), 1.5)):
            bad = AttitudeTarget(type_mask=7, thrust=thrust, orientation=Quaternion(*q))
            self._stamped(att_pub, bad)
        self.sim_sleep(0.5)
        self.assertEqual(self.state.mode, "OFFBOARD", self.describe())
        # setpoint_attitude/attitude + thrust, level at MPC_THR_HOVER: the climb no longer accelerates
        hover = self.param_get_srv(param_id="MPC_THR_HOVER").value.real
        level, thrust = self.pose_setpoint(0.0, 0.0, 0.0), Thrust(thrust=hover)

        def pair():
            level.header.stamp = thrust.header.stamp = rospy.Time.now()  # mavros pairs the two by their stamps
            pose_pub.publish(level)
            thrust_pub.publish(thrust)

        send[0] = pair
        self.sim_sleep(1.0)
        vz0 = self.velocity.twist.linear.z
        self.sim_sleep(2.0)
        accel = (self.velocity.twist.linear.z - vz0) / 2.0
        self.assertTrue(-2.0 < accel < 0.3, f"vertical acceleration {accel:.2f} m/s^2; {self.describe()}")
        self.assertEqual(self.state.mode, "OFFBOARD", self.describe())
        self.stop_stream()
        self.reset_world()

    def _speed_items(self):
        """takeoff, DO_CHANGE_SPEED 3 m/s, camera every 5 m, a waypoint 30 m east, camera off, mount and shot,
        land there: what a QGroundControl survey or a MAVSDK mission with a speed sends."""
        lat, lon = self.latlon(30.0, 0.0)
        C = CommandCode
        wp = lambda cmd, frame, p=(0, 0, 0, 0), x=0.0, y=0.0, z=0.0: Waypoint(  # noqa: E731
            frame=frame, command=cmd, autocontinue=True, param1=p[0], param2=p[1], param3=p[2], param4=p[3],
            x_lat=x, y_long=y, z_alt=z)
        return [wp(C.NAV_TAKEOFF, REL_ALT, z=5.0), wp(C.DO_CHANGE_SPEED, MISSION_FRAME, (1, 3.0, -1, 0)),
                wp(C.DO_SET_CAM_TRIGG_DIST, MISSION_FRAME, (5.0, 0, 1, 0)),
                wp(C.NAV_WAYPOINT, REL_ALT, x=lat, y=lon, z=5.0),
                wp(C.DO_SET_CAM_TRIGG_DIST, MISSION_FRAME), wp(C.DO_MOUNT_CONTROL, MISSION_FRAME, (-90, 0, 0, 0)),
                wp(C.DO_DIGICAM_CONTROL, MISSION_FRAME, (0, 0, 0, 0), x=1.0),
                wp(C.NAV_LAND, REL_ALT, x=lat, y=lon, z=0.0)]

    def test_5_mission_with_speed_and_camera_items_over_mavros(self):
        self.reset_world()
        push = rospy.ServiceProxy("/mavros/mission/push", WaypointPush)
        turns = Waypoint(frame=REL_ALT, command=CommandCode.NAV_LOITER_TURNS, x_lat=47.39, y_long=8.54, z_alt=5.0)
        self.assertFalse(push(start_index=0, waypoints=[turns]).success, "PX4 v1.14+ refuses NAV_LOITER_TURNS")
        items = self._speed_items()
        res = push(start_index=0, waypoints=items)
        self.assertTrue(res.success and res.wp_transfered == len(items), res)
        wl = rospy.wait_for_message("/mavros/mission/waypoints", WaypointList, timeout=10.0)
        self.assertEqual([w.command for w in wl.waypoints], [w.command for w in items])
        del self.events["reached"][:], self.events["images"][:]
        top = [0.0]
        watch = rospy.Subscriber("/mavros/local_position/velocity_local", TwistStamped,
                                 lambda m: top.__setitem__(0, max(top[0], math.hypot(m.twist.linear.x,
                                                                                     m.twist.linear.y))))
        self.set_mode("AUTO.MISSION")
        self.arm(True)
        self.wait_for(lambda: len(items) - 1 in [r.wp_seq for r in self.events["reached"]], 180.0, "mission done")
        self.wait_for(lambda: not self.state.armed, 60.0, "disarmed after the mission's landing")
        watch.unregister()
        self.assertEqual(sorted({r.wp_seq for r in self.events["reached"]}), list(range(len(items))))
        self.assertLess(top[0], 3.3, f"DO_CHANGE_SPEED 3 m/s, flew {top[0]:.2f} m/s")
        self.assertGreater(top[0], 2.5)
        self.assertTrue(6 <= len(self.events["images"]) <= 10, [i.image_index for i in self.events["images"]])
        self.assertTrue(any("DO_MOUNT_CONTROL accepted, no effect" in s.text for s in self.events["statustext"]))
        rospy.ServiceProxy("/mavros/mission/clear", WaypointClear)()

    def test_6_mission_over_mavlink(self):
        port = rospy.get_param("~mavlink_port")
        conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245)
        conn.wait_heartbeat(timeout=30)
        m = conn.mav

        def upload(items):
            m.mission_count_send(1, 1, len(items), 0)
            while True:
                msg = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True,
                                      timeout=10)
                self.assertIsNotNone(msg, "no mission handshake")
                if msg.get_type() == "MISSION_ACK":
                    return msg.type
                w = items[msg.seq]
                is_global = w.frame == REL_ALT
                m.mission_item_int_send(1, 1, msg.seq, 6 if is_global else w.frame, w.command, 0, 1, w.param1,
                                        w.param2, w.param3, w.param4,
                                        int(w.x_lat * 1e7) if is_global else int(w.x_lat),
                                        int(w.y_long * 1e7) if is_global else int(w.y_long), w.z_alt, 0)

        servo = Waypoint(frame=MISSION_FRAME, command=183, param1=1, param2=1500)
        self.assertEqual(upload([servo]), mavutil.mavlink.MAV_MISSION_UNSUPPORTED)  # DO_SET_SERVO: not in PX4 v1.14+
        items = self._speed_items()
        self.assertEqual(upload(items), mavutil.mavlink.MAV_MISSION_ACCEPTED)
        self.sim_sleep(0.5)  # mavros shows a mission uploaded by another client, too
        wl = rospy.wait_for_message("/mavros/mission/waypoints", WaypointList, timeout=10.0)
        self.assertEqual([w.command for w in wl.waypoints], [w.command for w in items])
        m.mission_request_list_send(1, 1, 0)
        count = conn.recv_match(type="MISSION_COUNT", blocking=True, timeout=10)
        self.assertEqual(count.count, len(items), wl)
        m.mission_request_int_send(1, 1, 1, 0)
        speed = conn.recv_match(type="MISSION_ITEM_INT", blocking=True, timeout=10)
        self.assertEqual((speed.command, speed.frame, speed.param2), (178, 2, 3.0))
        conn.close()

    def test_7_global_setpoints_gcs_commands_home_and_mission_current(self):
        self.reset_world()
        home = self.home()
        geo_pub = rospy.Publisher("/mavros/setpoint_position/global", GeoPoseStamped, queue_size=10)
        raw_pub = rospy.Publisher("/mavros/setpoint_raw/global", GlobalPositionTarget, queue_size=10)
        self.wait_for(lambda: geo_pub.get_num_connections() and raw_pub.get_num_connections(), 10.0, "subscribers")
        geo = GeoPoseStamped()
        geo.pose.position.latitude, geo.pose.position.longitude = self.latlon(5.0, 5.0)
        geo.pose.position.altitude = home.geo.altitude + 4.0  # AMSL, as mavros sends it (GLOBAL_INT)
        geo.pose.orientation.w = 1.0
        self._stamped(geo_pub, geo)
        self.sim_sleep(0.05)
        self.set_mode("OFFBOARD")
        send = [lambda: self._stamped(geo_pub, geo)]
        self.start_stream(20.0, lambda: send[0]())
        self.arm(True)
        self.wait_for(lambda: self.position_error((5.0, 5.0, home.position.z + 4.0)) < 0.3, 60.0, "global pose")
        G = GlobalPositionTarget
        raw = G(coordinate_frame=G.FRAME_GLOBAL_REL_ALT, type_mask=G.IGNORE_VX | G.IGNORE_VY | G.IGNORE_VZ
                | G.IGNORE_AFX | G.IGNORE_AFY | G.IGNORE_AFZ | G.IGNORE_YAW_RATE)
        raw.latitude, raw.longitude = self.latlon(10.0, 0.0)
        raw.altitude = 3.0
        send[0] = lambda: self._stamped(raw_pub, raw)  # the same stream goes on with the other setpoint kind
        self.wait_for(lambda: self.position_error((10.0, 0.0, home.position.z + 3.0)) < 0.3, 60.0, "raw global")
        self.stop_stream()
        # a GCS "go to": COMMAND_INT DO_REPOSITION with the change-mode flag -> AUTO.LOITER flying there
        lat, lon = self.latlon(0.0, 10.0)
        res = rospy.ServiceProxy("/mavros/cmd/command_int", CommandInt)(
            frame=6, command=CommandCode.DO_REPOSITION, param1=-1, param2=1, param4=math.nan,
            x=int(lat * 1e7), y=int(lon * 1e7), z=5.0)
        self.assertTrue(res.success, self.describe())
        # settled, not just passing: the approach overshoots, and a home set on the way in would be elsewhere
        self.wait_for(lambda: self.state.mode == "AUTO.LOITER" and self.speed() < 0.1
                      and self.position_error((0.0, 10.0, home.position.z + 5.0)) < 0.3, 60.0, "reposition")
        here = self.pose.pose.position
        res = rospy.ServiceProxy("/mavros/home_position/set", CommandHome)(current_gps=True)
        self.assertTrue(res.success, res)
        seen = [None]

        def home_is_here() -> bool:
            seen[0] = self.home().position
            return abs(seen[0].x - here.x) < 0.3 and abs(seen[0].y - here.y) < 0.3

        self.wait_for(home_is_here, 10.0, lambda: f"home moved to ({here.x:.2f}, {here.y:.2f}), last seen {seen[0]}")
        res = rospy.ServiceProxy("/mavros/cmd/trigger_control", CommandTriggerControl)(trigger_enable=True)
        self.assertTrue(res.success, res)
        # mission/set_current
        wps = [Waypoint(frame=REL_ALT, command=CommandCode.NAV_WAYPOINT, autocontinue=True, x_lat=la, y_long=lo,
                        z_alt=5.0) for la, lo in (self.latlon(0, 10), self.latlon(5, 10), self.latlon(5, 15))]
        self.assertTrue(rospy.ServiceProxy("/mavros/mission/push", WaypointPush)(start_index=0, waypoints=wps).success)
        self.assertTrue(rospy.ServiceProxy("/mavros/mission/set_current", WaypointSetCurrent)(wp_seq=2).success)
        self.wait_for(lambda: rospy.wait_for_message("/mavros/mission/waypoints", WaypointList,
                                                     timeout=5.0).current_seq == 2, 10.0, "current item 2")
        self.assertFalse(rospy.ServiceProxy("/mavros/mission/set_current", WaypointSetCurrent)(wp_seq=7).success)
        rospy.ServiceProxy("/mavros/mission/clear", WaypointClear)()
        self.reset_world()


if __name__ == "__main__":
    rospy.init_node("px4_client_test")
    extended = rospy.get_param("~extended", False)
    rostest.rosrun("uav_sim_bridge", "px4_client", Px4ClientExtendedTest if extended else Px4ClientTest)
