"""Commander: the thesis's mavros client: UAV state reading and flight-mode / setpoint methods (thesis 2.4, figures
2.17 and 2.18).

Node ``commander`` (scripts/commander.py, :mod:`drone_ml_main.nodes.commander`) runs
:meth:`Commander.updateStateAct` and logs the DroneState at 1 Hz. Other nodes build a :class:`Commander` after
``rospy.init_node``. The simulator's services (move a model, its true position, pause / unpause the physics) are
the other client's: :class:`drone_ml_main.control.sim_services.SimulatorServices`.

Parameters (drone_ml_main.params: private ~name, then global name, then config/Iris_param.yaml):
    ~service_timeout (float, s, default 5.0): wait for a service / for its answer before giving up.
    ~publishkey_rate (float, Hz, default 20.0): rate of the setpoint stream on setpoint_raw/local.
    ~position_noise_sigma (float, m, default 0.0): sigma of the noise on the local x, y position (thesis 6.2.1).
    ~noise_seed (int, default 0): seed of that noise.
Names (drone_ml_main.names, private, read when the node built the Commander): ~mavros_ns (default mavros,
relative: /mavros/... in the root namespace, /uav1/mavros/... in uav1), ~map_frame and ~base_frame (default map,
base_link: the setpoints' frame_id).

Subscribed topics (under ``~mavros_ns``), by updateStateAct():
    mavros/state (mavros_msgs/State): FCU connection, armed flag, mode -> ``self.state``.
    mavros/extended_state (mavros_msgs/ExtendedState): landed state -> ``self.landed_state``.
    mavros/local_position/pose (geometry_msgs/PoseStamped, map ENU, m): position, attitude.
    mavros/local_position/velocity_local (geometry_msgs/TwistStamped, map ENU, m/s): linear velocity.
    mavros/global_position/global (sensor_msgs/NavSatFix, deg, m): GLOBAL_position.
    mavros/global_position/rel_alt (std_msgs/Float64, m): rel_alt.
    mavros/imu/data (sensor_msgs/Imu, rad/s): angular velocity.

Published topics:
    mavros/setpoint_raw/local (mavros_msgs/PositionTarget): the current target, re-sent at publishkey_rate once
    any setpoint method or setOffboardMode has been called (OFFBOARD needs a live stream). mavros conventions:
    FRAME_LOCAL_NED carries local ENU positions (m) and ENU yaw (rad, CCW from east); FRAME_BODY_NED carries
    velocities in the yaw-rotated FLU command frame (m/s) and yaw rate (rad/s, CCW > 0).

Services called (under ``~mavros_ns``; each waits at most service_timeout for the service and for the answer,
returns True/False and logs why on failure):
    mavros/cmd/arming (mavros_msgs/CommandBool): setArm, setDisarm.
    mavros/cmd/command (mavros_msgs/CommandLong): setForceDisarm (MAV_CMD_COMPONENT_ARM_DISARM, 21196).
    mavros/set_mode (mavros_msgs/SetMode): setHoldMode (AUTO.LOITER), setOffboardMode (OFFBOARD),
        setAutoLandMode (AUTO.LAND), setAutoRTLMode (AUTO.RTL).
"""
from __future__ import annotations

import copy
import math
import threading
import time
from typing import Any, List, Optional, Tuple

import rospy
from geometry_msgs.msg import PoseStamped, TwistStamped
from mavros_msgs.msg import ExtendedState, PositionTarget, State
from mavros_msgs.srv import CommandBool, CommandBoolRequest, CommandLong, CommandLongRequest, SetMode, SetModeRequest
from sensor_msgs.msg import Imu, NavSatFix
from std_msgs.msg import Float64, Header

from drone_ml_main import params, protocol
from drone_ml_main.control.drone_state import PositionNoise, compose_drone_state
from drone_ml_main.control.service_call import call_service
from drone_ml_main.control.stamped_buffer import StampedBuffer
from drone_ml_main.msg import DroneState
from drone_ml_main.names import VehicleNames


MODE_OFFBOARD = "OFFBOARD"
MODE_LOITER = "AUTO.LOITER"
MODE_LAND = "AUTO.LAND"
MODE_RTL = "AUTO.RTL"

MAV_CMD_COMPONENT_ARM_DISARM = 400
FORCE_DISARM_MAGIC = 21196.0  # param2 that makes PX4 disarm even in flight

