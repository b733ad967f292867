"""ROS node ``uav_sim_bridge``: the simulator behind mavros- and Gazebo-named interfaces (scripts/sim_node.py).

Every mavros client talks to it as it would to PX4 through mavros. Names below are relative to ``~mavros_ns``
(default ``mavros``), itself inside ``~ns`` and the node's namespace: ``/mavros/...`` in the root namespace,
``/uav1/mavros/...`` with ``~ns`` uav1 or when launched in ``<group ns="uav1">``. /clock and /gazebo/* are global,
as Gazebo's. Stamps are simulated time; /clock is published, so clients run with ``/use_sim_time: true``.

Several vehicles in one world (PX4's multi-vehicle SITL, ``~vehicles`` > 1): vehicle i lives under ``uav<i>/``
(``/uav1/mavros/state``, ``/uav1/depth_camera_frontal/...``, ``~uav1/ground_truth/odom``), is the Gazebo model
``<model_name>_<i>`` (``iris_1``) spawned ``~spacing`` m further along y than vehicle i-1, names its frames
``uav<i>/map``, ``uav<i>/base_link``, ... (a static ``world`` -> ``uav<i>/map`` transform places its local frame),
and speaks MAVLink as PX4 SITL instance ``~instance`` + i.

ROS parameters (private):
    ~seed (int, 0)               terrain, trees and target scenario seed
    ~scenario (str, vineyard_row) vineyard_row | scattered
    ~rtf (float, 1.0)            real-time factor target; 0 (or >= 1000) = as fast as the CPU allows. PX4's link-loss
                                 timeouts follow it (uav_sim_bridge.pacing): scaled as PX4_SIM_SPEED_FACTOR scales
                                 them at a fixed factor, on the wall clock at 0, in sim time under ~lockstep
    ~lockstep (bool, false)      while a setpoint stream is active, hold at each frame of the ~lockstep_cameras
                                 until the controller answers it: a setpoint stamped at or after the frame and
                                 received after it was published (bounded by ~lockstep_timeout); setpoints
                                 stamped more than one frame period ahead of sim time are refused (the node sets
                                 ~lockstep_setpoints_ahead (int) to their number, at most every 5 s wall)
    ~lockstep_cameras (str, depth_camera_frontal) comma-separated cameras whose frames the controller answers
    ~lockstep_timeout (float, 0.5) s of wall clock to wait at one frame for the controller; once a wait runs out,
                                 frames run free (no wait) until a fresh setpoint arrives (uav_sim_bridge.lockstep);
                                 the node sets ~lockstep_timeouts (int) to the number of waits that ran out,
                                 and once a second of sim time ~lockstep_wall ({frames, held_s, wall_s}: frames
                                 held for an answer, wall s of those waits, wall s since the node started) from
                                 which two readings give the controller's and the simulator's share of a run
    ~lockstep_pipeline (bool, false) lockstep with one gated frame of setpoint latency (uav_sim_bridge.lockstep):
                                 the answer to a gated frame is applied at the next gated frame, just before that
                                 frame goes out, so physics and rendering overlap the controller's work. The
                                 node then publishes only at gated frames (telemetry, /clock, FCU statustext and
                                 ungated cameras wait for the next one; ~real_time_factor, a wall-clock figure,
                                 keeps its wall-clock second) and runs every service request of its own (mavros,
                                 Gazebo, param) at the next gate, on its loop; a request no gate took within
                                 ~lockstep_timeout + 5 s wall is withdrawn, answered with an error and counted in
                                 ~gate_call_timeouts (int). Needs ~lockstep, ~cameras, a camera of
                                 ~lockstep_cameras and one vehicle. MAVLink commands are not deferred
    ~gui (bool, false)           PyBullet GUI window
    ~cameras (bool, true)        render the two depth cameras
    ~shadows (bool, true)        shadows in the camera images (painted by the world)
    ~appearance (str, default)   light / season / camera preset: default | low_sun | overcast | dry_season | camera
    ~render_process (bool, true) without lockstep, render the cameras in a child process (a frame is then
                                 published a few ms of wall clock after its stamp); a child that dies or hangs is
                                 started again once, then the node renders in its own process (logged)
    ~start_paused (bool, false)  start with physics paused (/gazebo/unpause_physics starts it)
    ~setpoints_dropped (int, set by the node) setpoints refused (NaN / inf, beyond the position limit, a frame
                                 or type mask PX4 would not take), updated once a second of sim time when it changed
    ~faults (dict, set by the node) what the node survived, updated once a second of sim time when it changed:
                                 loop (exceptions after a step: logged, counted, the loop goes on),
                                 log_lines_suppressed (request log lines held back: at most 20 per kind per 10 s),
                                 mavlink_handler_errors (MAVLink handlers, batches and streams that raised:
                                 logged, counted, heartbeats go on),
                                 render_worker (with ~render_process: RenderWorker.counters(), restarts, deaths,
                                 answer_timeouts, write_timeouts, dropped_frames, coalesced_moves; in_process 1
                                 once it gave up)
    ~fatal (str, set by the node) why the node ended, when a physics step failed or 100 steps in a row faulted
                                 (also logged as fatal; the node then exits with status 1)
    ~lockstep_timeout, ~telemetry_rate, ~clock_rate must be finite and > 0, ~rtf >= 0: a bad value is a fatal
                                 "bad configuration" (exit status 2)
    ~gps_noise_sigma (float, 0)  m, horizontal GPS/estimator noise the FCU itself believes
    ~telemetry_rate (float, 50)  Hz (sim time) for pose, velocity, odom, imu, tf
    ~clock_rate (float, 100)     Hz (sim time) for /clock
    ~home_lat, ~home_lon, ~home_alt (deg, deg, m) geodetic position of the map origin
    ~fcu_params (dict, {})       PX4 parameter overrides, e.g. {COM_OF_LOSS_T: 1.0}
    ~ns (str, "")                namespace of this vehicle's names, inside the node's (uav1: /uav1/mavros/...)
    ~mavros_ns (str, mavros)     mavros's namespace, inside ~ns
    ~model_name (str, iris)      the vehicle's Gazebo model name (with several: <model_name>_<i>)
    ~tf_prefix (str, "")         prefix of the frame names: <tf_prefix>/map, <tf_prefix>/base_link, ... (with
                                 several vehicles: uav<i>)
    ~vehicles (int, 1)           vehicles in the world (uav0, uav1, ...; PX4's multi-vehicle SITL)
    ~spacing (float, 3.0)        m along y between consecutive vehicles' spawn points (PX4's sitl_multiple_run.sh)
    ~instance (int, 0)           PX4 SITL instance number (its -i): the MAVLink local ports and the offboard
                                 link's remote port are offset by it, and MAV_SYS_ID is instance + 1
    MAVLink endpoint (uav_sim_bridge.mavlink; the same vehicle, FCU, params and mission):
    ~mavlink (bool, true)        speak MAVLink v2 over UDP like PX4 SITL instance ~instance (ports below are
                                 instance 0's)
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
    /tf_static (base_link -> <camera>_link -> <camera>_optical_frame); /gazebo/model_states;
    /depth_camera_frontal/rgb/image_raw (bgr8 112x168, 10 Hz sim), /depth_camera_frontal/rgb/camera_info,
    /depth_camera_frontal/depth/points (organised PointCloud2, optical frame), /depth_camera_frontal/depth/image_raw
    (32FC1, m), /depth_camera_frontal/depth/camera_info (the rgb intrinsics: depth is registered to the image),
    the same for /depth_camera_downward (10x10, 3 Hz); ~real_time_factor (Float64, achieved, 1 Hz wall);
    ~ground_truth/odom (Odometry: the true pose, whatever GPS noise the FCU believes; zero covariances). imu/data,
    local_position/odom and global_position/local carry covariances (uav_sim_bridge.ros_messages; ~gps_noise_sigma
    widens the horizontal position's).
Subscribed: setpoint_raw/local (PositionTarget), setpoint_position/local (PoseStamped),
    setpoint_velocity/cmd_vel_unstamped (Twist), setpoint_velocity/cmd_vel (TwistStamped).
Services: cmd/arming, cmd/command, cmd/takeoff, cmd/land, set_mode, param/get, param/set, mission/push,
    mission/pull, mission/clear, set_stream_rate; /gazebo/set_model_state, /gazebo/get_model_state,
    /gazebo/pause_physics, /gazebo/unpause_physics, /gazebo/reset_world, /gazebo/reset_simulation.
"""
from __future__ import annotations

