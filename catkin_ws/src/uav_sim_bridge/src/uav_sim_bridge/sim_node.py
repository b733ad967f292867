"""ROS node ``uav_sim_bridge``: the simulator behind mavros- and Gazebo-named interfaces (scripts/sim_node.py).

Every mavros client talks to it as it would to PX4 through mavros. Names below are relative to ``~mavros_ns``
(default ``mavros``, i.e. ``/mavros/...``). Stamps are simulated time; /clock is published, so clients run
with ``/use_sim_time: true``.

ROS parameters (private):
    ~seed (int, 0)               terrain, trees and target scenario seed
    ~scenario (str, vineyard_row) vineyard_row | scattered
    ~rtf (float, 1.0)            real-time factor target; 0 (or >= 1000) = as fast as the CPU allows
    ~lockstep (bool, false)      while a setpoint stream is active, hold at each frame of the ~lockstep_cameras
                                 until the controller answers it: a setpoint stamped at or after the frame and
                                 received after it was published (bounded by ~lockstep_timeout)
    ~lockstep_cameras (str, depth_camera_frontal) comma-separated cameras whose frames the controller answers
    ~lockstep_timeout (float, 0.5) s of wall clock to wait at one frame for the controller
    ~gui (bool, false)           PyBullet GUI window
    ~cameras (bool, true)        render the two depth cameras
    ~shadows (bool, true)        shadows in the camera images (painted by the world)
    ~render_process (bool, true) without lockstep, render the cameras in a child process (a frame is then
                                 published a few ms of wall clock after its stamp)
    ~start_paused (bool, false)  start with physics paused (/gazebo/unpause_physics starts it)
    ~gps_noise_sigma (float, 0)  m, horizontal GPS/estimator noise the FCU itself believes
    ~telemetry_rate (float, 50)  Hz (sim time) for pose, velocity, odom, imu, tf
    ~clock_rate (float, 100)     Hz (sim time) for /clock
    ~home_lat, ~home_lon, ~home_alt (deg, deg, m) geodetic position of the map origin
    ~fcu_params (dict, {})       PX4 parameter overrides, e.g. {COM_OF_LOSS_T: 1.0}
    ~mavros_ns (str, mavros)
    MAVLink endpoint (issue 9, uav_sim_bridge.mavlink_endpoint; the same vehicle, FCU, params and mission):
    ~mavlink (bool, true)        speak MAVLink v2 over UDP like PX4 SITL instance 0
    ~mavlink_bind (str, 127.0.0.1) address the links bind (loopback only unless you pass another)
    ~mavlink_port (int, 18570)   GCS link: local UDP port (PX4 SITL's), streams to ~mavlink_remote_port
    ~mavlink_remote_port (int, 14550) where the GCS link streams (QGroundControl / MAVProxy listen here)
    ~mavlink_offboard_port (int, 14580) offboard/API link: local UDP port, streams to ~mavlink_offboard_remote_port
    ~mavlink_offboard_remote_port (int, 14540) where the API link streams (MAVSDK udp://:14540, mavros SITL url)
    ~mavlink_remote_host (str, 127.0.0.1) host the two links stream to; both also answer whoever sends them
                                 MAVLink. A local port of 0 binds any free port, < 0 leaves that link out;
                                 a port already in use is logged and that link left out.

Published: state (mavros_msgs/State, latched), extended_state, local_position/pose, local_position/velocity_local,
    local_position/velocity_body, local_position/odom, global_position/global (NavSatFix),
    global_position/rel_alt (Float64, m above home), global_position/local (Odometry), home_position/home,
    altitude, imu/data, battery, mission/waypoints (latched), mission/reached; /clock; /tf (map -> base_link),
    /tf_static (base_link -> camera optical frames); /gazebo/model_states;
    /depth_camera_frontal/rgb/image_raw (bgr8 112x168, 10 Hz sim), /depth_camera_frontal/rgb/camera_info,
    /depth_camera_frontal/depth/points (organised PointCloud2, optical frame), /depth_camera_frontal/depth/image_raw,
    the same for /depth_camera_downward (10x10, 3 Hz); ~real_time_factor (Float64, achieved, 1 Hz wall);
    ~ground_truth/odom (Odometry: the true pose, whatever GPS noise the FCU believes).
Subscribed: setpoint_raw/local (PositionTarget), setpoint_position/local (PoseStamped),
    setpoint_velocity/cmd_vel_unstamped (Twist), setpoint_velocity/cmd_vel (TwistStamped).
Services: cmd/arming, cmd/command, cmd/takeoff, cmd/land, set_mode, param/get, param/set, mission/push,
    mission/pull, mission/clear, set_stream_rate; /gazebo/set_model_state, /gazebo/get_model_state,
    /gazebo/pause_physics, /gazebo/unpause_physics, /gazebo/reset_world, /gazebo/reset_simulation.
"""
from __future__ import annotations