# type_mask values of mavros_msgs/PositionTarget for the three kinds of setpoint used.
_IGNORE_ACCEL = PositionTarget.IGNORE_AFX | PositionTarget.IGNORE_AFY | PositionTarget.IGNORE_AFZ
_IGNORE_POS = PositionTarget.IGNORE_PX | PositionTarget.IGNORE_PY | PositionTarget.IGNORE_PZ
_IGNORE_VEL = PositionTarget.IGNORE_VX | PositionTarget.IGNORE_VY | PositionTarget.IGNORE_VZ
VELOCITY_TYPE_MASK = _IGNORE_POS | _IGNORE_ACCEL | PositionTarget.IGNORE_YAW
POSITION_TYPE_MASK = _IGNORE_VEL | _IGNORE_ACCEL | PositionTarget.IGNORE_YAW | PositionTarget.IGNORE_YAW_RATE
POSITION_YAW_TYPE_MASK = _IGNORE_VEL | _IGNORE_ACCEL | PositionTarget.IGNORE_YAW_RATE
# hold x, y and yaw, climb at vz: the control node's hover with the downward camera's z PID (thesis 5.1.2)
HOLD_XY_VZ_TYPE_MASK = (PositionTarget.IGNORE_PZ | PositionTarget.IGNORE_VX | PositionTarget.IGNORE_VY | _IGNORE_ACCEL
                        | PositionTarget.IGNORE_YAW_RATE)

# PX4 accepts OFFBOARD only while setpoints arrive: send this many before asking (0.5 s at 20 Hz).
OFFBOARD_PRESTREAM_MSGS = 10


def velocity_setpoint(vx: float, vy: float, vz: float, yaw_rate: float,
                      frame_id: str = protocol.BASE_FRAME) -> PositionTarget:
    """Velocity + yaw-rate setpoint in the yaw-rotated command frame (FRAME_BODY_NED, FLU axes), m/s, rad/s;
    ``frame_id``: the vehicle's body frame."""
    target = PositionTarget()
    target.header.frame_id = frame_id
    target.coordinate_frame = PositionTarget.FRAME_BODY_NED
    target.type_mask = VELOCITY_TYPE_MASK
    target.velocity.x, target.velocity.y, target.velocity.z = float(vx), float(vy), float(vz)
    target.yaw_rate = float(yaw_rate)
    return target


def position_setpoint(x: float, y: float, z: float, yaw: Optional[float] = None,
                      frame_id: str = protocol.MAP_FRAME) -> PositionTarget:
    """Position setpoint in the local frame (FRAME_LOCAL_NED, ENU values as mavros expects), m; optional ENU
    yaw, rad; ``frame_id``: the vehicle's local frame."""
    target = PositionTarget()
    target.header.frame_id = frame_id
    target.coordinate_frame = PositionTarget.FRAME_LOCAL_NED
    target.type_mask = POSITION_TYPE_MASK if yaw is None else POSITION_YAW_TYPE_MASK
    target.position.x, target.position.y, target.position.z = float(x), float(y), float(z)
    if yaw is not None:
        target.yaw = float(yaw)
    return target


def format_drone_state(state: DroneState, fcu: State) -> str:
    """One log line: FCU mode/armed, local position (m), attitude (deg), velocity (m/s), rel_alt, GPS."""
    p, e, v, g = state.position, state.attitude_eul, state.linear_vel, state.GLOBAL_position
    return (f"mode={fcu.mode or '?'} armed={fcu.armed} connected={fcu.connected} "
            f"pos=({p.x:.2f}, {p.y:.2f}, {p.z:.2f}) m "
            f"rpy=({math.degrees(e.x):.1f}, {math.degrees(e.y):.1f}, {math.degrees(e.z):.1f}) deg "
            f"vel=({v.x:.2f}, {v.y:.2f}, {v.z:.2f}) m/s rel_alt={state.rel_alt.data:.2f} m "
            f"gps=({g.latitude:.7f}, {g.longitude:.7f}, {g.altitude:.2f})")


