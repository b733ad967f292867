"""Setpoints into the FCU: the mavros setpoint subscriptions, attitude pairing, and the lockstep gate they feed.

A mixin of :class:`uav_sim_bridge.sim_node.SimNode` (see :mod:`uav_sim_bridge.ros` for why mixins): the gate is
where a setpoint meets the step loop and the services, so its glue lives with the setpoints. Its state is set up
in :meth:`SetpointsMixin._init_setpoints`.
"""
from __future__ import annotations

import math
import threading
import time
from typing import Callable, Dict, Tuple

import rospy
from geographic_msgs.msg import GeoPoseStamped
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from mavros_msgs.msg import AttitudeTarget, GlobalPositionTarget, PositionTarget, Thrust

from uav_sim_bridge import ros_messages as rm
from uav_sim_bridge.fcu.setpoints import AttitudeSetpoint, SetpointError
from uav_sim_bridge.lockstep import GateCalls, LockstepGate, Outcome
from uav_sim_bridge.sim_core import SimConfig

ATTITUDE_PAIR_WINDOW = 0.1  # s between the stamps of an attitude (or rates) message and the thrust it goes with
GATE_CALL_MARGIN_S = 5.0  # s (wall) a pipelined service request may wait beyond ~lockstep_timeout for a gate


class SetpointsMixin:
    """setpoint_raw/*, setpoint_position/*, setpoint_velocity/*, setpoint_accel/accel, setpoint_attitude/*."""

    def _init_setpoints(self, config: SimConfig) -> None:
        """The gate and the setpoint counters (before the simulator: ~lockstep_wall counts from here)."""
        rospy.set_param(self._private("lockstep_timeouts"), 0)
        rospy.set_param(self._private("gate_call_timeouts"), 0)
        self._wall_start = time.monotonic()
        self._gate = threading.Condition(self.lock)
        # lockstep: a setpoint may lead sim time by one frame period of the gated cameras, no more
        self._lockstep = LockstepGate(max_lead_s=max((1.0 / spec.rate_hz for spec in config.cameras
                                                      if spec.name in self.lockstep_cameras), default=math.inf))
        self._calls = GateCalls()  # pipelined lockstep: service requests waiting for the gate
        self._next_ahead_report = 0.0  # time.monotonic() of the next report of setpoints stamped ahead
        self._bad_setpoints = 0
        self._bad_setpoints_reported = 0
        self._att_parts: Dict[str, Tuple[object, float]] = {}  # setpoint_attitude: newest (msg, stamp) per part

    def _check_pipeline(self, config: SimConfig) -> None:
        """~lockstep_pipeline needs lockstep, cameras, a gated camera and one vehicle: a clear error otherwise."""
        if not self.pipeline:
            return
        gated = self.lockstep_cameras & {spec.name for spec in config.cameras}
        missing = [what for what, ok in (("~lockstep true", self.lockstep), ("~cameras true", self.cameras_on),
                                         ("a camera of ~lockstep_cameras", bool(gated)),
                                         ("~vehicles 1", self.vehicles == 1)) if not ok]
        if missing:
            raise ValueError(f"~lockstep_pipeline needs {', '.join(missing)} (got lockstep={self.lockstep}, "
                             f"cameras={self.cameras_on}, lockstep_cameras={sorted(self.lockstep_cameras)}, "
                             f"vehicles={self.vehicles})")

    def _at_gate(self, handler: Callable) -> Callable:
        """A service handler as this node runs it: at once, or, pipelined, on the loop at the next gate."""
        if not self.pipeline:
            return handler

        def at_next_gate(req):
            try:
                return self._calls.call(self._gate, lambda: handler(req), self.lockstep_timeout + GATE_CALL_MARGIN_S)
            except TimeoutError as exc:
                rospy.set_param(self._private("gate_call_timeouts"), self._calls.timeouts)
                rospy.logwarn(f"uav_sim_bridge: lockstep pipeline: a service request refused: {exc}")
                raise rospy.ServiceException(f"uav_sim_bridge: {exc}") from exc
        return at_next_gate

    def _service(self, name: str, srv_type: type, handler: Callable) -> rospy.Service:
        """Advertise a service of this node, its handler run as :meth:`_at_gate` runs it."""
        return rospy.Service(name, srv_type, self._at_gate(handler))

    def _subscribe_setpoints(self) -> None:
        to_local = self.sim.global_to_local
        setpoint_topics = [  # (topic under mavros, type, message -> setpoint, stamped)
            ("setpoint_raw/local", PositionTarget, rm.setpoint_from_raw, True),
            ("setpoint_position/local", PoseStamped, rm.setpoint_from_pose, True),
            ("setpoint_velocity/cmd_vel_unstamped", Twist, rm.setpoint_from_twist, False),
            ("setpoint_velocity/cmd_vel", TwistStamped, lambda m: rm.setpoint_from_twist(m.twist), True),
            ("setpoint_accel/accel", Vector3Stamped, rm.setpoint_from_accel, True),
            ("setpoint_raw/attitude", AttitudeTarget, rm.attitude_from_target, True),
            ("setpoint_raw/global", GlobalPositionTarget, lambda m: rm.setpoint_from_global_raw(m, to_local), True),
            ("setpoint_position/global", GeoPoseStamped, lambda m: rm.setpoint_from_geopose(m, to_local), True),
        ]
        attitude_parts = [("setpoint_attitude/attitude", PoseStamped, "attitude"),
                          ("setpoint_attitude/cmd_vel", TwistStamped, "cmd_vel"),
                          ("setpoint_attitude/thrust", Thrust, "thrust")]
        self._subs = [rospy.Subscriber(self._n(topic), msg_type, self._on_setpoint, (convert, stamped), queue_size=10,
                                       tcp_nodelay=True) for topic, msg_type, convert, stamped in setpoint_topics]
        self._subs += [rospy.Subscriber(self._n(topic), msg_type, self._on_attitude_part, part, queue_size=10,
                                        tcp_nodelay=True) for topic, msg_type, part in attitude_parts]

    def _on_setpoint(self, msg, args: Tuple[Callable, bool]) -> None:
        convert, stamped = args
        try:
            sp = convert(msg)
        except (SetpointError, ValueError) as exc:
            self._drop_setpoint(exc)
            return
        self._submit(sp, rm.stamp_seconds(msg.header) if stamped else 0.0)

    def _drop_setpoint(self, exc: Exception) -> None:
        self._bad_setpoints += 1
        text = getattr(exc, "px4_text", None)
        if text:  # what PX4 says of it (STATUSTEXT), for every refused message as PX4 does
            with self.lock:
                self.sim.fc.setpoint_refused(self.sim.time, text)
        rospy.logwarn_throttle(2.0, f"uav_sim_bridge: setpoint dropped ({self._bad_setpoints} so far), "
                                    f"keeping the last valid one: {exc}")

    def _on_attitude_part(self, msg, part: str) -> None:
        """setpoint_attitude/{attitude,cmd_vel} + thrust: mavros pairs them by stamp (message_filters); so do we,
        pairing each message with the newest of the other kind within ATTITUDE_PAIR_WINDOW s of its stamp."""
        stamp = rm.stamp_seconds(msg.header)
        with self.lock:
            self._att_parts[part] = (msg, stamp)
            if part != "thrust":
                self._att_parts.pop("attitude" if part == "cmd_vel" else "cmd_vel", None)
            thrust = self._att_parts.get("thrust")
            target = self._att_parts.get("attitude") or self._att_parts.get("cmd_vel")
        if thrust is None or target is None or abs(thrust[1] - target[1]) > ATTITUDE_PAIR_WINDOW:
            return
        try:
            if isinstance(target[0], PoseStamped):
                sp = rm.attitude_from_pose(target[0], thrust[0].thrust)
            else:
                sp = rm.rates_from_twist(target[0], thrust[0].thrust)
        except (SetpointError, ValueError) as exc:
            self._drop_setpoint(exc)
            return
        self._submit(sp, max(thrust[1], target[1]))

    @property
    def lockstep_timeouts(self) -> int:
        """Lockstep waits that ran out (the ~lockstep_timeouts param)."""
        return self._lockstep.timeouts

    def _submit(self, sp, stamp: float) -> None:
        """Hand a checked setpoint to the FCU now, or to the lockstep gate."""
        with self._gate:
            now = self.sim.time
            if not self.lockstep:
                self._apply_setpoint(sp, now)
                return
            stalled = self._lockstep.stalled
            refused = self._lockstep.offer(sp, stamp, now)
            resumed, free_frames = stalled and not self._lockstep.stalled, self._lockstep.free_frames
            self._gate.notify_all()
        if refused is not None:
            self._report_ahead(refused)
        elif resumed:
            rospy.loginfo(f"uav_sim_bridge: lockstep: a fresh setpoint at t={now:.2f}; the gate holds at frames "
                          f"again ({free_frames} frames ran free so far)")

    def _report_ahead(self, reason: str) -> None:
        """Warn about a refused setpoint stamped ahead of sim time; the count goes to a param every 5 s wall."""
        count = self._lockstep.rejected_ahead
        rospy.logwarn_throttle(5.0, f"uav_sim_bridge: lockstep: setpoint refused ({count} so far): {reason}")
        if time.monotonic() >= self._next_ahead_report:  # a master call per setpoint would slow a flooding client
            self._next_ahead_report = time.monotonic() + 5.0
            rospy.set_param(self._private("lockstep_setpoints_ahead"), count)

    def _apply_setpoint(self, sp, t: float) -> None:
        fc = self.sim.fc
        ok, reason = fc.set_attitude_setpoint(sp, t) if isinstance(sp, AttitudeSetpoint) else fc.set_setpoint(sp, t)
        if not ok:
            self._drop_setpoint(ValueError(reason))

    def _stream_active(self) -> bool:
        """A controller is streaming: a setpoint waits at the gate, or the FCU saw one within COM_OF_LOSS_T."""
        if self._lockstep.pending:
            return True
        last = self.sim.fc.last_setpoint_time
        return last is not None and self.sim.time - last <= float(self.sim.fc.get_param("COM_OF_LOSS_T"))

    def _report_lockstep_wall(self) -> None:
        """~lockstep_wall: the gate's counters and the wall time since start (module docstring)."""
        gate = self._lockstep
        rospy.set_param(self._private("lockstep_wall"), {"frames": gate.held_frames, "held_s": gate.held_wall_s,
                                                         "wall_s": time.monotonic() - self._wall_start})

    def _lockstep_gate(self, frame_time: float) -> None:
        """Hold the sim at a camera frame until the controller answers it (bounded wall-clock wait), then apply
        the newest pending setpoint at the gate instant (deterministic in sim time); pipelined, the service
        requests that wait for the gate run here, before and while it holds."""
        with self._gate:
            self._calls.run()
            outcome, sp = self._lockstep.hold(self._gate, frame_time, self._stream_active(), self.lockstep_timeout,
                                              rospy.is_shutdown, on_wake=self._calls.run,
                                              still_active=self._stream_active)
            if sp is not None:
                self._apply_setpoint(sp, self.sim.time)
        if outcome is Outcome.TIMED_OUT:
            rospy.set_param(self._private("lockstep_timeouts"), self.lockstep_timeouts)  # read by mission summaries
            rospy.logwarn(f"uav_sim_bridge: lockstep: no setpoint for frame t={frame_time:.2f} within "
                          f"{self.lockstep_timeout:g} s wall; frames run free until a fresh setpoint arrives "
                          f"(COM_OF_LOSS_T={float(self.sim.fc.get_param('COM_OF_LOSS_T')):g} s of sim time "
                          "without one is the offboard-loss failsafe)")
        if outcome.waited:
            self.primary._pacing_reset = True