import threading
import time
from typing import Callable, List, Optional, Tuple

import rospy
import tf2_ros
from gazebo_msgs.msg import ModelStates
from gazebo_msgs.srv import (GetModelState, GetModelStateResponse, SetModelState, SetModelStateResponse)
from geometry_msgs.msg import PoseStamped, TransformStamped, Twist, TwistStamped
from mavros_msgs.msg import (Altitude, ExtendedState, HomePosition, PositionTarget, State, Waypoint, WaypointList,
                             WaypointReached)
from mavros_msgs.srv import (CommandBool, CommandBoolResponse, CommandLong, CommandLongResponse, CommandTOL,
                             CommandTOLResponse, ParamGet, ParamGetResponse, ParamSet, ParamSetResponse, SetMode,
                             SetModeResponse, StreamRate, StreamRateResponse, WaypointClear, WaypointClearResponse,
                             WaypointPull, WaypointPullResponse, WaypointPush, WaypointPushResponse)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState, Imu, NavSatFix, NavSatStatus
from std_msgs.msg import Float64
from std_srvs.srv import Empty, EmptyResponse

from uav_sim_bridge import commands, frames
from uav_sim_bridge import ros_messages as rm
from uav_sim_bridge.cameras import CameraSpec, camera_pose_in_world, organised_point_cloud
from uav_sim_bridge.flight_controller import MissionItem, Setpoint, SetpointError
from uav_sim_bridge.mavlink_endpoint import MavlinkConfig, MavlinkEndpoint  # MAVLink endpoint (issue 9)
from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
FORCE_DISARM_MAGIC = 21196.0
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4