import math
import os
import threading
import time
from typing import Callable, Dict, List, Optional, Tuple

import rospy
import tf2_ros
from gazebo_msgs.msg import ModelStates
from gazebo_msgs.srv import GetModelState, GetModelStateResponse, SetModelState, SetModelStateResponse
from geographic_msgs.msg import GeoPoseStamped
from geometry_msgs.msg import PoseStamped, TransformStamped, Twist, TwistStamped, Vector3Stamped
from mavros_msgs.msg import (VFR_HUD, Altitude, AttitudeTarget, CameraImageCaptured, EstimatorStatus, ExtendedState,
                             GlobalPositionTarget, HomePosition, PositionTarget, RCIn, State, StatusText, Thrust,
                             Waypoint, WaypointList, WaypointReached)
from mavros_msgs.srv import (CommandBool, CommandBoolResponse, CommandHome, CommandHomeResponse, CommandInt,
                             CommandIntResponse, CommandLong, CommandLongResponse, CommandTOL, CommandTOLResponse,
                             CommandTriggerControl, CommandTriggerControlResponse, MessageInterval,
                             MessageIntervalResponse, SetMode, SetModeResponse, StreamRate, StreamRateResponse,
                             WaypointClear, WaypointClearResponse, WaypointPull, WaypointPullResponse, WaypointPush,
                             WaypointPushResponse, WaypointSetCurrent, WaypointSetCurrentResponse)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState, CameraInfo, Image, Imu, NavSatFix, NavSatStatus, PointCloud2, TimeReference
from std_msgs.msg import Float64, UInt32
from std_srvs.srv import Empty, EmptyResponse

from uav_common import frames
from uav_common import sensor_messages as sm
from uav_sim_bridge import ros_messages as rm
from uav_sim_bridge.cameras import CameraSpec, organised_point_cloud
from uav_sim_bridge.fcu import commands, mission, modes
from uav_sim_bridge.fcu.mission import MissionItemError
from uav_sim_bridge.fcu.setpoints import AttitudeSetpoint, SetpointError
from uav_sim_bridge.fcu.params import sim_speed_params
from uav_sim_bridge.lockstep import GateCalls, LockstepGate, Outcome
from uav_sim_bridge.log_limit import KindLimiter
from uav_sim_bridge import pacing, tcpros_limit
from uav_sim_bridge.mavlink import MavlinkConfig, MavlinkEndpoint
from uav_sim_bridge.mavros_param import MavrosParamPlugin
from uav_sim_bridge.render_worker import RenderWorkerFailed
from uav_sim_bridge.ros_clock import OwnClock
from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator


MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
FORCE_DISARM_MAGIC = 21196.0
ATTITUDE_PAIR_WINDOW = 0.1  # s between the stamps of an attitude (or rates) message and the thrust it goes with
GATE_CALL_MARGIN_S = 5.0  # s (wall) a pipelined service request may wait beyond ~lockstep_timeout for a gate
LOG_BURST, LOG_WINDOW_S = 20, 10.0  # log lines of one kind let through per window of s (wall), the rest counted
RENDER_WAIT_S = 5.0  # s (wall) the render worker may take for a frame before it counts as hung (restarted)


