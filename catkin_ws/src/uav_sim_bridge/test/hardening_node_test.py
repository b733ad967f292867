#!/usr/bin/env python3
"""rostest: no single packet or call wedges or kills the bridge (docs/mission.md, "Bad and abusive input").

Each test feeds one bad or abusive input to the running bridge, checks the refusal, then :meth:`assert_alive`:
a fresh pose, mavros connected, a MAVLink heartbeat on the GCS link, and a good setpoint that still moves the
vehicle (it hovers in OFFBOARD from the first check on, and each check moves it 1 m along x).
"""
import glob
import os
import signal
import socket
import struct
import threading
import time
import xmlrpc.client

os.environ.setdefault("MAVLINK20", "1")  # before pymavlink.mavutil picks its dialect

import rosgraph  # noqa: E402
import rospkg  # noqa: E402
import rospy  # noqa: E402
import rostest  # noqa: E402
from gazebo_msgs.msg import ModelState, ModelStates  # noqa: E402
from gazebo_msgs.srv import SetModelState  # noqa: E402
from mavros_msgs.msg import Waypoint  # noqa: E402
from mavros_msgs.msg import ParamValue  # noqa: E402
from mavros_msgs.srv import CommandHome, CommandLong, ParamGet, ParamSet, WaypointPush  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from sensor_msgs.msg import Image  # noqa: E402

from uav_common import listening  # noqa: E402
from uav_sim_bridge.testing import MavlinkGcs, MavrosTestBase  # noqa: E402

UNSUPPORTED_COMMAND = 31000  # MAV_CMD_USER_1: PX4 answers UNSUPPORTED
MOVES = 6000  # cube moves with the render child stopped: several socket buffers' worth (~100 bytes each)
MISSION_CAPACITY = 10000  # PX4 SITL's mission storage (uav_sim_bridge.fcu.mission.MAX_MISSION_ITEMS)


def tcpros_header(fields: dict) -> bytes:
    """A TCPROS connection header: each field length-prefixed, the whole too."""
    body = b"".join(struct.pack("<I", len(f"{k}={v}")) + f"{k}={v}".encode() for k, v in fields.items())
    return struct.pack("<I", len(body)) + body


def sim_node_pid() -> int:
    """The PID of /uav_sim_bridge, from its XML-RPC API."""
    uri = rosgraph.Master("/hardening").lookupNode("/uav_sim_bridge")
    code, msg, pid = xmlrpc.client.ServerProxy(uri).getPid("/hardening")
    return int(pid)


def render_children(pid: int) -> list:
    """The render worker's child processes of ``pid`` (multiprocessing spawn children; not its resource tracker)."""
    found = []
    for task in glob.glob(f"/proc/{pid}/task/*/children"):
        try:  # threads and children come and go while we read
            with open(task) as f:
                children = f.read().split()
        except FileNotFoundError:
            continue
        for child in children:
            try:
                with open(f"/proc/{child}/cmdline", "rb") as c:
                    if b"spawn_main" in c.read():
                        found.append(int(child))
            except FileNotFoundError:
                continue
    return found


def in_thread(work, timeout: float) -> bool:
    """Run ``work`` in a thread; False when it is still running after ``timeout`` s (a wedged bridge)."""
    thread = threading.Thread(target=work, daemon=True)
    thread.start()
    thread.join(timeout)
    return not thread.is_alive()


