"""ROS node ``uav_sim_bridge``: the simulator behind mavros- and Gazebo-named interfaces (scripts/sim_node.py).

Every mavros client talks to it as it would to PX4 through mavros. Names below are relative to ``~mavros_ns``
(default ``mavros``), itself inside ``~ns`` and the node's namespace: ``/mavros/...`` in the root namespace,
``/uav1/mavros/...`` with ``~ns`` uav1 or when launched in ``<group ns="uav1">``; ``<camera>/...`` names are in
``~ns`` (depth_camera_frontal and depth_camera_downward, advertised with ~cameras false too); ``~...`` names
are private. /clock, /tf, /tf_static and /gazebo/* are global, as Gazebo's. Stamps are simulated time; /clock is
published, so clients run with ``/use_sim_time: true``.

Several vehicles in one world (PX4's multi-vehicle SITL, ``~vehicles`` > 1): vehicle i lives under ``uav<i>/``
(``/uav1/mavros/state``, ``/uav1/depth_camera_frontal/...``, ``~uav1/ground_truth/odom``), is the Gazebo model
``<model_name>_<i>`` (``iris_1``) spawned ``~spacing`` m further along y than vehicle i-1, names its frames
``uav<i>/map``, ``uav<i>/base_link``, ... (the static ``world`` -> ``uav<i>/map`` transform places its local frame),
and speaks MAVLink as PX4 SITL instance ``~instance`` + i. The primary vehicle's node alone serves the world's
names (/clock, /gazebo/*, ~real_time_factor).

ROS parameters (private), what the node sets in them (~faults, ~lockstep_timeouts, ...) and the MAVLink endpoint's:
see :mod:`uav_sim_bridge.ros.config` (:class:`~uav_sim_bridge.ros.config.NodeConfig` reads and checks them).

Published (one vehicle's; rates in sim time; a message nobody subscribes to is not built):
    state (mavros_msgs/State, latched: on a change and at 1 Hz), extended_state (5 Hz and on a change),
    local_position/pose, local_position/velocity_local, local_position/velocity_body, local_position/odom,
    global_position/global (NavSatFix), global_position/rel_alt (Float64, m above home),
    global_position/local (Odometry), global_position/compass_hdg (Float64, deg),
    global_position/raw/fix (NavSatFix), global_position/raw/gps_vel (TwistStamped),
    global_position/raw/satellites (UInt32, 1 Hz), home_position/home (latched; on a change and at 1 Hz),
    altitude, imu/data, vfr_hud (10 Hz), battery (1 Hz), estimator_status (1 Hz), time_reference (1 Hz),
    rc/in (1 Hz, empty: no RC, as PX4 SITL), statustext/recv (FCU events and PX4's STATUSTEXTs),
    camera/image_captured (triggered images), mission/waypoints (latched), mission/reached,
    param/param_value (uav_sim_bridge.mavros_param), ~ground_truth/odom (Odometry in ``world``, child base_link: the
    true pose, whatever GPS noise the FCU believes; zero covariances), /tf (map -> base_link, at ~telemetry_rate),
    /tf_static (world -> map, the FCU's local origin in the world, uav<i>/map with several vehicles;
    base_link -> <camera>_link -> <camera>_optical_frame),
    <camera>/rgb/image_raw (bgr8; frontal 112x168 at 10 Hz, downward 10x10 at 3 Hz), <camera>/rgb/camera_info,
    <camera>/depth/points (organised PointCloud2, optical frame), <camera>/depth/image_raw (32FC1, m),
    <camera>/depth/camera_info (the rgb intrinsics: depth is registered to the image).
Published by the primary vehicle's node (the world's):
    /clock (at ~clock_rate), /gazebo/model_states (in ``world``), ~real_time_factor (Float64, achieved, 1 Hz wall).
Subscribed (one vehicle's setpoints, uav_sim_bridge.ros.setpoints):
    setpoint_raw/local (PositionTarget), setpoint_position/local (PoseStamped),
    setpoint_velocity/cmd_vel_unstamped (Twist), setpoint_velocity/cmd_vel (TwistStamped),
    setpoint_accel/accel (Vector3Stamped), setpoint_raw/attitude (AttitudeTarget),
    setpoint_raw/global (GlobalPositionTarget), setpoint_position/global (GeoPoseStamped),
    setpoint_attitude/attitude (PoseStamped), setpoint_attitude/cmd_vel (TwistStamped),
    setpoint_attitude/thrust (Thrust; paired with one of the two before it by stamp, as mavros does).
Services (one vehicle's, uav_sim_bridge.ros.mavros_services and uav_sim_bridge.mavros_param):
    cmd/arming, cmd/command, cmd/command_int, cmd/takeoff, cmd/land, cmd/set_home, home_position/set,
    cmd/trigger_control, set_mode, set_message_interval, set_stream_rate, mission/push, mission/pull,
    mission/clear, mission/set_current, param/get, param/set, param/pull, param/push.
Services of the primary vehicle's node (the world's, uav_sim_bridge.ros.gazebo_services):
    /gazebo/set_model_state, /gazebo/get_model_state (poses in ``world``; "map" means the world there, as in
    gazebo_ros), /gazebo/pause_physics, /gazebo/unpause_physics, /gazebo/reset_world, /gazebo/reset_simulation.
"""
from __future__ import annotations