class Commander:
    """mavros client of the thesis: state reading, flight modes, setpoints (see the module doc)."""

    def __init__(self, names: Optional[VehicleNames] = None, service_timeout: Optional[float] = None,
                 history: bool = False) -> None:
        """:param names: mavros's namespace, the model and the frames (default: the node's ~mavros_ns,
            ~model_name, ~map_frame, ~base_frame). :param history: also keep the last poses and velocities by
            stamp (:meth:`state_at`), for a node that answers each camera frame with the state of its own time."""
        self.names = names if names is not None else VehicleNames.from_ros()
        self._timeout = float(service_timeout) if service_timeout is not None else params.get_float(
            "service_timeout")
        if not self._timeout > 0.0:
            raise ValueError(f"service_timeout must be > 0 s, got {self._timeout}")
        self._rate = params.get_float("publishkey_rate")
        self._noise = PositionNoise(params.get_float("position_noise_sigma"), params.get_int("noise_seed"))

        self.state = State()
        self.landed_state = ExtendedState.LANDED_STATE_UNDEFINED
        self.drone_state = compose_drone_state()
        self._history = history
        self._poses = StampedBuffer()  # noisy PoseStamped by stamp (history only)
        self._velocities = StampedBuffer()  # TwistStamped by stamp (history only)

        self._lock = threading.Lock()
        self._pose: Optional[PoseStamped] = None
        self._velocity: Optional[TwistStamped] = None
        self._global: Optional[NavSatFix] = None
        self._rel_alt: Optional[Float64] = None
        self._imu: Optional[Imu] = None
        self._subscribers: List[rospy.Subscriber] = []
        self._state_ready = threading.Event()

        self._target: Optional[PositionTarget] = None
        self._stream_timer: Optional[rospy.Timer] = None
        self._stream_count = 0
        self._setpoint_pub = rospy.Publisher(self.topic("setpoint_raw/local"), PositionTarget, queue_size=20,
                                             tcp_nodelay=True)

    # --- names ------------------------------------------------------------------------------------------

    def topic(self, name: str) -> str:
        """Name of a mavros topic / service under this Commander's mavros namespace (relative)."""
        return self.names.mavros(name)

    @property
    def service_timeout(self) -> float:
        """Seconds every service wait / call may take."""
        return self._timeout

    # --- state (figure 2.17) ----------------------------------------------------------------------------

    def updateStateAct(self) -> None:
        """Subscribe to the mavros state topics; ``self.state`` and ``self.drone_state`` then stay current.

        Calling it again does nothing. No topic is published: DroneState lives in this process only (2.4.2).
        """
        if self._subscribers:
            return
        queue = 200 if self._history else 1  # with a history every pose counts, not only the latest
        self._subscribers = [
            rospy.Subscriber(self.topic("state"), State, self._on_state, queue_size=10),
            rospy.Subscriber(self.topic("extended_state"), ExtendedState, self._on_extended_state, queue_size=10),
            rospy.Subscriber(self.topic("local_position/pose"), PoseStamped, self._on_pose, queue_size=queue,
                             tcp_nodelay=True),
            rospy.Subscriber(self.topic("local_position/velocity_local"), TwistStamped, self._on_velocity,
                             queue_size=queue, tcp_nodelay=True),
            rospy.Subscriber(self.topic("global_position/global"), NavSatFix, self._on_global, queue_size=1),
            rospy.Subscriber(self.topic("global_position/rel_alt"), Float64, self._on_rel_alt, queue_size=1),
            rospy.Subscriber(self.topic("imu/data"), Imu, self._on_imu, queue_size=1),
        ]

    @property
    def state_received(self) -> bool:
        """True once a connected FCU State and a local pose have arrived."""
        return self._state_ready.is_set()

    def wait_for_state(self, timeout: float) -> bool:
        """Wait (wall clock, s) for a connected FCU State and a first local pose; False on timeout/shutdown."""
        deadline = time.monotonic() + timeout
        while not rospy.is_shutdown():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                break
            if self._state_ready.wait(min(remaining, 0.1)):
                return True
        return self._state_ready.is_set()

    def _recompose(self) -> None:
        # Called with self._lock held: one consistent snapshot, swapped in by a single assignment.
        self.drone_state = compose_drone_state(self._pose, self._velocity, self._global, self._rel_alt, self._imu)
        if self.state.connected and self._pose is not None:
            self._state_ready.set()

    def _on_state(self, msg: State) -> None:
        with self._lock:
            self.state = msg
            if msg.connected and self._pose is not None:
                self._state_ready.set()

    def _on_extended_state(self, msg: ExtendedState) -> None:
        self.landed_state = msg.landed_state

    def _on_pose(self, msg: PoseStamped) -> None:
        noisy = self._noise.apply_to_pose(msg)
        if self._history:
            self._poses.add(msg.header.stamp.to_sec(), noisy)
        with self._lock:
            self._pose = noisy
            self._recompose()

    def _on_velocity(self, msg: TwistStamped) -> None:
        if self._history:
            self._velocities.add(msg.header.stamp.to_sec(), msg)
        with self._lock:
            self._velocity = msg
            self._recompose()

    @property
    def noise(self) -> PositionNoise:
        """The thesis 6.2.1 noise added to every local pose read (``noise.at(stamp)`` gives a pose's draw)."""
        return self._noise

    @property
    def state_wait_timeouts(self) -> int:
        """How often :meth:`state_at` gave up waiting for the pose or velocity of the asked time (a fallback to an
        older message, counted into the mission summary)."""
        return self._poses.timeouts + self._velocities.timeouts

    def state_at(self, t: float, wall_timeout: float) -> Tuple[Optional[PoseStamped], Optional[TwistStamped]]:
        """(noisy pose, velocity) stamped at or just before sim time ``t`` (s), waiting up to ``wall_timeout``
        wall s for the messages of that time (Commander built with ``history=True``)."""
        if not self._history:
            raise RuntimeError("state_at needs a Commander built with history=True")
        return self._poses.at(t, wall_timeout), self._velocities.at(t, wall_timeout)

    def _on_global(self, msg: NavSatFix) -> None:
        with self._lock:
            self._global = msg
            self._recompose()

    def _on_rel_alt(self, msg: Float64) -> None:
        with self._lock:
            self._rel_alt = msg
            self._recompose()

    def _on_imu(self, msg: Imu) -> None:
        with self._lock:
            self._imu = msg
            self._recompose()

    # --- service plumbing ---------------------------------------------------------------------------------

    def _call(self, what: str, service: str, srv_type: type, request: Any,
              ok_field: Optional[str] = None) -> bool:
        """:func:`drone_ml_main.control.service_call.call_service` within this Commander's service_timeout."""
        return call_service(what, service, srv_type, request, self._timeout, ok_field)

    def _set_mode(self, mode: str) -> bool:
        """Ask for a mode and confirm it on mavros/state: mavros answers mode_sent as soon as the request is out,
        whatever the FCU makes of it, so a refusal only shows as a mode that does not change (service_timeout)."""
        if not self._call(f"set mode {mode}", self.topic("set_mode"), SetMode,
                          SetModeRequest(base_mode=0, custom_mode=mode), "mode_sent"):
            return False
        deadline = time.monotonic() + self._timeout
        while self.state.mode != mode:
            if rospy.is_shutdown() or time.monotonic() >= deadline:
                rospy.logerr("set mode %s: sent, but mavros/state still says %r after %.1f s (refused by the FCU)",
                             mode, self.state.mode, self._timeout)
                return False
            time.sleep(0.002)
        return True

    # --- arming (figure 2.18) -------------------------------------------------------------------------

    def setArm(self) -> bool:
        """Arm the UAV (rotors may spin)."""
        return self._call("arm", self.topic("cmd/arming"), CommandBool, CommandBoolRequest(value=True), "success")

    def setDisarm(self) -> bool:
        """Disarm; the FCU accepts it only once it has detected a landing."""
        return self._call("disarm", self.topic("cmd/arming"), CommandBool, CommandBoolRequest(value=False),
                          "success")

    def setForceDisarm(self) -> bool:
        """Disarm regardless of the landed state: a flying UAV falls."""
        request = CommandLongRequest(broadcast=False, confirmation=0, command=MAV_CMD_COMPONENT_ARM_DISARM,
                                     param1=0.0, param2=FORCE_DISARM_MAGIC)
        return self._call("force disarm", self.topic("cmd/command"), CommandLong, request, "success")

    # --- flight modes -------------------------------------------------------------------------------------

    def setHoldMode(self) -> bool:
        """AUTO.LOITER: hover at the current position, setpoints are ignored."""
        return self._set_mode(MODE_LOITER)

    def setOffboardMode(self, stream: bool = True) -> bool:
        """OFFBOARD: follow mavros/setpoint_raw/local. Starts the setpoint stream first (a zero-velocity hover
        setpoint when no target was set yet) and waits for OFFBOARD_PRESTREAM_MSGS of it (at most
        service_timeout s), because the FCU refuses OFFBOARD without a live stream. ``stream=False``: only ask
        for the mode, for a node that sends its own setpoints (:meth:`publishSetpoint`) and already streams."""
        if not stream:
            return self._set_mode(MODE_OFFBOARD)
        with self._lock:
            if self._target is None:
                self._target = velocity_setpoint(0.0, 0.0, 0.0, 0.0, self.names.base_frame)
        self._ensure_stream()
        deadline = time.monotonic() + self._timeout
        while self._stream_count < OFFBOARD_PRESTREAM_MSGS and time.monotonic() < deadline:
            if rospy.is_shutdown():
                return False
            time.sleep(0.01)
        return self._set_mode(MODE_OFFBOARD)

    def setAutoLandMode(self) -> bool:
        """AUTO.LAND: land where the UAV is."""
        return self._set_mode(MODE_LAND)

    def setAutoRTLMode(self) -> bool:
        """AUTO.RTL: fly back to the take-off point and land."""
        return self._set_mode(MODE_RTL)

    # --- setpoints -----------------------------------------------------------------------------------------

    def setPositionTarget(self, target: PositionTarget) -> None:
        """Make ``target`` the streamed setpoint (sent now and then at publishkey_rate). Nodes that command
        the UAV should go through here so mavros/setpoint_raw/local has one stream, not several."""
        with self._lock:
            self._target = copy.deepcopy(target)
        self._ensure_stream()
        self._publish_target()

    def setpoint_connections(self) -> int:
        """Subscribers of setpoint_raw/local (mavros, or the simulator standing in for it)."""
        return self._setpoint_pub.get_num_connections()

    def publishSetpoint(self, target: PositionTarget) -> None:
        """Send ``target`` once, as it is (header included), without starting the stream: for a node that answers
        every sensor frame with a setpoint stamped with the frame's time (the simulator's lockstep waits for it)."""
        self._setpoint_pub.publish(target)

    def setVelocityCommand(self, vx: float, vy: float, vz: float, yaw_rate: float) -> None:
        """Stream a velocity setpoint in the yaw-rotated FLU command frame (m/s) with yaw rate (rad/s, CCW > 0).
        Does not change the flight mode."""
        self.setPositionTarget(velocity_setpoint(vx, vy, vz, yaw_rate, self.names.base_frame))

    def setControlPosMode(self, x: float, y: float, z: float, arm_if_needed: bool = True) -> bool:
        """Fly to the local ENU point (m): stream the position setpoint, switch to OFFBOARD if not in it, then
        arm if disarmed (unless arm_if_needed is False). True when every needed step succeeded."""
        self.setPositionTarget(position_setpoint(x, y, z, frame_id=self.names.map_frame))
        return self._engage_offboard(arm_if_needed)

    def setControlPosYawMode(self, x: float, y: float, z: float, yaw: float, arm_if_needed: bool = True) -> bool:
        """As setControlPosMode, also holding the ENU yaw ``yaw`` (rad, CCW from east)."""
        self.setPositionTarget(position_setpoint(x, y, z, yaw, self.names.map_frame))
        return self._engage_offboard(arm_if_needed)

    def _engage_offboard(self, arm_if_needed: bool) -> bool:
        if self.state.mode != MODE_OFFBOARD and not self.setOffboardMode():
            return False
        if arm_if_needed and not self.state.armed:
            return self.setArm()
        return True

    def stopSetpointStream(self) -> None:
        """Stop re-sending the target (it is kept: the next setpoint or setOffboardMode restarts the stream)."""
        with self._lock:
            timer, self._stream_timer = self._stream_timer, None
        if timer is not None:
            timer.shutdown()

    def _ensure_stream(self) -> None:
        with self._lock:
            if self._stream_timer is not None:
                return
            self._stream_count = 0
            self._stream_timer = rospy.Timer(rospy.Duration(1.0 / self._rate), self._publish_target)

    def _publish_target(self, _event: Optional[rospy.timer.TimerEvent] = None) -> None:
        with self._lock:
            target = self._target
        if target is None:
            return
        msg = copy.copy(target)
        # A fresh header per message: the stored target is shared with earlier (already serialised) sends.
        msg.header = Header(stamp=rospy.Time.now(), frame_id=target.header.frame_id)
        try:
            self._setpoint_pub.publish(msg)
        except rospy.ROSException:  # publisher closed by node shutdown while the timer was firing
            if not rospy.is_shutdown():
                raise
            return
        with self._lock:
            self._stream_count += 1