class HardeningTest(MavrosTestBase):
    probe = None
    target_x = 0.0

    @classmethod
    def setUpClass(cls):
        cls.probe = MavlinkGcs(int(rospy.get_param("~mavlink_port", 24551)), heartbeat_period=0.5)  # as a GCS
        for name in ("/gazebo/set_model_state", "/mavros/cmd/set_home"):
            rospy.wait_for_service(name, timeout=60.0)
        cls.set_model_state = rospy.ServiceProxy("/gazebo/set_model_state", SetModelState)
        cls.set_home = rospy.ServiceProxy("/mavros/cmd/set_home", CommandHome)
        cls.command = rospy.ServiceProxy("/mavros/cmd/command", CommandLong)
        cls.push = rospy.ServiceProxy("/mavros/mission/push", WaypointPush)

    @classmethod
    def tearDownClass(cls):
        cls.probe.close()

    def setUp(self):
        super().setUp()
        self.set_position_target(HardeningTest.target_x, 0.0, 2.0)
        self.start_stream(20.0)

    # --- the one check after every bad input ----------------------------------------------------------------

    def assert_alive(self, after: str) -> None:
        """Fresh pose, connected, a MAVLink heartbeat, and a good setpoint moves the vehicle (1 m along x)."""
        stamp = self.pose.header.stamp
        self.wait_for(lambda: self.pose.header.stamp > stamp, 20.0, f"a fresh pose after {after}")
        self.wait_for(lambda: self.state.connected, 20.0, f"mavros connected after {after}")
        heard = time.monotonic()
        self.wait_for(lambda: self.probe.heard_at.get("HEARTBEAT", 0.0) > heard, 20.0,
                      f"a MAVLink heartbeat after {after}")
        if self.state.mode != "OFFBOARD" or not self.state.armed:
            self.set_mode("OFFBOARD")
            self.arm()
        HardeningTest.target_x = 1.0 if HardeningTest.target_x < 0.5 else 0.0
        target = (HardeningTest.target_x, 0.0, 2.0)
        self.set_position_target(*target)
        self.wait_for(lambda: self.position_error(target) < 0.3, 60.0,
                      f"the vehicle at {target} (a good setpoint after {after})")

    def faults(self) -> dict:
        return rospy.get_param("/uav_sim_bridge/faults", {})

    # --- teleports --------------------------------------------------------------------------------------------

    def teleport(self, name, position=(0.0, 0.0, 2.0), linear=(0.0, 0.0, 0.0), angular=(0.0, 0.0, 0.0), via=None):
        state = ModelState(model_name=name, reference_frame="map")
        state.pose.position.x, state.pose.position.y, state.pose.position.z = position
        state.pose.orientation.w = 1.0
        state.twist.linear.x, state.twist.linear.y, state.twist.linear.z = linear
        state.twist.angular.x, state.twist.angular.y, state.twist.angular.z = angular
        return (via or self.set_model_state)(state)

    def test_a_huge_twist_or_a_far_teleport_is_refused(self):
        self.assert_alive("start")
        here = self.pose.pose.position
        for kwargs, words in (({"linear": (1e307, 0.0, 0.0)}, "100 m/s"), ({"angular": (0.0, 0.0, 1e6)}, "50 rad/s"),
                              ({"position": (5e4, 0.0, 2.0)}, "10000 m")):
            res = self.teleport("iris", **kwargs)
            self.assertFalse(res.success, f"set_model_state {kwargs} accepted: {res.status_message}")
            self.assertIn(words, res.status_message, kwargs)
        self.assertLess(abs(self.pose.pose.position.x - here.x), 1.0, f"the vehicle moved; {self.describe()}")
        self.assert_alive("a 1e307 m/s twist and a 50 km teleport")

    # --- homes --------------------------------------------------------------------------------------------

    def test_a_far_home_is_refused_on_both_sides(self):
        for lat, lon, alt in ((-47.0, -171.0, 488.0), (47.397742, 8.545594, 3e38)):
            res = self.set_home(current_gps=False, yaw=0.0, latitude=lat, longitude=lon, altitude=alt)
            self.assertFalse(res.success, f"cmd/set_home ({lat}, {lon}, {alt}) accepted")
            self.assertEqual(res.result, mavutil.mavlink.MAV_RESULT_DENIED, res)
        self.probe.take("COMMAND_ACK")
        self.probe.conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, 0,
                                              -47.0, -171.0, 488.0)
        self.wait_for(lambda: any(a.command == mavutil.mavlink.MAV_CMD_DO_SET_HOME for a in self.probe.acks), 20.0,
                      "DO_SET_HOME's ack")
        acks = [a for a in self.probe.take("COMMAND_ACK") if a.command == mavutil.mavlink.MAV_CMD_DO_SET_HOME]
        self.assertEqual(acks[0].result, mavutil.mavlink.MAV_RESULT_DENIED, acks)
        self.assert_alive("homes 10,000 km and 3e38 m away")

    # --- floods ---------------------------------------------------------------------------------------------

    def test_a_command_flood_does_not_grow_the_log(self):
        before = self.faults().get("log_lines_suppressed", 0)
        n = 600
        for _ in range(n):
            res = self.command(command=UNSUPPORTED_COMMAND)
            self.assertEqual(res.result, mavutil.mavlink.MAV_RESULT_UNSUPPORTED, res)
        self.wait_for(lambda: self.faults().get("log_lines_suppressed", 0) - before >= n - 100, 30.0,
                      lambda: f"~faults counting the suppressed lines: {self.faults()}")
        run_dir = os.path.join(rospkg.get_log_dir(), rospy.get_param("/run_id"))
        paths = glob.glob(os.path.join(run_dir, "uav_sim_bridge*.log"))
        lines = 0
        for path in paths:
            with open(path, errors="replace") as f:
                lines += sum(1 for line in f if f"command {UNSUPPORTED_COMMAND}" in line)
        # the first of a window are logged (so the log files are the right ones), the flood is not
        self.assertTrue(0 < lines < 150, f"{lines} log lines for {n} refused commands in {paths}")
        self.assert_alive(f"{n} refused commands")

    def test_a_stopped_render_child_is_replaced_while_cubes_move(self):
        frames = []  # the bridge renders only for a camera someone subscribes to
        sub = rospy.Subscriber("/depth_camera_frontal/rgb/image_raw", Image, lambda m: frames.append(m.header.stamp))
        self.wait_for(lambda: frames, 30.0, "a frontal frame")
        children = render_children(sim_node_pid())
        self.assertEqual(len(children), 1, f"render children of the simulator: {children}")
        stopped = children[0]
        cubes = [n for n in rospy.wait_for_message("/gazebo/model_states", ModelStates, 30.0).name if n != "iris"]
        self.assertTrue(cubes, "no cubes in /gazebo/model_states")
        os.kill(stopped, signal.SIGSTOP)
        try:
            answers = []

            def move_cubes():
                proxy = rospy.ServiceProxy("/gazebo/set_model_state", SetModelState, persistent=True)
                try:
                    for k in range(MOVES):
                        answers.append(self.teleport(cubes[k % len(cubes)], position=(5.0 + k % 7, 3.0, 0.0),
                                                     via=proxy).success)
                finally:
                    proxy.close()

            self.assertTrue(in_thread(move_cubes, 120.0), f"set_model_state blocked after {len(answers)} cube "
                                                          "moves with the render child stopped")
            self.assertTrue(all(answers), "a cube move was refused")
            self.wait_for(lambda: render_children(sim_node_pid()) not in ([], [stopped]), 60.0,
                          lambda: f"a new render child (now {render_children(sim_node_pid())}); ~faults "
                                  f"{self.faults()}")
            seen = len(frames)
            self.wait_for(lambda: len(frames) > seen + 3, 30.0, "fresh frontal frames from the new child")
            self.wait_for(lambda: self.faults().get("render_worker", {}).get("restarts", 0) >= 1, 30.0,
                          lambda: f"~faults counting the restart: {self.faults()}")
        finally:
            sub.unregister()
            if os.path.exists(f"/proc/{stopped}"):
                os.kill(stopped, signal.SIGCONT)
        self.assert_alive(f"a stopped render child and {MOVES} cube moves")

    # --- transports -----------------------------------------------------------------------------------------

    def test_no_socket_of_this_launch_listens_beyond_loopback(self):
        root = os.getppid()  # rostest: its master, roslaunch, every node of hardening.test and this test
        tree = listening.process_tree(root)
        self.assertIn(sim_node_pid(), tree, f"the simulator is not below rostest's PID {root}: {tree}")
        self.assertEqual(listening.sockets_beyond_loopback(root), [], "sockets reachable from the network")

    def test_an_oversized_tcpros_request_closes_that_connection_only(self):
        uri = rosgraph.Master("/hardening").lookupService("/gazebo/set_model_state")
        host, port = uri[len("rosrpc://"):].rsplit(":", 1)
        with socket.create_connection((host, int(port)), timeout=10.0) as sock:
            sock.sendall(tcpros_header({"callerid": "/hardening", "service": "/gazebo/set_model_state",
                                        "md5sum": SetModelState._md5sum}))
            self.assertTrue(sock.recv(65536), "no handshake answer")  # as a client, answered before the request
            sock.sendall(struct.pack("<I", 2 ** 31) + b"x" * 1024)  # a 2 GiB request announced
            closed_after = None
            start = time.monotonic()
            try:
                while sock.recv(65536):
                    pass
                closed_after = time.monotonic() - start
            except socket.timeout:
                pass
        self.assertIsNotNone(closed_after, "the bridge kept a connection announcing a 2 GiB frame open for 10 s")
        self.assertEqual(self.teleport("nonexistent_model").success, False)  # the service itself still answers
        self.assert_alive("a 2 GiB TCPROS frame announced")

    # --- parameters -----------------------------------------------------------------------------------------

    def test_a_parameter_value_beyond_its_type_is_refused_on_both_sides(self):
        name = "CAL_ACC0_ID"  # INT32 without a min/max in PX4's metadata
        before = rospy.ServiceProxy("/mavros/param/get", ParamGet)(param_id=name).value.integer
        self.probe.take("PARAM_VALUE")
        self.probe.conn.mav.param_set_send(1, 1, name.encode(), 3e9, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        self.probe.conn.mav.param_request_list_send(1, 1)
        got = {}

        def listed():
            for m in self.probe.take("PARAM_VALUE"):
                got[m.param_index] = m
            return got and len(got) >= next(iter(got.values())).param_count

        self.wait_for(listed, 60.0, lambda: f"every parameter after PARAM_SET {name}=3e9 ({len(got)} so far)")
        value = next(m.param_value for m in got.values() if m.param_id == name)
        value = struct.unpack("<i", struct.pack("<f", value))[0]  # PX4 sends integers bytewise in the float
        self.assertEqual(value, before, f"{name} changed by a refused 3e9")
        res = rospy.ServiceProxy("/mavros/param/set", ParamSet)(param_id=name, value=ParamValue(integer=2 ** 40))
        self.assertFalse(res.success, "mavros param/set 2^40 on an INT32 accepted")
        after = rospy.ServiceProxy("/mavros/param/get", ParamGet)(param_id=name).value.integer
        self.assertEqual(after, before, f"{name} changed by a refused 2^40")
        self.assert_alive(f"{name}=3e9 over MAVLink and 2^40 over mavros")

    # --- missions -------------------------------------------------------------------------------------------

    def test_a_mission_beyond_px4s_storage_is_refused_on_both_sides(self):
        wp = Waypoint(frame=Waypoint.FRAME_GLOBAL_REL_ALT, command=16, autocontinue=True, x_lat=47.397742,
                      y_long=8.545594, z_alt=5.0)
        res = self.push(start_index=0, waypoints=[wp] * (MISSION_CAPACITY + 1))
        self.assertFalse(res.success, f"mission/push of {MISSION_CAPACITY + 1} items accepted")
        self.probe.take("MISSION_ACK")
        self.probe.conn.mav.mission_count_send(1, 1, MISSION_CAPACITY + 1, 0)
        self.wait_for(lambda: self.probe.mission_acks, 20.0,
                      "the MISSION_ACK of an oversized MISSION_COUNT")
        acks = self.probe.take("MISSION_ACK")
        self.assertEqual(acks[0].type, mavutil.mavlink.MAV_MISSION_NO_SPACE, acks)
        self.assert_alive(f"missions of {MISSION_CAPACITY + 1} items")


if __name__ == "__main__":
    rospy.init_node("hardening")
    rostest.rosrun("uav_sim_bridge", "hardening", HardeningTest)
