"""Base class for the rostest integration tests (PX4 px4_it style): ready flags per topic, one bounded polling
loop, assertion messages that carry the state seen.

Used by the rostest nodes of uav_sim_bridge and drone_ml_main. Everything waits on simulated time only through
wall-clock-bounded loops, so a dead simulator fails a test instead of hanging it.
"""
from __future__ import annotations

import threading
import time
import unittest
from collections import deque
from typing import Callable, Dict, List, Optional, Sequence, Union

import rospy
from geometry_msgs.msg import PoseStamped, TwistStamped
from mavros_msgs.msg import ExtendedState, PositionTarget, State
from mavros_msgs.srv import CommandBool, CommandLong, CommandTOL, ParamGet, ParamSet, SetMode


WALL_TIMEOUT = 60.0  # s: default bound of every wait


class MavlinkGcs:
    """A pymavlink GCS on ``udpin`` (the port a bridge link streams to): a thread keeps the latest message per
    type, when each type was last heard, and every COMMAND_ACK, PARAM_VALUE, MISSION_ACK and LOCAL_POSITION_NED.

    :param port: the local UDP port the bridge's link streams to
    :param heartbeat_period: s (wall) between the GCS's own HEARTBEATs back to the link (None: send none)
    """

    def __init__(self, port: int, heartbeat_period: Optional[float] = None) -> None:
        from pymavlink import mavutil  # the caller sets MAVLINK20 first (it picks the dialect)

        self.mavutil = mavutil
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245, source_component=190)
        self.heartbeat_period = heartbeat_period
        self.latest: Dict[str, object] = {}
        self.heard_at: Dict[str, float] = {}  # time.monotonic() a type was last received
        self.acks: List[object] = []
        self.params: List[object] = []
        self.mission_acks: List[object] = []
        self.local_positions: deque = deque(maxlen=2000)
        self._kept = {"COMMAND_ACK": self.acks, "PARAM_VALUE": self.params, "MISSION_ACK": self.mission_acks,
                      "LOCAL_POSITION_NED": self.local_positions}
        self.lock = threading.RLock()  # wait() holds it while predicates call get()
        self._run = True
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        next_heartbeat = 0.0
        while self._run:
            if self.heartbeat_period is not None and time.monotonic() >= next_heartbeat:
                mav = self.mavutil.mavlink
                self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                next_heartbeat = time.monotonic() + self.heartbeat_period
            m = self.conn.recv_match(blocking=True, timeout=0.1 if self.heartbeat_period else 0.2)
            if m is None or m.get_type() == "BAD_DATA":
                continue
            with self.lock:
                self.latest[m.get_type()] = m
                self.heard_at[m.get_type()] = time.monotonic()
                kept = self._kept.get(m.get_type())
                if kept is not None:
                    kept.append(m)

    def get(self, type_: str):
        with self.lock:
            return self.latest.get(type_)

    def take(self, type_: str) -> List[object]:
        """The kept messages of ``type_`` received since the last take of it."""
        with self.lock:
            kept = self._kept[type_]
            got = list(kept)
            kept.clear()
        return got

    def wait(self, predicate, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                value = predicate()
            if value:
                return value
            time.sleep(0.02)
        raise AssertionError(f"MAVLink: timed out after {timeout:.0f} s waiting for {what}")

    def command(self, cmd: int, *params: float, timeout: float = 20.0) -> int:
        """COMMAND_LONG ``cmd``; its COMMAND_ACK's result."""
        p = list(params) + [0.0] * (7 - len(params))
        with self.lock:
            self.acks.clear()
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        ack = self.wait(lambda: next((a for a in self.acks if a.command == cmd), None), timeout,
                        f"COMMAND_ACK for MAV_CMD {cmd}")
        return ack.result

    def mode(self):
        from uav_sim_bridge.fcu import modes as px4_modes

        hb = self.get("HEARTBEAT")
        return None if hb is None else px4_modes.custom_to_mode(hb.custom_mode)

    def armed(self) -> bool:
        from uav_sim_bridge.fcu import modes as px4_modes

        hb = self.get("HEARTBEAT")
        return hb is not None and bool(hb.base_mode & px4_modes.MAV_MODE_FLAG_SAFETY_ARMED)

    def close(self) -> None:
        self._run = False
        self._thread.join(timeout=2.0)
        self.conn.close()


class MavrosVehicle:
    """One vehicle seen through mavros: the topics a flight test needs, bounded waits and service helpers.

    :param ns: mavros's namespace, e.g. "/mavros" or "/uav1/mavros"
    :param case: the test case whose assertions (and failure messages) the waits use
    """

    def __init__(self, ns: str, case: unittest.TestCase) -> None:
        self.ns = ns.rstrip("/")
        self.case = case
        self.ready: Dict[str, bool] = {"state": False, "extended_state": False, "pose": False, "velocity": False}
        self.state = State()
        self.extended_state = ExtendedState()
        self.pose = PoseStamped()
        self.velocity = TwistStamped()
        self._lock = threading.Lock()
        ns = self.ns
        self._subs = [
            rospy.Subscriber(f"{ns}/state", State, self._cb, "state"),
            rospy.Subscriber(f"{ns}/extended_state", ExtendedState, self._cb, "extended_state"),
            rospy.Subscriber(f"{ns}/local_position/pose", PoseStamped, self._cb, "pose"),
            rospy.Subscriber(f"{ns}/local_position/velocity_local", TwistStamped, self._cb, "velocity"),
        ]
        self.setpoint_pub = rospy.Publisher(f"{ns}/setpoint_raw/local", PositionTarget, queue_size=10)
        self.setpoint = PositionTarget()
        self._stream_on = False
        self._stream_thread: Optional[threading.Thread] = None
        for name in ("cmd/arming", "set_mode", "cmd/command", "cmd/takeoff", "cmd/land", "param/get", "param/set"):
            rospy.wait_for_service(f"{ns}/{name}", timeout=WALL_TIMEOUT)
        self.arming_srv = rospy.ServiceProxy(f"{ns}/cmd/arming", CommandBool)
        self.set_mode_srv = rospy.ServiceProxy(f"{ns}/set_mode", SetMode)
        self.command_srv = rospy.ServiceProxy(f"{ns}/cmd/command", CommandLong)
        self.takeoff_srv = rospy.ServiceProxy(f"{ns}/cmd/takeoff", CommandTOL)
        self.land_srv = rospy.ServiceProxy(f"{ns}/cmd/land", CommandTOL)
        self.param_get_srv = rospy.ServiceProxy(f"{ns}/param/get", ParamGet)
        self.param_set_srv = rospy.ServiceProxy(f"{ns}/param/set", ParamSet)
        self.wait_for(lambda: all(self.ready.values()), 60.0, f"all {ns} topics ready")

    def close(self) -> None:
        """Stop the setpoint stream and unsubscribe."""
        self.stop_stream()
        for s in self._subs:
            s.unregister()

    def _cb(self, msg, name: str) -> None:
        with self._lock:
            setattr(self, name, msg)
            self.ready[name] = True

    # --- the one polling loop -------------------------------------------------------------------------------

    def describe(self) -> str:
        """The vehicle state, for assertion messages."""
        p, v = self.pose.pose.position, self.velocity.twist.linear
        return (f"{self.ns}: mode={self.state.mode} armed={self.state.armed} "
                f"landed_state={self.extended_state.landed_state} "
                f"pos=({p.x:.3f}, {p.y:.3f}, {p.z:.3f}) vel=({v.x:.3f}, {v.y:.3f}, {v.z:.3f}) "
                f"t_sim={self.pose.header.stamp.to_sec():.2f}")

    def wait_for(self, predicate: Callable[[], bool], timeout: float, what: Union[str, Callable[[], str]],
                 period: float = 0.02) -> None:
        """Poll predicate (wall-clock bounded); fail with the state seen when it never holds. `what` may be a
        callable, read at the failure, for a message that carries what the predicate saw last."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not rospy.is_shutdown():
            if predicate():
                return
            time.sleep(period)
        what = what() if callable(what) else what
        self.case.fail(f"timed out after {timeout:.0f} s waiting for {what}; {self.describe()}")

    def sim_sleep(self, seconds: float, timeout: float = WALL_TIMEOUT) -> None:
        """Wait for `seconds` of simulated time (bounded by wall clock)."""
        start = rospy.get_time()
        self.wait_for(lambda: rospy.get_time() - start >= seconds, timeout, f"{seconds} s of sim time")

    # --- setpoints ----------------------------------------------------------------------------------------

    def set_position_target(self, x: float, y: float, z: float, yaw: float = 0.0) -> None:
        sp = PositionTarget(coordinate_frame=PositionTarget.FRAME_LOCAL_NED,
                            type_mask=(PositionTarget.IGNORE_VX | PositionTarget.IGNORE_VY | PositionTarget.IGNORE_VZ
                                       | PositionTarget.IGNORE_AFX | PositionTarget.IGNORE_AFY
                                       | PositionTarget.IGNORE_AFZ | PositionTarget.IGNORE_YAW_RATE))
        sp.position.x, sp.position.y, sp.position.z, sp.yaw = x, y, z, yaw
        self.setpoint = sp

    def start_stream(self, rate_hz: float = 20.0, send: Optional[Callable[[], None]] = None) -> None:
        """Publish self.setpoint at rate_hz (sim time) in a background thread, as an offboard client must; or call
        send() at that rate instead (a client streaming other setpoint topics)."""
        self._stream_on = True

        def publish_setpoint() -> None:
            sp = self.setpoint
            sp.header.stamp = rospy.Time.now()
            self.setpoint_pub.publish(sp)

        def loop() -> None:
            rate = rospy.Rate(rate_hz)
            while self._stream_on and not rospy.is_shutdown():
                (send or publish_setpoint)()
                try:
                    rate.sleep()
                except rospy.ROSInterruptException:
                    return

        self._stream_thread = threading.Thread(target=loop, daemon=True)
        self._stream_thread.start()

    def stop_stream(self) -> None:
        self._stream_on = False
        if self._stream_thread is not None:
            self._stream_thread.join(timeout=5.0)
            self._stream_thread = None

    # --- commands -----------------------------------------------------------------------------------------

    def set_mode(self, mode: str, expect: bool = True, timeout: float = 20.0) -> None:
        """mavros's set_mode answers mode_sent once the request is out; the FCU's answer is mavros/state: expect
        True waits for the mode there, False checks that it does not come (within 1 s of wall clock)."""
        res = self.set_mode_srv(base_mode=0, custom_mode=mode)
        if expect:
            self.case.assertTrue(res.mode_sent, f"set_mode {mode}: mavros sent nothing; {self.describe()}")
            self.wait_for(lambda: self.state.mode == mode, timeout, f"mode {mode}")
        elif res.mode_sent:
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                self.case.assertNotEqual(self.state.mode, mode, f"set_mode {mode} was accepted but should be "
                                                                f"refused; {self.describe()}")
                time.sleep(0.02)

    def arm(self, value: bool = True, expect: bool = True, timeout: float = 20.0) -> None:
        res = self.arming_srv(value=value)
        what = "arm" if value else "disarm"
        if expect:
            self.case.assertTrue(res.success, f"{what} refused; {self.describe()}")
            self.wait_for(lambda: self.state.armed == value, timeout, f"armed == {value}")
        else:
            self.case.assertFalse(res.success, f"{what} accepted but should be refused; {self.describe()}")

    def reset_world(self) -> None:
        """/gazebo/reset_world: vehicle disarmed on the ground at the origin, cubes moved; waits until settled."""
        from std_srvs.srv import Empty

        rospy.wait_for_service("/gazebo/reset_world", timeout=WALL_TIMEOUT)
        rospy.ServiceProxy("/gazebo/reset_world", Empty)()
        self.wait_for(lambda: not self.state.armed and self.extended_state.landed_state == 1
                      and self.speed() < 0.05 and abs(self.pose.pose.position.x) < 0.05
                      and abs(self.pose.pose.position.y) < 0.05, 30.0, "reset vehicle at rest at the origin")

    def position_error(self, target: Sequence[float]) -> float:
        p = self.pose.pose.position
        return max(abs(p.x - target[0]), abs(p.y - target[1]), abs(p.z - target[2]))

    def speed(self) -> float:
        v = self.velocity.twist.linear
        return (v.x * v.x + v.y * v.y + v.z * v.z) ** 0.5

    def wait_hold(self, target: Sequence[float], box: float, max_speed: float, timeout: float) -> None:
        """Wait until the vehicle is inside the box around target and slower than max_speed."""
        self.wait_for(lambda: self.position_error(target) <= box and self.speed() <= max_speed, timeout,
                      f"hold inside {box} m of {tuple(target)} at speed < {max_speed} m/s")


class MavrosTestBase(unittest.TestCase):
    """A test of the vehicle under ``mavros_ns``: :class:`MavrosVehicle`'s attributes and helpers are the test's
    own (``self.state``, ``self.arm()``, ``self.wait_for(...)``, ...)."""

    mavros_ns = "mavros"

    def setUp(self) -> None:
        self.vehicle = MavrosVehicle(f"/{self.mavros_ns}", self)

    def tearDown(self) -> None:
        self.vehicle.close()

    def __getattr__(self, name: str):
        # only reached for names the test case itself lacks; "vehicle" guards against recursion before setUp
        if name == "vehicle":
            raise AttributeError(name)
        return getattr(self.vehicle, name)