class SimNode:
    """Owns the :class:`Simulator` of one vehicle; one thread steps it, ROS callbacks talk to it under one lock.

    With several vehicles there is one SimNode per vehicle in the one process: the first (the primary) owns the
    world, /clock, the Gazebo services and the loop that steps every vehicle; each further one is made with
    ``primary`` and serves its own vehicle's interfaces under ``uav<index>/``.
    """

    def __init__(self, index: int = 0, primary: Optional["SimNode"] = None) -> None:
        gp = rospy.get_param
        self.index = index
        # Clients can send requests as fast as the network carries them: their log lines are rate-limited per kind
        self._info = KindLimiter(rospy.loginfo, burst=LOG_BURST, window_s=LOG_WINDOW_S)
        self._warn = KindLimiter(rospy.logwarn, burst=LOG_BURST, window_s=LOG_WINDOW_S)
        self.primary = primary or self
        self.vehicles = int(gp("~vehicles", 1))
        if self.vehicles < 1:
            raise ValueError(f"~vehicles must be >= 1, got {self.vehicles}")
        ns = str(gp("~ns", "")).strip("/")
        vehicle_ns = "/".join(part for part in (ns, "" if self.vehicles == 1 else f"uav{index}") if part)
        self.prefix = f"{vehicle_ns}/" if vehicle_ns else ""  # PX4's multi-vehicle namespaces: uav0, uav1, ...
        tf_prefix = str(gp("~tf_prefix", "")).strip("/") if self.vehicles == 1 else self.prefix.strip("/")
        self.frame_prefix = f"{tf_prefix}/" if tf_prefix else ""
        self.map_frame, self.base_frame = f"{self.frame_prefix}map", f"{self.frame_prefix}base_link"
        self.world_frame = "map" if self.vehicles == 1 else "world"  # the frame of the Gazebo model poses
        self.instance = int(gp("~instance", 0)) + index
        if self.instance < 0:
            raise ValueError(f"~instance must be >= 0, got {self.instance}")
        model_name = str(gp("~model_name", "iris")).strip()
        if not model_name:
            raise ValueError("~model_name must not be empty")
        spawn = [float(gp(f"~{k}", 0.0)) for k in ("x", "y", "z", "R", "P", "Y")]
        spawn[1] += float(gp("~spacing", 3.0)) * index
        self.mavros_ns = gp("~mavros_ns", "mavros").strip("/")
        self.rtf = pacing.check_rtf(gp("~rtf", 1.0))
        self.lockstep = bool(gp("~lockstep", False))
        self.lockstep_timeout = pacing.positive_finite("~lockstep_timeout", gp("~lockstep_timeout", 0.5))
        rospy.set_param(self._private("lockstep_timeouts"), 0)
        rospy.set_param(self._private("gate_call_timeouts"), 0)
        self._wall_start = time.monotonic()
        self.lockstep_cameras = {c.strip() for c in str(gp("~lockstep_cameras", "depth_camera_frontal")).split(",")
                                 if c.strip()}
        self.pipeline = bool(gp("~lockstep_pipeline", False))
        self.telemetry_period = 1.0 / pacing.positive_finite("~telemetry_rate", gp("~telemetry_rate", 50.0))
        self.clock_period = 1.0 / pacing.positive_finite("~clock_rate", gp("~clock_rate", 100.0))
        self.cameras_on = bool(gp("~cameras", True))
        config = SimConfig(
            seed=int(gp("~seed", 0)),
            scenario=str(gp("~scenario", "vineyard_row")),
            gui=bool(gp("~gui", False)),
            shadows=bool(gp("~shadows", True)),
            appearance=str(gp("~appearance", "default")),
            home_geodetic=(float(gp("~home_lat", 47.397742)), float(gp("~home_lon", 8.545594)),
                           float(gp("~home_alt", 488.0))),
            # PX4's rcS sets MAV_SYS_ID to instance + 1 (instance 0 keeps the default, 1)
            fc_params={**({"MAV_SYS_ID": self.instance + 1} if self.instance else {}),
                       **dict(gp("~fcu_params", {}) or {})},
            gps_noise_sigma=float(gp("~gps_noise_sigma", 0.0)),
            spawn=tuple(spawn),  # type: ignore[arg-type]
            model_name=model_name if self.vehicles == 1 else f"{model_name}_{index}",
            instance=self.instance,
        )
        self._check_pipeline(config)
        self.sim = Simulator(config, share_world_with=primary.sim if primary is not None else None)
        self.lock = primary.lock if primary is not None else pacing.YieldingLock()
        self._loss_timing = self._apply_loss_timing(config)
        self.nodes: List[SimNode] = primary.nodes if primary is not None else []  # every vehicle's, primary first
        self.nodes.append(self)
        # every vehicle's static transforms: the one /tf_static broadcaster latches them all at once
        self._static_tfs: List[TransformStamped] = primary._static_tfs if primary is not None else []
        self.paused = bool(gp("~start_paused", False))
        self._gate = threading.Condition(self.lock)
        # lockstep: a setpoint may lead sim time by one frame period of the gated cameras, no more
        self._lockstep = LockstepGate(max_lead_s=max((1.0 / spec.rate_hz for spec in config.cameras
                                                      if spec.name in self.lockstep_cameras), default=math.inf))
        self._calls = GateCalls()  # pipelined lockstep: service requests waiting for the gate
        self._unanswered: Optional[float] = None  # pipelined: s sim of the gated frame whose answer is still due
        # pipelined: the gated frames rendered before the gate, by camera: (their messages, camera-noise frame number)
        self._prerendered: Dict[str, Tuple[List[Tuple[rospy.Publisher, object]], int]] = {}
        self._next_ahead_report = 0.0  # time.monotonic() of the next report of setpoints stamped ahead
        self._bad_setpoints = 0
        self._bad_setpoints_reported = 0
        self._last_state_key: Optional[tuple] = None
        self._last_landed: Optional[int] = None
        self._last_mission_seq: Optional[Tuple[int, int]] = None
        self._reached_cursor = 0
        self._text_cursor = 0  # PX4 STATUSTEXTs published so far (fc.texts_since)
        self._pacing_reset = True
        self._faults = pacing.LoopFaults()
        self.fatal_reason: Optional[str] = None  # why the loop ended the node (see _fatal)
        self._faults_reported: Dict[str, object] = {}
        self._render_counts: Optional[Dict[str, int]] = None  # the render worker's, once it gave up (in_process 1)
        self._frame_due = {spec.name: 0.0 for spec in config.cameras}
        self._next_clock = 0.0
        self._next_telemetry = 0.0
        self._next_slow = 0.0
        self._next_state = 0.0
        self._achieved_rtf = 0.0
        self._battery = 1.0
        self._specs = {spec.name: spec for spec in config.cameras}
        self._att_parts: Dict[str, Tuple[object, float]] = {}  # setpoint_attitude: newest (msg, stamp) per part
        self._next_vfr = 0.0
        self._home_seen: Optional[Tuple[float, float, float]] = None
        # Without lockstep, render in a child process on the other core; lockstep renders in line, since the
        # controller's answer to a frame has to arrive at that frame's sim time. Several vehicles render in line
        # too: a worker per vehicle would need the cores the vehicles' controllers run on.
        self.worker = (self.sim.start_render_worker(log_warn=lambda m: rospy.logwarn(f"uav_sim_bridge: {m}"))
                       if self.cameras_on and bool(gp("~render_process", True)) and not self.lockstep
                       and self.vehicles == 1 else None)
        self._make_interfaces()
        self.params = MavrosParamPlugin(self.sim.fc.params, self.lock, rospy.resolve_name(self._n("")).rstrip("/"),
                                        self._log_result, defer=self._at_gate)
        self.params.pull()  # mavros pulls the FCU's parameters once connected
        # MAVLink endpoint: PX4 SITL's UDP links on the same flight controller.
        self.mavlink: Optional[MavlinkEndpoint] = None
        if bool(gp("~mavlink", True)):
            i = self.instance
            self.mavlink = MavlinkEndpoint(self, MavlinkConfig.px4_sitl(
                bind=str(gp("~mavlink_bind", "127.0.0.1")), gcs_port=instance_port(int(gp("~mavlink_port", 18570)), i),
                gcs_remote_port=int(gp("~mavlink_remote_port", 14550)),
                offboard_port=instance_port(int(gp("~mavlink_offboard_port", 14580)), i),
                offboard_remote_port=instance_port(int(gp("~mavlink_offboard_remote_port", 14540)), i),
                remote_host=str(gp("~mavlink_remote_host", "127.0.0.1")),
                system_id=int(self.sim.fc.get_param("MAV_SYS_ID"))),
                log_info=rospy.loginfo, log_warn=rospy.logwarn)
        inert = str(gp("~inert_launch_args", "")).strip()
        if inert and primary is None:
            rospy.loginfo(f"uav_sim_bridge: PX4 launch arguments accepted without effect: {inert}")
        rospy.loginfo("uav_sim_bridge: %sseed=%d scenario=%s rtf=%s lockstep=%s cameras=%s; models: %s",
                      f"vehicle {index} ({self.prefix.strip('/')}, MAVLink instance {self.instance}): "
                      if self.vehicles > 1 else "", config.seed, config.scenario, self.rtf or "max", self.lockstep,
                      self.cameras_on, ", ".join(self.sim.model_names()))

    # --- wiring -------------------------------------------------------------------------------------------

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

    def _apply_loss_timing(self, config: SimConfig) -> pacing.LossTiming:
        """PX4 at any speed (uav_sim_bridge.pacing): the loss timeouts on the wall clock at rtf 0, scaled as PX4's
        rcS scales them by PX4_SIM_SPEED_FACTOR at a fixed factor (over ~fcu_params too, as rcS's `param set`
        runs after PX4_PARAM_* overrides in v1.16), in simulated time under lockstep."""
        timing = pacing.loss_timing(self.rtf, self.lockstep, os.environ.get("PX4_SIM_SPEED_FACTOR"))
        fc = self.sim.fc
        if timing.wall:
            fc.set_link_clock(time.monotonic)
        if timing.speed_factor is not None:
            for name, value in sim_speed_params(timing.speed_factor).items():
                ok, reason = fc.params.set(name, value, check_range=False)
                if not ok:
                    raise ValueError(reason)
        rospy.loginfo(f"uav_sim_bridge: {timing.describe()}: " + ", ".join(
            f"{n}={fc.get_param(n):g}" for n in ("COM_OF_LOSS_T", "COM_RC_LOSS_T", "COM_DL_LOSS_T", "COM_OBC_LOSS_T")))
        return timing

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

    def _make_interfaces(self) -> None:
        """Publishers (mavros, Gazebo, cameras, tf), then the setpoint subscriptions, then the services."""
        self._advertise()
        self._subscribe_setpoints()
        self._serve()

    def _advertise(self) -> None:
        P = rospy.Publisher
        if self.is_primary:
            self.own_clock = OwnClock()
            self.pub_clock = P("/clock", Clock, queue_size=10)
            self.pub_models = P("/gazebo/model_states", ModelStates, queue_size=10)
            self.pub_rtf = P("~real_time_factor", Float64, queue_size=1, latch=True)
            self.tf = tf2_ros.TransformBroadcaster()
            self.tf_static = tf2_ros.StaticTransformBroadcaster()
        else:  # one broadcaster per process: a second latched /tf_static publisher would hide the first's
            self.tf, self.tf_static = self.primary.tf, self.primary.tf_static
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
        self.pub_compass = P(self._n("global_position/compass_hdg"), Float64, queue_size=10)
        self.pub_raw_fix = P(self._n("global_position/raw/fix"), NavSatFix, queue_size=10)
        self.pub_raw_vel = P(self._n("global_position/raw/gps_vel"), TwistStamped, queue_size=10)
        self.pub_raw_sats = P(self._n("global_position/raw/satellites"), UInt32, queue_size=10)
        self.pub_vfr = P(self._n("vfr_hud"), VFR_HUD, queue_size=10)
        self.pub_statustext = P(self._n("statustext/recv"), StatusText, queue_size=100)
        self.pub_time_ref = P(self._n("time_reference"), TimeReference, queue_size=10)
        self.pub_estimator = P(self._n("estimator_status"), EstimatorStatus, queue_size=10)
        self.pub_rc_in = P(self._n("rc/in"), RCIn, queue_size=10)
        self.pub_camera = P(self._n("camera/image_captured"), CameraImageCaptured, queue_size=100)
        self.pub_truth = P(self._private("ground_truth/odom"), Odometry, queue_size=50)
        self.cam_pubs = {}
        for spec in self.sim.config.cameras:
            base = f"{self.prefix}{spec.name}"
            self.cam_pubs[spec.name] = dict(
                image=P(f"{base}/rgb/image_raw", Image, queue_size=2),
                info=P(f"{base}/rgb/camera_info", CameraInfo, queue_size=2),
                points=P(f"{base}/depth/points", PointCloud2, queue_size=2),
                depth=P(f"{base}/depth/image_raw", Image, queue_size=2),
                depth_info=P(f"{base}/depth/camera_info", CameraInfo, queue_size=2),
            )
        self._send_static_tf()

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

    def _serve(self) -> None:
        def V(name: str, srv_type: type, handler: Callable) -> rospy.Service:  # every handler as _at_gate runs it
            return rospy.Service(name, srv_type, self._at_gate(handler))

        self._srvs = [
            V(self._n("cmd/arming"), CommandBool, self._srv_arming),
            V(self._n("cmd/command"), CommandLong, self._srv_command),
            V(self._n("cmd/takeoff"), CommandTOL, self._srv_takeoff),
            V(self._n("cmd/land"), CommandTOL, self._srv_land),
            V(self._n("set_mode"), SetMode, self._srv_set_mode),
            V(self._n("mission/push"), WaypointPush, self._srv_mission_push),
            V(self._n("mission/pull"), WaypointPull, self._srv_mission_pull),
            V(self._n("mission/clear"), WaypointClear, self._srv_mission_clear),
            V(self._n("mission/set_current"), WaypointSetCurrent, self._srv_mission_set_current),
            V(self._n("cmd/command_int"), CommandInt, self._srv_command_int),
            V(self._n("cmd/set_home"), CommandHome, self._srv_set_home),
            V(self._n("home_position/set"), CommandHome, self._srv_set_home),
            V(self._n("cmd/trigger_control"), CommandTriggerControl, self._srv_trigger_control),
            V(self._n("set_message_interval"), MessageInterval, self._srv_message_interval),
            V(self._n("set_stream_rate"), StreamRate, self._srv_stream_rate),
        ]
        if not self.is_primary:
            return
        self._srvs += [
            V("/gazebo/set_model_state", SetModelState, self._srv_set_model_state),
            V("/gazebo/get_model_state", GetModelState, self._srv_get_model_state),
            V("/gazebo/pause_physics", Empty, self._srv_pause),
            V("/gazebo/unpause_physics", Empty, self._srv_unpause),
            V("/gazebo/reset_world", Empty, self._srv_reset_world),
            V("/gazebo/reset_simulation", Empty, self._srv_reset_world),
        ]

    def _optical_frame(self, spec: CameraSpec) -> str:
        return f"{self.frame_prefix}{spec.name}_optical_frame"

    def _send_static_tf(self) -> None:
        """base_link -> each camera's body frame <camera>_link (REP-103, at the mount, pitched down) -> its optical
        frame; with several vehicles also world -> this vehicle's map."""
        transforms = []
        for spec in self.sim.config.cameras:
            link = f"{self.frame_prefix}{spec.name}_link"
            transforms.append(rm.transform(self.base_frame, link, spec.mount_xyz,
                                           frames.camera_link_quat(spec.mount_pitch_down_deg)))
            transforms.append(rm.transform(link, self._optical_frame(spec), (0.0, 0.0, 0.0),
                                           frames.OPTICAL_IN_CAMERA_LINK))
        if self.vehicles > 1:  # the FCU's local frame has its origin on the ground below the vehicle's spawn point
            transforms.append(rm.transform(self.world_frame, self.map_frame, self.sim.origin, frames.IDENTITY_QUAT))
        self._static_tfs.extend(transforms)
        self.tf_static.sendTransform(list(self._static_tfs))

    # --- setpoints ---------------------------------------------------------------------------------------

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

    # --- services: mavros ---------------------------------------------------------------------------------

    def _log_result(self, what: str, ok: bool, reason: str) -> None:
        """A command's outcome, rate-limited per kind of request (its first word) and outcome."""
        kind = what.split(" ", 1)[0]
        if ok:
            self._info.log(f"{kind} ok", f"uav_sim_bridge: {what}: {reason or 'ok'}")
        else:
            self._warn.log(f"{kind} refused", f"uav_sim_bridge: {what} refused: {reason}")

    def _srv_arming(self, req) -> CommandBoolResponse:
        with self.lock:
            ok, reason = (self.sim.fc.arm(self.sim.time) if req.value else self.sim.fc.disarm(self.sim.time))
            self._publish_state(self.sim.time)
        self._log_result("arm" if req.value else "disarm", ok, reason)
        return CommandBoolResponse(success=ok, result=commands.result_of(ok, reason))

    def _srv_set_mode(self, req) -> SetModeResponse:
        """mavros's set_mode: mode_sent is True once the request is sent (any mode mavros can name for PX4),
        whatever the FCU then does; a client confirms the mode on mavros/state, as against real mavros."""
        mode = modes.mavros_mode_string(req.custom_mode) if req.custom_mode.strip() else ""
        if mode is None:
            self._warn.log("set_mode unknown", f"uav_sim_bridge: set_mode {req.custom_mode!r}: not a PX4 mode mavros "
                           "knows; nothing sent")
            return SetModeResponse(mode_sent=False)
        with self.lock:
            if not req.custom_mode.strip():
                ok, reason = False, f"base_mode {req.base_mode} without custom_mode is not supported"
            else:
                ok, reason = self.sim.fc.set_mode(mode or req.custom_mode, self.sim.time)
            self._publish_state(self.sim.time)  # PX4 announces a mode change with a HEARTBEAT at once
        self._log_result(f"set_mode {mode!r}", ok, reason)
        return SetModeResponse(mode_sent=True)

    def _takeoff_altitude(self, amsl: float) -> Optional[float]:
        """CommandTOL altitude is AMSL (as mavros/PX4); 0 or NaN means MIS_TAKEOFF_ALT."""
        return commands.takeoff_altitude(self.sim, amsl)

    def _srv_takeoff(self, req) -> CommandTOLResponse:
        with self.lock:
            ok, reason = self.sim.fc.takeoff(self.sim.time, self._takeoff_altitude(req.altitude))
            self._publish_state(self.sim.time)
        self._log_result("takeoff", ok, reason)
        return CommandTOLResponse(success=ok, result=commands.result_of(ok, reason))

    def _srv_land(self, req) -> CommandTOLResponse:
        with self.lock:
            ok, reason = self.sim.fc.land(self.sim.time)
            self._publish_state(self.sim.time)
        self._log_result("land", ok, reason)
        return CommandTOLResponse(success=ok, result=commands.result_of(ok, reason))

    def execute_command_long(self, command: int, params: Tuple[float, ...]) -> Tuple[int, str]:
        """MAV_CMD handling shared with the MAVLink endpoint (see uav_sim_bridge.fcu.commands): (MAV_RESULT, reason)."""
        return commands.execute_command_long(self.sim, command, params)

    def _srv_command(self, req) -> CommandLongResponse:
        params = (req.param1, req.param2, req.param3, req.param4, req.param5, req.param6, req.param7)
        with self.lock:
            result, reason = self.execute_command_long(int(req.command), params)
        self._log_result(f"command {req.command}", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandLongResponse(success=result == commands.MAV_RESULT_ACCEPTED, result=result)

    def _waypoint_list(self) -> WaypointList:
        """The mission in force as mavros shows it: each item as it was uploaded (frame, params, coordinates)."""
        fc = self.sim.fc
        wps = []
        for i, item in enumerate(fc.mission_items):
            frame, p1, p2, p3, p4, x, y, z = mission.item_to_wire(item)
            wps.append(Waypoint(frame=frame, command=int(item.command), is_current=(i == fc.mission_seq),
                                autocontinue=True, param1=p1, param2=p2, param3=p3, param4=p4, x_lat=x, y_long=y,
                                z_alt=z))
        return WaypointList(current_seq=max(fc.mission_seq, 0), waypoints=wps)

    def _srv_mission_push(self, req) -> WaypointPushResponse:
        """mavros mission/push: the items converted off the lock (a long list must not stop the loop), then
        uploaded at once; more than PX4's mission storage holds is refused before any work (MAV_MISSION_NO_SPACE)."""
        total = int(req.start_index) + len(req.waypoints)
        if total > mission.MAX_MISSION_ITEMS:
            self._log_result(f"mission/push of {len(req.waypoints)} items", False,
                             f"{total} items, PX4's mission storage holds at most {mission.MAX_MISSION_ITEMS} "
                             f"(MAV_MISSION_RESULT {mission.MAV_MISSION_NO_SPACE})")
            return WaypointPushResponse(success=False, wp_transfered=0)
        with self.lock:
            fc = self.sim.fc
            kept: List = list(fc.mission_items[: req.start_index]) if req.start_index else []
            home = fc.home if fc.home is not None else (0.0, 0.0, 0.0)
            origin = self.sim.origin_geodetic
        try:
            items = kept + [self._push_item(i + req.start_index, wp, origin, home)
                            for i, wp in enumerate(req.waypoints)]
            with self.lock:
                ok, reason = self.sim.fc.upload_mission(items)
                if ok:
                    self.pub_waypoints.publish(self._waypoint_list())
        except MissionItemError as exc:
            ok, reason = False, f"{exc} (MAV_MISSION_RESULT {exc.result})"
        self._log_result(f"mission/push of {len(req.waypoints)} items", ok, reason)
        return WaypointPushResponse(success=ok, wp_transfered=len(req.waypoints) if ok else 0)

    @staticmethod
    def _push_item(index: int, wp, origin, home):
        """One mavros Waypoint as a mission item; MissionItemError naming its index."""
        wire = (int(wp.frame), wp.param1, wp.param2, wp.param3, wp.param4, wp.x_lat, wp.y_long, wp.z_alt)
        try:
            return mission.item_from_wire(wire, int(wp.command), origin, home)
        except MissionItemError as exc:
            raise MissionItemError(exc.result, f"item {index}: {exc}") from None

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

    def _srv_mission_set_current(self, req) -> WaypointSetCurrentResponse:
        with self.lock:
            ok, reason = self.sim.fc.set_mission_current(int(req.wp_seq), self.sim.time)
            wl = self._waypoint_list()
        self._log_result(f"mission/set_current {req.wp_seq}", ok, reason)
        if ok:
            self.pub_waypoints.publish(wl)
        return WaypointSetCurrentResponse(success=ok)

    def _srv_command_int(self, req) -> CommandIntResponse:
        with self.lock:
            params = commands.command_int_params(self.sim, int(req.frame), (req.param1, req.param2, req.param3,
                                                                          req.param4), req.x, req.y, req.z)
            result, reason = self.execute_command_long(int(req.command), params)
        self._log_result(f"command_int {req.command}", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandIntResponse(success=result == commands.MAV_RESULT_ACCEPTED)

    def _srv_set_home(self, req) -> CommandHomeResponse:
        params = (1.0 if req.current_gps else 0.0, 0.0, 0.0, req.yaw, req.latitude, req.longitude, req.altitude)
        with self.lock:
            result, reason = self.execute_command_long(commands.MAV_CMD_DO_SET_HOME, params)
        self._log_result("set home", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandHomeResponse(success=result == commands.MAV_RESULT_ACCEPTED, result=result)

    def _srv_trigger_control(self, req) -> CommandTriggerControlResponse:
        params = (1.0 if req.trigger_enable else 0.0, 1.0 if req.sequence_reset else 0.0,
                  1.0 if req.trigger_pause else 0.0)
        with self.lock:
            result, reason = self.execute_command_long(commands.DO_TRIGGER_CONTROL, params)
        self._log_result("trigger control", result == commands.MAV_RESULT_ACCEPTED, reason)
        return CommandTriggerControlResponse(success=result == commands.MAV_RESULT_ACCEPTED, result=result)

    def _srv_message_interval(self, req) -> MessageIntervalResponse:
        # The ROS topics' rates are the node's (~telemetry_rate); MAVLink links honour SET_MESSAGE_INTERVAL.
        self._info.log("set_message_interval", f"uav_sim_bridge: set_message_interval id={req.message_id} "
                       f"rate={req.message_rate} accepted; ROS topic rates are fixed by ~telemetry_rate")
        return MessageIntervalResponse(success=True)

    def _srv_stream_rate(self, req) -> StreamRateResponse:
        # Telemetry rates are fixed by ~telemetry_rate; accept the request as PX4 does for unknown streams.
        self._info.log("set_stream_rate", f"uav_sim_bridge: set_stream_rate id={req.stream_id} "
                       f"rate={req.message_rate} on={req.on_off}")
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
                self._warn.log("set_model_state refused", f"uav_sim_bridge: set_model_state refused: {msg}")
                return SetModelStateResponse(success=False, status_message=msg)
        return SetModelStateResponse(success=True, status_message=f"moved {s.model_name}")

    def _srv_get_model_state(self, req) -> GetModelStateResponse:
        with self.lock:
            try:
                m = self.sim.get_model(req.model_name)
            except KeyError as exc:
                return GetModelStateResponse(success=False, status_message=str(exc).strip("'\""))
            stamp = self.sim.time
        return GetModelStateResponse(header=sm.header(stamp, self.world_frame),
                                     pose=rm.pose(m.position, m.orientation),
                                     twist=rm.twist(m.linear, m.angular), success=True, status_message="ok")

    def _srv_pause(self, req) -> EmptyResponse:
        with self.lock:
            self.paused = True
        self._info.log("pause", f"uav_sim_bridge: physics paused at t={self.sim.time:.3f}")
        return EmptyResponse()

    def _srv_unpause(self, req) -> EmptyResponse:
        with self.lock:
            self.paused = False
            self._pacing_reset = True
        self._info.log("unpause", f"uav_sim_bridge: physics unpaused at t={self.sim.time:.3f}")
        return EmptyResponse()

    def _srv_reset_world(self, req) -> EmptyResponse:
        with self.lock:
            positions = self.sim.reset_world()
        self._info.log("reset_world", "uav_sim_bridge: world reset; targets at " +
                       ", ".join(f"({x:.1f}, {y:.1f})" for x, y in positions))
        return EmptyResponse()

    # --- publishing ---------------------------------------------------------------------------------------

    def _publish_clock(self, t: float) -> None:
        stamp = rospy.Time.from_sec(t)
        self.own_clock.set(stamp)
        self.pub_clock.publish(Clock(clock=stamp))

    def _publish_state(self, t: float, force: bool = False) -> None:
        fc = self.sim.fc
        base, _, status = fc.heartbeat(t)  # mavros derives guided / manual_input / system_status from it
        key = (fc.armed, fc.mode, base, status)
        if not force and key == self._last_state_key:
            return
        self._last_state_key = key
        self.pub_state.publish(State(header=sm.header(t, ""), connected=True, armed=fc.armed,
                                     guided=bool(base & modes.MAV_MODE_FLAG_GUIDED_ENABLED),
                                     manual_input=bool(base & modes.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED),
                                     mode=fc.mode, system_status=status))

    def _publish_telemetry(self, t: float) -> None:
        if self.pub_truth.get_num_connections():
            true = self.sim.true_state()
            self.pub_truth.publish(rm.odometry(t, true.position, true.orientation,
                                               frames.rotate_inverse(true.orientation, true.velocity),
                                               true.angular_velocity, frame_id=self.world_frame,
                                               child_frame_id=self.base_frame))
        est = self.sim.estimated_state()
        true_z = self.sim.true_state().position[2]
        pos, vel, q, w_body = est.position, est.velocity, est.orientation, est.angular_velocity
        home = self.sim.fc.home
        if self.pub_pose.get_num_connections():
            self.pub_pose.publish(PoseStamped(header=sm.header(t, self.map_frame), pose=rm.pose(pos, q)))
        if self.pub_vel.get_num_connections():
            twist = rm.twist(vel, frames.rotate(q, w_body))
            self.pub_vel.publish(TwistStamped(header=sm.header(t, self.map_frame), twist=twist))
        v_body = frames.rotate_inverse(q, vel)
        if self.pub_vel_body.get_num_connections():
            self.pub_vel_body.publish(TwistStamped(header=sm.header(t, self.base_frame),
                                                   twist=rm.twist(v_body, w_body)))
        sigma = self.sim.config.gps_noise_sigma
        if self.pub_odom.get_num_connections():
            self.pub_odom.publish(rm.odometry(t, pos, q, v_body, w_body, sigma, self.map_frame, self.base_frame))
        if self.pub_imu.get_num_connections():
            a = self.sim.linear_acceleration
            specific_force = frames.rotate_inverse(q, (a[0], a[1], a[2] + 9.81))
            self.pub_imu.publish(rm.imu(t, self.base_frame, q, w_body, specific_force))
        if self.pub_rel_alt.get_num_connections():
            self.pub_rel_alt.publish(Float64(data=pos[2] - home[2]))
        self._publish_gps_extras(t, pos, vel, q)
        if self.pub_global.get_num_connections():
            lat, lon, alt = self.sim.geodetic(pos)
            self.pub_global.publish(NavSatFix(header=sm.header(t, self.base_frame),
                                              status=NavSatStatus(status=NavSatStatus.STATUS_FIX,
                                                                  service=NavSatStatus.SERVICE_GPS),
                                              latitude=lat, longitude=lon, altitude=alt,
                                              position_covariance_type=NavSatFix.COVARIANCE_TYPE_UNKNOWN))
        if self.pub_global_local.get_num_connections():
            above_home = (pos[0] - home[0], pos[1] - home[1], pos[2] - home[2])
            self.pub_global_local.publish(rm.odometry(t, above_home, q, vel, frames.rotate(q, w_body), sigma,
                                                      self.map_frame, self.base_frame))
        if self.pub_alt.get_num_connections():
            terrain = self.sim.terrain_height_local(pos[0], pos[1])
            true_z -= self.sim.origin[2]
            amsl = self.sim.origin_geodetic[2] + pos[2]
            self.pub_alt.publish(Altitude(header=sm.header(t, self.map_frame), monotonic=pos[2], amsl=amsl,
                                          local=pos[2], relative=pos[2] - home[2],
                                          terrain=self.sim.origin_geodetic[2] + terrain,
                                          bottom_clearance=true_z - terrain))
        if self.tf.pub_tf.get_num_connections():
            self.tf.sendTransform(rm.transform(self.map_frame, self.base_frame, pos, q, t))
        landed = int(self.sim.fc.landed_state)
        if landed != self._last_landed or t >= self._next_state:
            # on every change, and at 5 Hz otherwise (as mavros republishes EXTENDED_SYS_STATE)
            self._last_landed = landed
            self._next_state = t + 0.2
            self.pub_ext.publish(ExtendedState(header=sm.header(t, ""), vtol_state=ExtendedState.VTOL_STATE_MC,
                                               landed_state=landed))

    def _publish_home(self, t: float, force: bool = False) -> None:
        """home_position/home (latched) once home is set, on every change and at 1 Hz."""
        home = self.sim.fc.home
        if home is None or (not force and home == self._home_seen):
            return
        self._home_seen = home
        lat, lon, alt = self.sim.geodetic(home)
        hp = HomePosition(header=sm.header(t, self.map_frame), position=rm.point(home),
                          orientation=rm.quaternion(frames.IDENTITY_QUAT))
        hp.geo.latitude, hp.geo.longitude, hp.geo.altitude = lat, lon, alt
        self.pub_home.publish(hp)

    def _publish_gps_extras(self, t: float, pos, vel, q) -> None:
        """compass_hdg, raw GPS fix and velocity, vfr_hud (10 Hz), as mavros derives them from PX4's streams."""
        heading = math.degrees(frames.yaw_enu_to_ned(frames.yaw_of(q))) % 360.0
        if self.pub_compass.get_num_connections():
            self.pub_compass.publish(Float64(data=heading))
        if self.pub_raw_fix.get_num_connections():
            lat, lon, alt = self.sim.geodetic(pos)
            h_acc = max(0.3, 2.0 * self.sim.config.gps_noise_sigma)
            fix = NavSatFix(header=sm.header(t, self.base_frame), latitude=lat, longitude=lon, altitude=alt,
                            status=NavSatStatus(status=NavSatStatus.STATUS_FIX, service=NavSatStatus.SERVICE_GPS),
                            position_covariance_type=NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN)
            fix.position_covariance = [h_acc ** 2, 0.0, 0.0, 0.0, h_acc ** 2, 0.0, 0.0, 0.0, 0.25]
            self.pub_raw_fix.publish(fix)
        if self.pub_raw_vel.get_num_connections():
            self.pub_raw_vel.publish(TwistStamped(header=sm.header(t, self.base_frame),
                                                  twist=rm.twist(vel, (0.0, 0.0, 0.0))))
        if t + 1e-9 >= self._next_vfr:
            self._next_vfr = t + 0.1
            if self.pub_vfr.get_num_connections():
                ground_speed = math.hypot(vel[0], vel[1])
                thrust = self.sim.fc.thrust_setpoint / self.sim.vehicle.max_total_thrust
                self.pub_vfr.publish(VFR_HUD(header=sm.header(t, self.base_frame), airspeed=ground_speed,
                                             groundspeed=ground_speed, heading=int(round(heading)) % 360,
                                             throttle=min(max(thrust, 0.0), 1.0),
                                             altitude=self.sim.origin_geodetic[2] + pos[2], climb=vel[2]))

    def _publish_slow(self, t: float) -> None:
        """1 Hz (sim) topics: state heartbeat, home, battery, estimator status, time reference, empty rc/in."""
        self._publish_state(t, force=True)
        self._publish_home(t, force=True)
        self.pub_estimator.publish(EstimatorStatus(
            header=sm.header(t, self.map_frame), attitude_status_flag=True, velocity_horiz_status_flag=True,
            velocity_vert_status_flag=True, pos_horiz_rel_status_flag=True, pos_horiz_abs_status_flag=True,
            pos_vert_abs_status_flag=True, pos_vert_agl_status_flag=True, const_pos_mode_status_flag=False,
            pred_pos_horiz_rel_status_flag=True, pred_pos_horiz_abs_status_flag=True, gps_glitch_status_flag=False,
            accel_error_status_flag=False))
        self.pub_time_ref.publish(TimeReference(header=sm.header(t, ""), time_ref=rospy.Time.from_sec(t),
                                                source="fcu"))
        self.pub_rc_in.publish(RCIn(header=sm.header(t, ""), rssi=0, channels=[]))  # no RC, as PX4 SITL
        self.pub_raw_sats.publish(UInt32(data=12))
        if self.sim.fc.armed:
            self._battery = max(0.0, self._battery - 1.0 / 1800.0)  # ~30 min endurance at hover
        self.pub_battery.publish(BatteryState(header=sm.header(t, self.base_frame),
                                              voltage=10.5 + 2.1 * self._battery,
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

    def _submit_frame(self, spec: CameraSpec, t: float) -> None:
        """Ask the render worker for the frame of sim time t from the true pose now."""
        with self.lock:
            s = self.sim.true_state()
        try:
            self.worker.submit(spec, t, s.position, s.orientation)
        except RenderWorkerFailed as exc:
            self._render_in_process(exc)

    def _collect_frames(self) -> None:
        """Publish the frames the render worker has ready."""
        # frames come back a few ms later; at most two in flight so rendering keeps pace with physics
        try:
            frames = self.worker.collect(block=self.worker.in_flight > 2, timeout=RENDER_WAIT_S)
        except RenderWorkerFailed as exc:
            self._render_in_process(exc)
            return
        for name, stamp, frame in frames:
            self._publish_frame(self._specs[name], stamp, frame)

    def _render_in_process(self, exc: RenderWorkerFailed) -> None:
        """The render worker failed past its restarts: render the frames it lost, and every later one, here."""
        rospy.logwarn(f"uav_sim_bridge: render worker: {exc}; rendering in this process from now on "
                      f"({len(exc.unrendered)} lost frames rendered here)")
        self._render_counts = dict(self.worker.counters(), in_process=1)
        self.worker = None
        with self.lock:
            self.sim.stop_render_worker()
        for name, stamp, position, orientation in exc.unrendered:
            with self.lock:
                frame = self.sim.render_camera(self._specs[name], position, orientation)
            self._publish_frame(self._specs[name], stamp, frame)

    def _publish_frame(self, spec: CameraSpec, t: float, frame) -> None:
        for pub, msg in self._frame_messages(spec, t, frame):
            pub.publish(msg)

    def _frame_messages(self, spec: CameraSpec, t: float, frame) -> List[Tuple[rospy.Publisher, object]]:
        """The messages of one camera frame, for the topics someone listens to: (publisher, message)."""
        pubs = self.cam_pubs[spec.name]
        optical = self._optical_frame(spec)
        out: List[Tuple[rospy.Publisher, object]] = []
        if pubs["image"].get_num_connections():
            out.append((pubs["image"], sm.bgr_image(frame.bgr, t, optical)))
        info_pubs = [pubs[key] for key in ("info", "depth_info") if pubs[key].get_num_connections()]
        if info_pubs:
            info = rm.camera_info(spec, t, optical)  # depth is rendered through the rgb image's pinhole: one message
            out.extend((pub, info) for pub in info_pubs)
        if pubs["points"].get_num_connections():
            out.append((pubs["points"], sm.organised_cloud(organised_point_cloud(frame.depth_m, spec), t, optical)))
        if pubs["depth"].get_num_connections():
            out.append((pubs["depth"], sm.depth_image(frame.depth_m, t, optical)))
        return out

    def _drain_events(self) -> None:
        """FCU events -> the log and statustext/recv (refusals and failsafes as warnings); triggered images ->
        camera/image_captured."""
        events = self.sim.fc.events
        header = sm.header(self.sim.time, "")
        while events:
            text = events.popleft()
            self._info.log("fcu", f"uav_sim_bridge: FCU: {text}")
            warn = any(word in text for word in ("refused", "failsafe", "rejected", "lost"))
            self.pub_statustext.publish(StatusText(header=header, text=text[:200],
                                                   severity=StatusText.WARNING if warn else StatusText.INFO))
        self._text_cursor, texts = self.sim.fc.texts_since(self._text_cursor)
        for severity, text in texts:  # PX4's own STATUSTEXTs, as mavros passes them on
            self.pub_statustext.publish(StatusText(header=header, text=text, severity=severity))
        images = self.sim.fc.camera_images
        while images:
            image = images.popleft()
            lat, lon, alt = self.sim.geodetic(image.position)
            home = self.sim.fc.home or (0.0, 0.0, 0.0)
            msg = CameraImageCaptured(header=sm.header(image.t, self.map_frame),
                                      orientation=rm.quaternion(image.orientation),
                                      relative_alt=image.position[2] - home[2], image_index=image.index,
                                      capture_result=1, file_url="")
            msg.geo.latitude, msg.geo.longitude, msg.geo.altitude = lat, lon, alt
            self.pub_camera.publish(msg)

    def _gated_due(self, t: float) -> List[CameraSpec]:
        """The gated cameras with a frame due at ``t`` (s sim), in the configuration's order."""
        return [spec for spec in self.sim.config.cameras
                if spec.name in self.lockstep_cameras and t + 1e-9 >= self._frame_due[spec.name]]

    def _pipeline_gate(self, t: float, due: List[CameraSpec]) -> None:
        """Pipelined lockstep at a gated instant: render its frames (and build their messages) while the controller
        still works on the last one, then take that answer (the gate), before anything of this instant goes out.
        A gate that ran service requests may have moved a model: its frames are rendered again."""
        self._render_ahead(t, due)
        if self._answer_due():
            self._render_ahead(t, due, again=True)

    def _render_ahead(self, t: float, specs: List[CameraSpec], again: bool = False) -> None:
        """Render the frames of ``specs`` at ``t`` now, to send after the gate; ``again``: draw them anew with the
        noise of the frames they replace, so a run renders the same whichever gate a read-only request reached."""
        for spec in specs:
            if not self._camera_wanted(spec):
                continue
            with self.lock:
                number = self._prerendered[spec.name][1] if again and spec.name in self._prerendered else None
                frame = self.sim.render_camera(spec, number=number)
                number = self.sim.world.frames_rendered if number is None else number
            self._prerendered[spec.name] = (self._frame_messages(spec, t, frame), number)

    def _answer_due(self) -> bool:
        """Pipelined: wait for, and apply, the answer to the last gated frame sent, if one is still due; whether
        service requests ran at that gate."""
        if self._unanswered is None:
            return False
        frame_time, self._unanswered = self._unanswered, None
        ran = self._calls.ran
        self._lockstep_gate(frame_time)
        return self._calls.ran != ran

    def _publish_gated(self, spec: CameraSpec, t: float) -> None:
        """Pipelined: send a gated frame rendered before the gate (an earlier frame of the same instant answered
        first, so one frame at a time waits for its answer)."""
        if self._answer_due():
            self._render_ahead(t, [spec], again=True)
        with self.lock:
            self._lockstep.frame_published()
        messages, _ = self._prerendered.pop(spec.name, ([], 0))
        for pub, msg in messages:
            pub.publish(msg)
        self._unanswered = t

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
            with self.lock:
                self._publish_telemetry(t)
                self._publish_state(t)
                self._publish_home(t)  # a tuple comparison unless home moved (arming, DO_SET_HOME)
                self._reached_cursor, reached = self.sim.fc.reached_since(self._reached_cursor)
                for seq in reached:
                    self.pub_reached.publish(WaypointReached(header=sm.header(t, ""), wp_seq=seq))
                seq = (self.sim.fc.mission_seq, self.sim.fc.mission_version)
                if seq != self._last_mission_seq:
                    self._last_mission_seq = seq
                    self.pub_waypoints.publish(self._waypoint_list())
            while self._next_telemetry <= t + 1e-9:
                self._next_telemetry += self.telemetry_period
        if t + 1e-9 >= self._next_slow:
            with self.lock:
                self._publish_slow(t)
                if self.is_primary:
                    self._publish_models(t)
            if self.lockstep:
                self._report_lockstep_wall()
            if self._bad_setpoints != self._bad_setpoints_reported:  # a master call only when it changed
                self._bad_setpoints_reported = self._bad_setpoints
                rospy.set_param(self._private("setpoints_dropped"), self._bad_setpoints_reported)
            faults = self._fault_counts()
            if faults != self._faults_reported:
                self._faults_reported = faults
                rospy.set_param(self._private("faults"), faults)
            self._next_slow += 1.0
        if self.cameras_on:
            for spec in self.sim.config.cameras:
                if t + 1e-9 >= self._frame_due[spec.name]:
                    while self._frame_due[spec.name] <= t + 1e-9:  # pipelined, an ungated camera may lag a period
                        self._frame_due[spec.name] += 1.0 / spec.rate_hz
                    gated = self.lockstep and spec.name in self.lockstep_cameras
                    if gated and self.pipeline:
                        self._publish_gated(spec, t)
                        continue
                    if gated:
                        with self.lock:
                            self._lockstep.frame_published()  # before publishing: an answer cannot precede it
                    if self._camera_wanted(spec):
                        if self.worker is not None:
                            self._submit_frame(spec, t)
                        else:
                            self._publish_camera(spec, t)
                    if gated:
                        self._lockstep_gate(t)
            if self.worker is not None and self.worker.in_flight:
                self._collect_frames()

    # --- main loop ----------------------------------------------------------------------------------------

    def spin(self) -> None:
        """Step the simulation (every vehicle of the world) until shutdown, pacing to ~rtf; on the primary.

        A fault after the step (publishing, cameras, MAVLink streams) is logged, counted in ~faults and survived;
        one in the physics step, or LoopFaults.limit in a row, ends the node with a fatal error (see _fatal)."""
        unlimited = pacing.unlimited(self.rtf)
        wall0 = sim0 = 0.0
        rtf_wall, rtf_sim = time.monotonic(), self.sim.time
        for node in self.nodes:
            node._publish_state(0.0, force=True)
            node.pub_waypoints.publish(node._waypoint_list())  # mavros publishes the pulled mission, empty or not
            node._publish_home(0.0)
            node._after_step(0.0)
        while not rospy.is_shutdown():
            if self.paused:
                time.sleep(0.005)
                self._pacing_reset = True
                with self._gate:  # pipelined: a paused loop reaches no gate, so unpause and the rest run here
                    for node in self.nodes:
                        node._calls.run()
                continue
            with self.lock:
                try:
                    self.sim.step()
                except Exception as exc:  # the physics state cannot be trusted after this: end, saying why
                    self._fatal(f"the physics step at t={self.sim.time:.3f} s failed: {type(exc).__name__}: {exc}")
                    return
                t = self.sim.time
                for node in self.nodes:
                    if not node.pipeline:  # pipelined, _after_step drains them at the gated frames
                        if not self._guarded(node, t, node._drain_events):
                            return
            for node in self.nodes:
                if not self._guarded(node, t, lambda: node._after_step(t)):
                    return
            self._faults.end_step()
            now = time.monotonic()
            slept = False
            if self._pacing_reset:
                wall0, sim0 = now, t
                self._pacing_reset = False
            elif not unlimited:
                ahead = (t - sim0) / self.rtf - (now - wall0)
                if ahead > 0.002:
                    time.sleep(ahead)
                    slept = True
            if not slept:  # a loop that never sleeps would keep its lock from the setpoint and service threads
                self.lock.yield_to_waiters()
            if now - rtf_wall >= 1.0:
                self._achieved_rtf = (t - rtf_sim) / (now - rtf_wall)
                self.pub_rtf.publish(Float64(data=self._achieved_rtf))
                rtf_wall, rtf_sim = now, t

    def _fault_counts(self) -> Dict[str, object]:
        """~faults: what was survived so far (module docstring)."""
        faults: Dict[str, object] = {"loop": self.primary._faults.total,
                                     "log_lines_suppressed": self._info.suppressed_total + self._warn.suppressed_total}
        if self.mavlink is not None:
            faults["mavlink_handler_errors"] = self.mavlink.handler_errors
        render = self.worker.counters() if self.worker is not None else self._render_counts
        if render is not None:
            faults["render_worker"] = render
        return faults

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


def instance_port(port: int, instance: int) -> int:
    """A PX4 SITL port of instance 0 moved to instance ``instance`` (its -i adds it); 0 (any) and < 0 (none) stay."""
    return port + instance if port > 0 else port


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