class SimNode:
    """Owns the :class:`Simulator`; one thread steps it, ROS callbacks talk to it under one lock."""

    def __init__(self) -> None:
        gp = rospy.get_param
        self.mavros_ns = gp("~mavros_ns", "mavros").strip("/")
        self.rtf = float(gp("~rtf", 1.0))
        self.lockstep = bool(gp("~lockstep", False))
        self.lockstep_timeout = float(gp("~lockstep_timeout", 0.5))
        self.lockstep_cameras = {c.strip() for c in str(gp("~lockstep_cameras", "depth_camera_frontal")).split(",")
                                 if c.strip()}
        self.telemetry_period = 1.0 / float(gp("~telemetry_rate", 50.0))
        self.clock_period = 1.0 / float(gp("~clock_rate", 100.0))
        self.cameras_on = bool(gp("~cameras", True))
        if self.rtf < 0.0:
            raise ValueError(f"~rtf must be >= 0 (0 = as fast as possible), got {self.rtf}")
        config = SimConfig(
            seed=int(gp("~seed", 0)),
            scenario=str(gp("~scenario", "vineyard_row")),
            gui=bool(gp("~gui", False)),
            shadows=bool(gp("~shadows", True)),
            home_geodetic=(float(gp("~home_lat", 47.397742)), float(gp("~home_lon", 8.545594)),
                           float(gp("~home_alt", 488.0))),
            fc_params=dict(gp("~fcu_params", {}) or {}),
            gps_noise_sigma=float(gp("~gps_noise_sigma", 0.0)),
        )
        self.sim = Simulator(config)
        self.lock = threading.RLock()
        self.paused = bool(gp("~start_paused", False))
        self._gate = threading.Condition(self.lock)
        # lockstep: (stamp, arrival number, setpoint) waiting for the next gate
        self._pending: List[Tuple[float, int, Setpoint]] = []
        self._arrivals = 0
        self._bad_setpoints = 0
        self._last_state_key: Optional[tuple] = None
        self._last_landed: Optional[int] = None
        self._last_mission_seq = -1
        self._last_reached = -1
        self._pacing_reset = True
        self._frame_due = {spec.name: 0.0 for spec in config.cameras}
        self._next_clock = 0.0
        self._next_telemetry = 0.0
        self._next_slow = 0.0
        self._next_state = 0.0
        self._achieved_rtf = 0.0
        self._battery = 1.0
        self._specs = {spec.name: spec for spec in config.cameras}
        # Without lockstep, render in a child process on the other core; lockstep renders in line, since the
        # controller's answer to a frame has to arrive at that frame's sim time.
        self.worker = (self.sim.start_render_worker()
                       if self.cameras_on and bool(gp("~render_process", True)) and not self.lockstep else None)
        self._make_interfaces()
        # MAVLink endpoint (issue 9): PX4 SITL's UDP links on the same flight controller.
        self.mavlink: Optional[MavlinkEndpoint] = None
        if bool(gp("~mavlink", True)):
            self.mavlink = MavlinkEndpoint(self, MavlinkConfig.px4_sitl(
                bind=str(gp("~mavlink_bind", "127.0.0.1")), gcs_port=int(gp("~mavlink_port", 18570)),
                gcs_remote_port=int(gp("~mavlink_remote_port", 14550)),
                offboard_port=int(gp("~mavlink_offboard_port", 14580)),
                offboard_remote_port=int(gp("~mavlink_offboard_remote_port", 14540)),
                remote_host=str(gp("~mavlink_remote_host", "127.0.0.1"))),
                log_info=rospy.loginfo, log_warn=rospy.logwarn)
        rospy.loginfo("uav_sim_bridge: seed=%d scenario=%s rtf=%s lockstep=%s cameras=%s; models: %s",
                      config.seed, config.scenario, self.rtf or "max", self.lockstep, self.cameras_on,
                      ", ".join(self.sim.model_names()))

    # --- wiring -------------------------------------------------------------------------------------------

    def _n(self, name: str) -> str:
        return f"/{self.mavros_ns}/{name}"

    def _make_interfaces(self) -> None:
        P = rospy.Publisher
        self.pub_clock = P("/clock", Clock, queue_size=10)
        self.pub_state = P(self._n("state"), State, queue_size=10, latch=True)
        self.pub_ext = P(self._n("extended_state"), ExtendedState, queue_size=10)
        self.pub_pose = P(self._n("local_position/pose"), PoseStamped, queue_size=10)
        self.pub_vel = P(self._n("local_position/velocity_local"), TwistStamped, queue_size=10)
        self.pub_vel_body = P(self._n("local_position/velocity_body"), TwistStamped, queue_size=10)
        self.pub_odom = P(self._n("local_position/odom"), Odometry, queue_size=10)
        self.pub_global = P(self._n("global_position/global"), NavSatFix, queue_size=10)
        self.pub_rel_alt = P(self._n("global_position/rel_alt"), Float64, queue_size=10)
        self.pub_global_local = P(self._n("global_position/local"), Odometry, queue_size=10)
        self.pub_home = P(self._n("home_position/home"), HomePosition, queue_size=10, latch=True)
        self.pub_alt = P(self._n("altitude"), Altitude, queue_size=10)
        self.pub_imu = P(self._n("imu/data"), Imu, queue_size=10)
        self.pub_battery = P(self._n("battery"), BatteryState, queue_size=10)
        self.pub_waypoints = P(self._n("mission/waypoints"), WaypointList, queue_size=10, latch=True)
        self.pub_reached = P(self._n("mission/reached"), WaypointReached, queue_size=10)
        self.pub_models = P("/gazebo/model_states", ModelStates, queue_size=10)
        self.pub_rtf = P("~real_time_factor", Float64, queue_size=1, latch=True)
        self.pub_truth = P("~ground_truth/odom", Odometry, queue_size=50)
        self.cam_pubs = {}
        for spec in self.sim.config.cameras:
            base = f"/{spec.name}"
            self.cam_pubs[spec.name] = dict(
                image=P(f"{base}/rgb/image_raw", rm.Image, queue_size=2),
                info=P(f"{base}/rgb/camera_info", rm.CameraInfo, queue_size=2),
                points=P(f"{base}/depth/points", rm.PointCloud2, queue_size=2),
                depth=P(f"{base}/depth/image_raw", rm.Image, queue_size=2),
            )
        self.tf = tf2_ros.TransformBroadcaster()
        self.tf_static = tf2_ros.StaticTransformBroadcaster()
        self._send_static_tf()

        S = rospy.Subscriber
        self._subs = [
            S(self._n("setpoint_raw/local"), PositionTarget, self._on_setpoint, (rm.setpoint_from_raw, True),
              queue_size=10, tcp_nodelay=True),
            S(self._n("setpoint_position/local"), PoseStamped, self._on_setpoint, (rm.setpoint_from_pose, True),
              queue_size=10, tcp_nodelay=True),
            S(self._n("setpoint_velocity/cmd_vel_unstamped"), Twist, self._on_setpoint,
              (rm.setpoint_from_twist, False), queue_size=10, tcp_nodelay=True),
            S(self._n("setpoint_velocity/cmd_vel"), TwistStamped, self._on_setpoint,
              (lambda m: rm.setpoint_from_twist(m.twist), True), queue_size=10, tcp_nodelay=True),
        ]
        V = rospy.Service
        self._srvs = [
            V(self._n("cmd/arming"), CommandBool, self._srv_arming),
            V(self._n("cmd/command"), CommandLong, self._srv_command),
            V(self._n("cmd/takeoff"), CommandTOL, self._srv_takeoff),
            V(self._n("cmd/land"), CommandTOL, self._srv_land),
            V(self._n("set_mode"), SetMode, self._srv_set_mode),
            V(self._n("param/get"), ParamGet, self._srv_param_get),
            V(self._n("param/set"), ParamSet, self._srv_param_set),
            V(self._n("mission/push"), WaypointPush, self._srv_mission_push),
            V(self._n("mission/pull"), WaypointPull, self._srv_mission_pull),
            V(self._n("mission/clear"), WaypointClear, self._srv_mission_clear),
            V(self._n("set_stream_rate"), StreamRate, self._srv_stream_rate),
            V("/gazebo/set_model_state", SetModelState, self._srv_set_model_state),
            V("/gazebo/get_model_state", GetModelState, self._srv_get_model_state),
            V("/gazebo/pause_physics", Empty, self._srv_pause),
            V("/gazebo/unpause_physics", Empty, self._srv_unpause),
            V("/gazebo/reset_world", Empty, self._srv_reset_world),
            V("/gazebo/reset_simulation", Empty, self._srv_reset_world),
        ]

    def _send_static_tf(self) -> None:
        transforms = []
        for spec in self.sim.config.cameras:
            t, q = camera_pose_in_world(spec, (0.0, 0.0, 0.0), frames.IDENTITY_QUAT)
            msg = TransformStamped()
            msg.header = rm.header(0.0, "base_link")
            msg.child_frame_id = f"{spec.name}_optical_frame"
            msg.transform.translation = rm.vector3(t)
            msg.transform.rotation = rm.quaternion(q)
            transforms.append(msg)
        self.tf_static.sendTransform(transforms)

    # --- setpoints ---------------------------------------------------------------------------------------

    def _on_setpoint(self, msg, args: Tuple[Callable, bool]) -> None:
        convert, stamped = args
        try:
            sp = convert(msg)
        except (SetpointError, ValueError) as exc:
            self._bad_setpoints += 1
            rospy.logwarn_throttle(2.0, f"uav_sim_bridge: setpoint dropped ({self._bad_setpoints} so far), "
                                        f"keeping the last valid one: {exc}")
            return
        with self._gate:
            now = self.sim.time
            stamp = rm.stamp_seconds(msg.header) if stamped else 0.0
            # An unstamped (0) setpoint counts as sent now, as mavros would stamp it on arrival.
            effective = stamp if stamp > 0.0 else now
            if self.lockstep:
                self._arrivals += 1
                self._pending.append((effective, self._arrivals, sp))
                self._gate.notify_all()
            else:
                self.sim.fc.set_setpoint(sp, now)

    def _apply_pending(self) -> None:
        """Lockstep: apply the newest pending setpoint at the gate instant (deterministic in sim time)."""
        if self._pending:
            newest = max(self._pending, key=lambda item: (item[0], item[1]))  # newest stamp, then last to arrive
            self._pending.clear()
            self.sim.fc.set_setpoint(newest[2], self.sim.time)

    def _stream_active(self) -> bool:
        """A controller is streaming: setpoints wait at the gate, or the FCU saw one within COM_OF_LOSS_T."""
        if self._pending:
            return True
        last = self.sim.fc.last_setpoint_time
        return last is not None and self.sim.time - last <= float(self.sim.fc.get_param("COM_OF_LOSS_T"))

    def _answered(self, frame_time: float, arrivals_before: int) -> bool:
        return any(stamp >= frame_time - 1e-6 and n > arrivals_before for stamp, n, _ in self._pending)

    def _lockstep_gate(self, frame_time: float, arrivals_before: int) -> None:
        """Hold the sim at a camera frame until the controller answers it (bounded wall-clock wait)."""
        with self._gate:
            if not self._stream_active():
                self._apply_pending()
                return
            deadline = time.monotonic() + self.lockstep_timeout
            while not self._answered(frame_time, arrivals_before) and not rospy.is_shutdown():
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    rospy.logwarn_throttle(5.0, "uav_sim_bridge: lockstep: no setpoint for frame t=%.2f within "
                                                "%.2f s wall; continuing" % (frame_time, self.lockstep_timeout))
                    break
                self._gate.wait(remaining)
            self._apply_pending()
        self._pacing_reset = True

    # --- services: mavros ---------------------------------------------------------------------------------

    def _log_result(self, what: str, ok: bool, reason: str) -> None:
        if ok:
            rospy.loginfo(f"uav_sim_bridge: {what}: {reason or 'ok'}")
        else:
            rospy.logwarn(f"uav_sim_bridge: {what} refused: {reason}")

    def _srv_arming(self, req) -> CommandBoolResponse:
        with self.lock:
            ok, reason = (self.sim.fc.arm(self.sim.time) if req.value else self.sim.fc.disarm(self.sim.time))
        self._log_result("arm" if req.value else "disarm", ok, reason)
        return CommandBoolResponse(success=ok, result=MAV_RESULT_ACCEPTED if ok else MAV_RESULT_DENIED)

    def _srv_set_mode(self, req) -> SetModeResponse:
        mode = req.custom_mode.strip()
        with self.lock:
            if not mode and req.base_mode:
                ok, reason = False, f"base_mode {req.base_mode} without custom_mode is not supported"
            else:
                ok, reason = self.sim.fc.set_mode(mode, self.sim.time)
        self._log_result(f"set_mode {mode!r}", ok, reason)
        return SetModeResponse(mode_sent=ok)

    def _takeoff_altitude(self, amsl: float) -> Optional[float]:
        """CommandTOL altitude is AMSL (as mavros/PX4); 0 or NaN means MIS_TAKEOFF_ALT."""
        return commands.takeoff_altitude(self.sim, amsl)

    def _srv_takeoff(self, req) -> CommandTOLResponse:
        with self.lock:
            ok, reason = self.sim.fc.takeoff(self.sim.time, self._takeoff_altitude(req.altitude))
        self._log_result("takeoff", ok, reason)
        return CommandTOLResponse(success=ok, result=MAV_RESULT_ACCEPTED if ok else MAV_RESULT_DENIED)

    def _srv_land(self, req) -> CommandTOLResponse:
        with self.lock:
            ok, reason = self.sim.fc.land(self.sim.time)
        self._log_result("land", ok, reason)
        return CommandTOLResponse(success=ok, result=MAV_RESULT_ACCEPTED if ok else MAV_RESULT_DENIED)

    def execute_command_long(self, command: int, params: Tuple[float, ...]) -> Tuple[int, str]:
        """MAV_CMD handling shared with the MAVLink endpoint (see uav_sim_bridge.commands): (MAV_RESULT, reason)."""
        return commands.execute_command_long(self.sim, command, params)

    def _srv_command(self, req) -> CommandLongResponse:
        params = (req.param1, req.param2, req.param3, req.param4, req.param5, req.param6, req.param7)
        with self.lock:
            result, reason = self.execute_command_long(int(req.command), params)
        self._log_result(f"command {req.command}", result == MAV_RESULT_ACCEPTED, reason)
        return CommandLongResponse(success=result == MAV_RESULT_ACCEPTED, result=result)

    def _param_value(self, name: str):
        from mavros_msgs.msg import ParamValue

        value = self.sim.fc.get_param(name)
        if self.sim.fc.param_is_int(name):
            return ParamValue(integer=int(value), real=0.0)
        return ParamValue(integer=0, real=float(value))

    def _srv_param_get(self, req) -> ParamGetResponse:
        with self.lock:
            if req.param_id not in self.sim.fc.param_names():
                rospy.logwarn(f"uav_sim_bridge: param/get: unknown parameter {req.param_id!r}")
                return ParamGetResponse(success=False)
            return ParamGetResponse(success=True, value=self._param_value(req.param_id))

    def _srv_param_set(self, req) -> ParamSetResponse:
        with self.lock:
            name = req.param_id
            if name not in self.sim.fc.param_names():
                rospy.logwarn(f"uav_sim_bridge: param/set: unknown parameter {name!r}")
                return ParamSetResponse(success=False)
            # mavros semantics: a non-zero integer field wins, otherwise the real field.
            value = req.value.integer if req.value.integer != 0 else req.value.real
            ok, reason = self.sim.fc.set_param(name, value)
            self._log_result(f"param/set {name}={value}", ok, reason)
            return ParamSetResponse(success=ok, value=self._param_value(name))

    def _waypoint_list(self) -> WaypointList:
        fc = self.sim.fc
        wps = []
        for i, item in enumerate(fc.mission_items):
            wps.append(Waypoint(frame=Waypoint.FRAME_LOCAL_ENU, command=item.command, is_current=(i == fc.mission_seq),
                                autocontinue=True, param1=float(item.hold_time), param2=float(item.acceptance_radius),
                                x_lat=item.x, y_long=item.y, z_alt=item.z))
        return WaypointList(current_seq=max(fc.mission_seq, 0), waypoints=wps)

    def _srv_mission_push(self, req) -> WaypointPushResponse:
        with self.lock:
            fc = self.sim.fc
            items: List[MissionItem] = list(fc.mission_items[: req.start_index]) if req.start_index else []
            try:
                home_local = fc.home
                for wp in req.waypoints:
                    x, y, z = rm.waypoint_xyz(wp.frame, wp.x_lat, wp.y_long, wp.z_alt, self.sim.config.home_geodetic,
                                              home_local)
                    items.append(MissionItem(x=x, y=y, z=z, command=int(wp.command), hold_time=float(wp.param1),
                                             acceptance_radius=float(wp.param2) if wp.param2 > 0 else None))
                ok, reason = fc.upload_mission(items)
            except (ValueError, TypeError) as exc:
                ok, reason = False, str(exc)
            self._log_result(f"mission/push of {len(req.waypoints)} items", ok, reason)
            if ok:
                self.pub_waypoints.publish(self._waypoint_list())
            return WaypointPushResponse(success=ok, wp_transfered=len(req.waypoints) if ok else 0)

    def _srv_mission_pull(self, req) -> WaypointPullResponse:
        with self.lock:
            wl = self._waypoint_list()
        self.pub_waypoints.publish(wl)
        return WaypointPullResponse(success=True, wp_received=len(wl.waypoints))

    def _srv_mission_clear(self, req) -> WaypointClearResponse:
        with self.lock:
            self.sim.fc.clear_mission()
            wl = self._waypoint_list()
        self.pub_waypoints.publish(wl)
        return WaypointClearResponse(success=True)

    def _srv_stream_rate(self, req) -> StreamRateResponse:
        # Telemetry rates are fixed by ~telemetry_rate; accept the request as PX4 does for unknown streams.
        rospy.loginfo(f"uav_sim_bridge: set_stream_rate id={req.stream_id} rate={req.message_rate} on={req.on_off}")
        return StreamRateResponse()

    # --- services: gazebo ---------------------------------------------------------------------------------

    def _srv_set_model_state(self, req) -> SetModelStateResponse:
        s = req.model_state
        frame = s.reference_frame.strip()
        if frame not in ("", "world", "map"):
            return SetModelStateResponse(success=False,
                                         status_message=f"reference_frame '{frame}' not supported (use map/world)")
        pose = ModelPose(
            (s.pose.position.x, s.pose.position.y, s.pose.position.z),
            (s.pose.orientation.x, s.pose.orientation.y, s.pose.orientation.z, s.pose.orientation.w),
            (s.twist.linear.x, s.twist.linear.y, s.twist.linear.z),
            (s.twist.angular.x, s.twist.angular.y, s.twist.angular.z))
        with self.lock:
            try:
                self.sim.set_model(s.model_name, pose)
            except (KeyError, ValueError) as exc:
                msg = str(exc).strip("'\"")
                rospy.logwarn(f"uav_sim_bridge: set_model_state refused: {msg}")
                return SetModelStateResponse(success=False, status_message=msg)
        return SetModelStateResponse(success=True, status_message=f"moved {s.model_name}")

    def _srv_get_model_state(self, req) -> GetModelStateResponse:
        with self.lock:
            try:
                m = self.sim.get_model(req.model_name)
            except KeyError as exc:
                return GetModelStateResponse(success=False, status_message=str(exc).strip("'\""))
            stamp = self.sim.time
        return GetModelStateResponse(header=rm.header(stamp, "map"), pose=rm.pose(m.position, m.orientation),
                                     twist=rm.twist(m.linear, m.angular), success=True, status_message="ok")

    def _srv_pause(self, req) -> EmptyResponse:
        with self.lock:
            self.paused = True
        rospy.loginfo("uav_sim_bridge: physics paused at t=%.3f", self.sim.time)
        return EmptyResponse()

    def _srv_unpause(self, req) -> EmptyResponse:
        with self.lock:
            self.paused = False
            self._pacing_reset = True
        rospy.loginfo("uav_sim_bridge: physics unpaused at t=%.3f", self.sim.time)
        return EmptyResponse()

    def _srv_reset_world(self, req) -> EmptyResponse:
        with self.lock:
            positions = self.sim.reset_world()
        rospy.loginfo("uav_sim_bridge: world reset; targets at %s",
                      ", ".join(f"({x:.1f}, {y:.1f})" for x, y in positions))
        return EmptyResponse()

    # --- publishing ---------------------------------------------------------------------------------------

    def _publish_clock(self, t: float) -> None:
        self.pub_clock.publish(Clock(clock=rospy.Time.from_sec(t)))

    def _publish_state(self, t: float, force: bool = False) -> None:
        fc = self.sim.fc
        key = (fc.armed, fc.mode)
        if not force and key == self._last_state_key:
            return
        self._last_state_key = key
        self.pub_state.publish(State(header=rm.header(t, ""), connected=True, armed=fc.armed,
                                     guided=fc.mode in ("OFFBOARD",) or fc.mode.startswith("AUTO"),
                                     manual_input=False, mode=fc.mode,
                                     system_status=MAV_STATE_ACTIVE if fc.armed else MAV_STATE_STANDBY))

    def _publish_telemetry(self, t: float) -> None:
        if self.pub_truth.get_num_connections():
            true = self.sim.true_state()
            odom = Odometry(header=rm.header(t, "map"), child_frame_id="base_link")
            odom.pose.pose = rm.pose(true.position, true.orientation)
            odom.twist.twist = rm.twist(frames.rotate_inverse(true.orientation, true.velocity), true.angular_velocity)
            self.pub_truth.publish(odom)
        est = self.sim.estimated_state()
        true_z = self.sim.true_state().position[2]
        pos, vel, q, w_body = est.position, est.velocity, est.orientation, est.angular_velocity
        home = self.sim.fc.home
        if self.pub_pose.get_num_connections():
            self.pub_pose.publish(PoseStamped(header=rm.header(t, "map"), pose=rm.pose(pos, q)))
        if self.pub_vel.get_num_connections():
            self.pub_vel.publish(TwistStamped(header=rm.header(t, "map"), twist=rm.twist(vel, frames.rotate(q, w_body))))
        v_body = frames.rotate_inverse(q, vel)
        if self.pub_vel_body.get_num_connections():
            self.pub_vel_body.publish(TwistStamped(header=rm.header(t, "base_link"), twist=rm.twist(v_body, w_body)))
        if self.pub_odom.get_num_connections():
            odom = Odometry(header=rm.header(t, "map"), child_frame_id="base_link")
            odom.pose.pose = rm.pose(pos, q)
            odom.twist.twist = rm.twist(v_body, w_body)
            self.pub_odom.publish(odom)
        if self.pub_imu.get_num_connections():
            a = self.sim.linear_acceleration
            specific_force = frames.rotate_inverse(q, (a[0], a[1], a[2] + 9.81))
            imu = Imu(header=rm.header(t, "base_link"), orientation=rm.quaternion(q),
                      angular_velocity=rm.vector3(w_body), linear_acceleration=rm.vector3(specific_force))
            self.pub_imu.publish(imu)
        if self.pub_rel_alt.get_num_connections():
            self.pub_rel_alt.publish(Float64(data=pos[2] - home[2]))
        if self.pub_global.get_num_connections():
            lat, lon, alt = self.sim.geodetic(pos)
            self.pub_global.publish(NavSatFix(header=rm.header(t, "base_link"),
                                              status=NavSatStatus(status=NavSatStatus.STATUS_FIX,
                                                                  service=NavSatStatus.SERVICE_GPS),
                                              latitude=lat, longitude=lon, altitude=alt,
                                              position_covariance_type=NavSatFix.COVARIANCE_TYPE_UNKNOWN))
        if self.pub_global_local.get_num_connections():
            odom = Odometry(header=rm.header(t, "map"), child_frame_id="base_link")
            odom.pose.pose = rm.pose((pos[0] - home[0], pos[1] - home[1], pos[2] - home[2]), q)
            odom.twist.twist = rm.twist(vel, frames.rotate(q, w_body))
            self.pub_global_local.publish(odom)
        if self.pub_alt.get_num_connections():
            terrain = self.sim.terrain_height(pos[0], pos[1])
            amsl = self.sim.config.home_geodetic[2] + pos[2]
            self.pub_alt.publish(Altitude(header=rm.header(t, "map"), monotonic=pos[2], amsl=amsl, local=pos[2],
                                          relative=pos[2] - home[2],
                                          terrain=self.sim.config.home_geodetic[2] + terrain,
                                          bottom_clearance=true_z - terrain))
        if self.tf.pub_tf.get_num_connections():
            tf = TransformStamped()
            tf.header = rm.header(t, "map")
            tf.child_frame_id = "base_link"
            tf.transform.translation = rm.vector3(pos)
            tf.transform.rotation = rm.quaternion(q)
            self.tf.sendTransform(tf)
        landed = int(self.sim.fc.landed_state)
        if landed != self._last_landed or t >= self._next_state:
            # on every change, and at 5 Hz otherwise (as mavros republishes EXTENDED_SYS_STATE)
            self._last_landed = landed
            self._next_state = t + 0.2
            self.pub_ext.publish(ExtendedState(header=rm.header(t, ""), vtol_state=ExtendedState.VTOL_STATE_MC,
                                               landed_state=landed))

    def _publish_slow(self, t: float) -> None:
        """1 Hz (sim) topics: state heartbeat, home, battery, model states."""
        self._publish_state(t, force=True)
        home = self.sim.fc.home
        lat, lon, alt = self.sim.geodetic(home)
        hp = HomePosition(header=rm.header(t, "map"), position=rm.point(home), orientation=rm.quaternion(frames.IDENTITY_QUAT))
        hp.geo.latitude, hp.geo.longitude, hp.geo.altitude = lat, lon, alt
        self.pub_home.publish(hp)
        if self.sim.fc.armed:
            self._battery = max(0.0, self._battery - 1.0 / 1800.0)  # ~30 min endurance at hover
        self.pub_battery.publish(BatteryState(header=rm.header(t, "base_link"), voltage=10.5 + 2.1 * self._battery,
                                              percentage=self._battery, present=True,
                                              power_supply_technology=BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO))

    def _publish_models(self, t: float) -> None:
        if not self.pub_models.get_num_connections():
            return
        names = self.sim.model_names()
        msg = ModelStates(name=names)
        for n in names:
            m = self.sim.get_model(n)
            msg.pose.append(rm.pose(m.position, m.orientation))
            msg.twist.append(rm.twist(m.linear, m.angular))
        self.pub_models.publish(msg)

    def _camera_wanted(self, spec: CameraSpec) -> bool:
        return any(pub.get_num_connections() for pub in self.cam_pubs[spec.name].values())

    def _publish_camera(self, spec: CameraSpec, t: float) -> None:
        with self.lock:
            frame = self.sim.render_camera(spec)
        self._publish_frame(spec, t, frame)

    def _publish_frame(self, spec: CameraSpec, t: float, frame) -> None:
        pubs = self.cam_pubs[spec.name]
        optical = f"{spec.name}_optical_frame"
        if pubs["image"].get_num_connections():
            pubs["image"].publish(rm.bgr_image(frame.bgr, t, optical))
        if pubs["info"].get_num_connections():
            pubs["info"].publish(rm.camera_info(spec, t, optical))
        if pubs["points"].get_num_connections():
            pubs["points"].publish(rm.organised_cloud(organised_point_cloud(frame.depth_m, spec), t, optical))
        if pubs["depth"].get_num_connections():
            pubs["depth"].publish(rm.depth_image(frame.depth_m, t, optical))

    def _drain_events(self) -> None:
        events = self.sim.fc.events
        while events:
            rospy.loginfo(f"uav_sim_bridge: FCU: {events.popleft()}")

    def _after_step(self, t: float) -> None:
        if self.mavlink is not None:  # MAVLink streams (issue 9): a float comparison unless one is due
            self.mavlink.tick(t)
        if t + 1e-9 >= self._next_clock:
            self._publish_clock(t)
            self._next_clock += self.clock_period
        frame_now = self.cameras_on and any(t + 1e-9 >= due for due in self._frame_due.values())
        # Telemetry also goes out at every camera frame, before it: a controller answering a frame (lockstep)
        # finds the pose with that frame's stamp.
        if t + 1e-9 >= self._next_telemetry or frame_now:
            with self.lock:
                self._publish_telemetry(t)
                self._publish_state(t)
                reached = self.sim.fc.mission_reached
                if reached != self._last_reached:
                    self._last_reached = reached
                    if reached >= 0:
                        self.pub_reached.publish(WaypointReached(header=rm.header(t, ""), wp_seq=reached))
                seq = self.sim.fc.mission_seq
                if seq != self._last_mission_seq:
                    self._last_mission_seq = seq
                    self.pub_waypoints.publish(self._waypoint_list())
            while self._next_telemetry <= t + 1e-9:
                self._next_telemetry += self.telemetry_period
        if t + 1e-9 >= self._next_slow:
            with self.lock:
                self._publish_slow(t)
                self._publish_models(t)
            self._next_slow += 1.0
        if self.cameras_on:
            for spec in self.sim.config.cameras:
                if t + 1e-9 >= self._frame_due[spec.name]:
                    self._frame_due[spec.name] += 1.0 / spec.rate_hz
                    gated = self.lockstep and spec.name in self.lockstep_cameras
                    with self.lock:
                        arrivals_before = self._arrivals  # before publishing: an answer cannot precede it
                    if self._camera_wanted(spec):
                        if self.worker is not None:
                            with self.lock:
                                s = self.sim.true_state()
                            self.worker.submit(spec, t, s.position, s.orientation)
                        else:
                            self._publish_camera(spec, t)
                    if gated:
                        self._lockstep_gate(t, arrivals_before)
            if self.worker is not None and self.worker.in_flight:
                # frames come back a few ms later; at most two in flight so rendering keeps pace with physics
                for name, stamp, frame in self.worker.collect(block=self.worker.in_flight > 2, timeout=5.0):
                    self._publish_frame(self._specs[name], stamp, frame)

    # --- main loop ----------------------------------------------------------------------------------------

    def spin(self) -> None:
        """Step the simulation until shutdown, pacing to ~rtf."""
        unlimited = self.rtf == 0.0 or self.rtf >= 1000.0
        wall0 = sim0 = 0.0
        rtf_wall, rtf_sim = time.monotonic(), self.sim.time
        self._publish_state(0.0, force=True)
        self._after_step(0.0)
        while not rospy.is_shutdown():
            if self.paused:
                time.sleep(0.005)
                self._pacing_reset = True
                continue
            with self.lock:
                self.sim.step()
                self._drain_events()
                t = self.sim.time
            self._after_step(t)
            now = time.monotonic()
            if self._pacing_reset:
                wall0, sim0 = now, t
                self._pacing_reset = False
            elif not unlimited:
                ahead = (t - sim0) / self.rtf - (now - wall0)
                if ahead > 0.002:
                    time.sleep(ahead)
            if now - rtf_wall >= 1.0:
                self._achieved_rtf = (t - rtf_sim) / (now - rtf_wall)
                self.pub_rtf.publish(Float64(data=self._achieved_rtf))
                rtf_wall, rtf_sim = now, t

    def shutdown(self) -> None:
        if self.mavlink is not None:  # MAVLink endpoint (issue 9)
            self.mavlink.close()
        with self.lock:
            self.sim.close()


def main() -> None:
    """Entry point of scripts/sim_node.py."""
    rospy.init_node("uav_sim_bridge")
    try:
        node = SimNode()
    except (ValueError, KeyError) as exc:
        rospy.logfatal(f"uav_sim_bridge: bad configuration: {exc}")
        raise SystemExit(2)
    try:
        node.spin()
    finally:
        node.shutdown()