import os
import time
from typing import Callable, List, Optional, Tuple

import rospy
from std_msgs.msg import Float64

from uav_sim_bridge import pacing, tcpros_limit
from uav_sim_bridge.log_limit import KindLimiter
from uav_sim_bridge.mavlink import MavlinkEndpoint
from uav_sim_bridge.mavros_param import MavrosParamPlugin
from uav_sim_bridge.ros.cameras import CamerasMixin
from uav_sim_bridge.ros.config import NodeConfig
from uav_sim_bridge.ros.gazebo_services import GazeboServicesMixin
from uav_sim_bridge.ros.mavros_services import MavrosServicesMixin
from uav_sim_bridge.ros.setpoints import SetpointsMixin
from uav_sim_bridge.ros.telemetry import TelemetryMixin
from uav_sim_bridge.sim_core import Simulator


LOG_BURST, LOG_WINDOW_S = 20, 10.0  # log lines of one kind let through per window of s (wall), the rest counted


class SimNode(SetpointsMixin, MavrosServicesMixin, GazeboServicesMixin, TelemetryMixin, CamerasMixin):
    """The :class:`Simulator` of one vehicle, stepped by one thread, its ROS callbacks under one lock; each interface
    a mixin of :mod:`uav_sim_bridge.ros`. With several vehicles, one per vehicle: the first (the primary) owns the
    world, /clock, the Gazebo services and the loop that steps them all; the others are made with ``primary``."""

    def __init__(self, index: int = 0, primary: Optional["SimNode"] = None) -> None:
        cfg = self.config = NodeConfig.from_params(rospy.get_param, index)
        self.index = index
        # Clients can send requests as fast as the network carries them: their log lines are rate-limited per kind
        self._info = KindLimiter(rospy.loginfo, burst=LOG_BURST, window_s=LOG_WINDOW_S)
        self._warn = KindLimiter(rospy.logwarn, burst=LOG_BURST, window_s=LOG_WINDOW_S)
        self.primary = primary or self
        self.vehicles, self.instance, self.mavros_ns = cfg.vehicles, cfg.instance, cfg.mavros_ns
        self.prefix, self.frame_prefix = cfg.prefix, cfg.frame_prefix
        self.map_frame, self.base_frame = f"{self.frame_prefix}map", f"{self.frame_prefix}base_link"
        # Gazebo's world frame: ground truth and model states are in it; world -> map is on /tf_static (REP-105)
        self.world_frame = "world"
        self.rtf, self.lockstep, self.lockstep_timeout = cfg.rtf, cfg.lockstep, cfg.lockstep_timeout
        self.lockstep_cameras = set(cfg.lockstep_cameras)
        self.pipeline, self.cameras_on = cfg.pipeline, cfg.cameras_on
        self.telemetry_period, self.clock_period = 1.0 / cfg.telemetry_rate, 1.0 / cfg.clock_rate
        self.lock = primary.lock if primary is not None else pacing.YieldingLock()
        self._init_setpoints(cfg.sim)
        self._check_pipeline(cfg.sim)
        self.sim = Simulator(cfg.sim, share_world_with=primary.sim if primary is not None else None)
        self._loss_timing = pacing.loss_timing(self.rtf, self.lockstep, os.environ.get("PX4_SIM_SPEED_FACTOR"))
        rospy.loginfo(f"uav_sim_bridge: {pacing.apply_loss_timing(self.sim.fc, self._loss_timing)}")
        self.nodes: List[SimNode] = primary.nodes if primary is not None else []  # every vehicle's, primary first
        self.nodes.append(self)
        self.paused = cfg.start_paused
        self._pacing_reset = True
        self._faults = pacing.LoopFaults()
        self.fatal_reason: Optional[str] = None  # why the loop ended the node (see _fatal)
        self._achieved_rtf = 0.0
        self._init_telemetry(primary)
        self._init_cameras(cfg.sim, cfg.render_process)
        self._make_interfaces()
        self.params = MavrosParamPlugin(self.sim.fc.params, self.lock, rospy.resolve_name(self._n("")).rstrip("/"),
                                        self._log_result, defer=self._at_gate)
        self.params.pull()  # mavros pulls the FCU's parameters once connected
        # MAVLink endpoint: PX4 SITL's UDP links on the same flight controller.
        self.mavlink: Optional[MavlinkEndpoint] = None
        if cfg.mavlink is not None:
            self.mavlink = MavlinkEndpoint(self, cfg.mavlink_config(int(self.sim.fc.get_param("MAV_SYS_ID"))),
                                           log_info=rospy.loginfo, log_warn=rospy.logwarn)
        if cfg.inert_launch_args and primary is None:
            rospy.loginfo(f"uav_sim_bridge: PX4 launch arguments accepted without effect: {cfg.inert_launch_args}")
        rospy.loginfo("uav_sim_bridge: %sseed=%d scenario=%s rtf=%s lockstep=%s cameras=%s; models: %s",
                      f"vehicle {index} ({self.prefix.strip('/')}, MAVLink instance {self.instance}): "
                      if self.vehicles > 1 else "", cfg.sim.seed, cfg.sim.scenario, self.rtf or "max",
                      self.lockstep, self.cameras_on, ", ".join(self.sim.model_names()))

    @property
    def is_primary(self) -> bool:
        """This node owns the world, /clock, the Gazebo services and the stepping loop."""
        return self.primary is self

    def _n(self, name: str) -> str:
        """A mavros name of this vehicle, relative to the node's namespace."""
        return f"{self.prefix}{self.mavros_ns}/{name}"

    def _private(self, name: str) -> str:
        """A private name of this vehicle (``~name``, ``~uav<i>/name`` with several vehicles)."""
        return f"~{self.prefix}{name}"

    def _make_interfaces(self) -> None:
        """Publishers (mavros, Gazebo, cameras, tf), then the setpoint subscriptions, then the services."""
        self._advertise_telemetry()
        self._advertise_cameras()
        self._send_static_tf()
        self._subscribe_setpoints()
        self._srvs = self._serve_mavros() + (self._serve_gazebo() if self.is_primary else [])

    def _after_step(self, t: float) -> None:
        if self.mavlink is not None:  # MAVLink streams: a float comparison unless one is due
            self.mavlink.tick(t)
        if self.pipeline:
            due = self._gated_due(t)
            if not due:
                return  # nothing goes out between gated frames: the controller's inputs stay as they were
            self._pipeline_gate(t, due)
            with self.lock:
                self._drain_events()  # FCU events too go out after the gate, not while the controller works
        if self.is_primary and t + 1e-9 >= self._next_clock:
            self._publish_clock(t)
            self._next_clock += self.clock_period
        frame_now = self.cameras_on and any(t + 1e-9 >= due for due in self._frame_due.values())
        # Telemetry also goes out at every camera frame, before it: a controller answering a frame (lockstep)
        # finds the pose with that frame's stamp.
        if t + 1e-9 >= self._next_telemetry or frame_now:
            self._publish_fast(t)
        if t + 1e-9 >= self._next_slow:
            self._publish_each_second(t)
        if self.cameras_on:
            self._publish_frames(t)

    def spin(self) -> None:
        """Step the simulation (every vehicle of the world) until shutdown, pacing to ~rtf; on the primary.

        A fault after the step (publishing, cameras, MAVLink streams) is logged, counted in ~faults and survived;
        one in the physics step, or LoopFaults.limit in a row, ends the node with a fatal error (see _fatal)."""
        unlimited = pacing.unlimited(self.rtf)
        reference = (0.0, 0.0)  # (wall, sim) the pacing counts from, set anew after a pause
        rtf_wall, rtf_sim = time.monotonic(), self.sim.time
        for node in self.nodes:
            node._publish_state(0.0, force=True)
            node.pub_waypoints.publish(node._waypoint_list())  # mavros publishes the pulled mission, empty or not
            node._publish_home(0.0)
            node._after_step(0.0)
        while not rospy.is_shutdown():
            if self.paused:
                self._wait_paused()
                continue
            t = self._step_world()
            if t is None:
                return
            now = time.monotonic()
            reference = self._pace(t, now, reference, unlimited)
            if now - rtf_wall >= 1.0:
                self._achieved_rtf = (t - rtf_sim) / (now - rtf_wall)
                self.pub_rtf.publish(Float64(data=self._achieved_rtf))
                rtf_wall, rtf_sim = now, t

    def _wait_paused(self) -> None:
        """A turn of the loop while paused: no step; the requests waiting for a gate run here."""
        time.sleep(0.005)
        self._pacing_reset = True
        with self._gate:  # pipelined: a paused loop reaches no gate, so unpause and the rest run here
            for node in self.nodes:
                node._calls.run()

    def _step_world(self) -> Optional[float]:
        """One physics step of the world, then every vehicle's work after it; the new sim time, or None once the
        node must end (a failed physics step, or too many faults in a row)."""
        with self.lock:
            try:
                self.sim.step()
            except Exception as exc:  # the physics state cannot be trusted after this: end, saying why
                self._fatal(f"the physics step at t={self.sim.time:.3f} s failed: {type(exc).__name__}: {exc}")
                return None
            t = self.sim.time
            for node in self.nodes:
                if not node.pipeline:  # pipelined, _after_step drains them at the gated frames
                    if not self._guarded(node, t, node._drain_events):
                        return None
        for node in self.nodes:
            if not self._guarded(node, t, lambda: node._after_step(t)):
                return None
        self._faults.end_step()
        return t

    def _pace(self, t: float, now: float, reference: Tuple[float, float], unlimited: bool) -> Tuple[float, float]:
        """Sleep until the wall clock catches up with sim time ``t`` at ~rtf, counted from ``reference`` (wall,
        sim), which a pause resets to now; returns the reference to count from next."""
        slept = False
        if self._pacing_reset:
            reference = (now, t)
            self._pacing_reset = False
        elif not unlimited:
            ahead = (t - reference[1]) / self.rtf - (now - reference[0])
            if ahead > 0.002:
                time.sleep(ahead)
                slept = True
        if not slept:  # a loop that never sleeps would keep its lock from the setpoint and service threads
            self.lock.yield_to_waiters()
        return reference

    def _guarded(self, node: "SimNode", t: float, work: Callable[[], None]) -> bool:
        """Run a vehicle's work after a step; a fault is logged and counted; False once the faults mean the end."""
        try:
            work()
        except Exception as exc:
            fatal = self._faults.failed(f"t={t:.3f} s, {node.prefix or 'vehicle 0'}", exc)
            self._warn.log("loop fault", f"uav_sim_bridge: fault after a step (survived, {self._faults.total} "
                           f"so far): {self._faults.last}")
            if fatal is not None:
                self._fatal(fatal)
                return False
        return True

    def _fatal(self, reason: str) -> None:
        """End the node with ``reason``: logged as fatal, kept in ~fatal for whoever reads the run, exit status 1."""
        self.fatal_reason = reason
        rospy.logfatal(f"uav_sim_bridge: fatal: {reason}; the simulator stops")
        try:
            rospy.set_param(self._private("fatal"), reason)
        except Exception as exc:  # the master may be gone: the log line above still says why
            rospy.logerr(f"uav_sim_bridge: could not write ~fatal: {exc}")
        rospy.signal_shutdown(reason)

    def shutdown(self) -> None:
        with self._gate:
            self._calls.close("uav_sim_bridge is shutting down")
        self.params.close()
        if self.mavlink is not None:
            self.mavlink.close()
        with self.lock:
            self.sim.close()


def main() -> None:
    """Entry point of scripts/sim_node.py."""
    tcpros_limit.install()  # before any connection: no frame beyond tcpros_limit.MAX_FRAME_BYTES is buffered
    rospy.init_node("uav_sim_bridge")
    nodes: List[SimNode] = []
    try:
        nodes.append(SimNode())
        nodes += [SimNode(i, nodes[0]) for i in range(1, nodes[0].vehicles)]
    except (ValueError, KeyError) as exc:
        rospy.logfatal(f"uav_sim_bridge: bad configuration: {exc}")
        for node in reversed(nodes):
            node.shutdown()
        raise SystemExit(2)
    try:
        nodes[0].spin()
    finally:
        for node in reversed(nodes):  # the world's owner last: it disconnects the physics client
            node.shutdown()
    if nodes[0].fatal_reason is not None:
        raise SystemExit(1)
