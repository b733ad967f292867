"""The simulator node's ROS parameters, read and checked once: :class:`NodeConfig` (no ROS needed to build one).

``NodeConfig.from_params(rospy.get_param, index)`` reads every private parameter the node takes, with the defaults
below, and refuses a bad value with ValueError naming it (the node then ends with a fatal "bad configuration",
exit status 2). A test builds one from a dict: ``NodeConfig.from_params(params_getter({...}))``.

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
    ~renderer (str, fast)        what draws the camera frames: fast (uav_sim_bridge.fast_render, compiled, the same
                                 pictures as pybullet's TinyRenderer bit for bit, ~4x faster) | pybullet; fast
                                 falls back to pybullet (logged once) when its library does not load or the scene
                                 holds what it cannot draw
    ~renderer_used (str, set by the node) what draws them: "fast", "pybullet" or "pybullet (fast unavailable: ...)"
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
    ~lockstep_timeout, ~telemetry_rate, ~clock_rate must be finite and > 0, ~rtf >= 0, ~renderer one of the two:
                                 a bad value is a fatal "bad configuration" (exit status 2)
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
    ~x, ~y, ~z, ~R, ~P, ~Y (float, 0) spawn pose (m, m, m above the ground, rad), as PX4's launch arguments
    ~instance (int, 0)           PX4 SITL instance number (its -i): the MAVLink local ports and the offboard
                                 link's remote port are offset by it, and MAV_SYS_ID is instance + 1
    ~inert_launch_args (str, "") PX4 launch arguments the launch file accepted without effect (logged once)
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
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, FrozenSet, Mapping, Optional, Tuple

from uav_sim_bridge import pacing
from uav_sim_bridge.mavlink import MavlinkConfig
from uav_sim_bridge.sim_core import SimConfig
from uav_sim_bridge.world.config import RENDERERS

GetParam = Callable[[str, object], object]  # rospy.get_param's shape: (name, default) -> value


def instance_port(port: int, instance: int) -> int:
    """A PX4 SITL port of instance 0 moved to instance ``instance`` (its -i adds it); 0 (any) and < 0 (none) stay."""
    return port + instance if port > 0 else port


def params_getter(params: Mapping[str, object]) -> GetParam:
    """A ``get_param`` over a dict of private parameters named without the ``~`` (for tests and tools)."""
    return lambda name, default: params.get(name.lstrip("~"), default)


@dataclass(frozen=True)
class NodeConfig:
    """One vehicle's settings from the node's private ROS params (module docstring); ``index``: which vehicle."""

    index: int = 0
    vehicles: int = 1
    prefix: str = ""  # this vehicle's namespace with a trailing /: "", "uav1/", "<ns>/uav1/"
    frame_prefix: str = ""  # prefix of the frame names, with a trailing /
    instance: int = 0  # PX4 SITL instance: ~instance + index
    mavros_ns: str = "mavros"
    rtf: float = 1.0
    lockstep: bool = False
    lockstep_timeout: float = 0.5  # s wall
    lockstep_cameras: FrozenSet[str] = frozenset({"depth_camera_frontal"})
    pipeline: bool = False
    telemetry_rate: float = 50.0  # Hz sim
    clock_rate: float = 100.0  # Hz sim
    cameras_on: bool = True
    render_process: bool = True
    renderer: str = "fast"  # World.use_renderer's name: fast | pybullet
    start_paused: bool = False
    inert_launch_args: str = ""
    sim: SimConfig = field(default_factory=SimConfig)  # the world and vehicle (spawn, model name, FCU params)
    mavlink: Optional[Dict[str, object]] = None  # MavlinkConfig.px4_sitl's arguments but system_id; None: no MAVLink

    @classmethod
    def from_params(cls, get_param: GetParam, index: int = 0) -> "NodeConfig":
        """Read and check every parameter (ValueError naming a bad one), for vehicle ``index``.

        :param get_param: ``rospy.get_param`` or :func:`params_getter` of a dict
        :param index: the vehicle's number in the world (0: the primary)
        """
        gp = get_param
        vehicles = int(gp("~vehicles", 1))
        if vehicles < 1:
            raise ValueError(f"~vehicles must be >= 1, got {vehicles}")
        ns = str(gp("~ns", "")).strip("/")
        vehicle_ns = "/".join(part for part in (ns, "" if vehicles == 1 else f"uav{index}") if part)
        prefix = f"{vehicle_ns}/" if vehicle_ns else ""  # PX4's multi-vehicle namespaces: uav0, uav1, ...
        tf_prefix = str(gp("~tf_prefix", "")).strip("/") if vehicles == 1 else prefix.strip("/")
        instance = int(gp("~instance", 0)) + index
        if instance < 0:
            raise ValueError(f"~instance must be >= 0, got {instance}")
        model_name = str(gp("~model_name", "iris")).strip()
        if not model_name:
            raise ValueError("~model_name must not be empty")
        spawn = [float(gp(f"~{k}", 0.0)) for k in ("x", "y", "z", "R", "P", "Y")]
        spawn[1] += float(gp("~spacing", 3.0)) * index
        return cls(
            index=index, vehicles=vehicles, prefix=prefix, frame_prefix=f"{tf_prefix}/" if tf_prefix else "",
            instance=instance, mavros_ns=str(gp("~mavros_ns", "mavros")).strip("/"),
            rtf=pacing.check_rtf(gp("~rtf", 1.0)), lockstep=bool(gp("~lockstep", False)),
            lockstep_timeout=pacing.positive_finite("~lockstep_timeout", gp("~lockstep_timeout", 0.5)),
            lockstep_cameras=frozenset(c.strip() for c in str(gp("~lockstep_cameras", "depth_camera_frontal"))
                                       .split(",") if c.strip()),
            pipeline=bool(gp("~lockstep_pipeline", False)),
            telemetry_rate=pacing.positive_finite("~telemetry_rate", gp("~telemetry_rate", 50.0)),
            clock_rate=pacing.positive_finite("~clock_rate", gp("~clock_rate", 100.0)),
            cameras_on=bool(gp("~cameras", True)), render_process=bool(gp("~render_process", True)),
            renderer=_renderer(gp),
            start_paused=bool(gp("~start_paused", False)),
            inert_launch_args=str(gp("~inert_launch_args", "")).strip(),
            sim=_sim_config(gp, instance, tuple(spawn), model_name if vehicles == 1 else f"{model_name}_{index}"),
            mavlink=_mavlink_args(gp, instance) if bool(gp("~mavlink", True)) else None)

    def mavlink_config(self, system_id: int) -> MavlinkConfig:
        """PX4 SITL's UDP links of this instance, for the FCU of MAV_SYS_ID ``system_id``."""
        assert self.mavlink is not None, "~mavlink is false"
        return MavlinkConfig.px4_sitl(**self.mavlink, system_id=system_id)


def _sim_config(gp: GetParam, instance: int, spawn: Tuple[float, ...], model_name: str) -> SimConfig:
    """The world and vehicle part of the parameters."""
    return SimConfig(
        seed=int(gp("~seed", 0)),
        scenario=str(gp("~scenario", "vineyard_row")),
        gui=bool(gp("~gui", False)),
        shadows=bool(gp("~shadows", True)),
        appearance=str(gp("~appearance", "default")),
        home_geodetic=(float(gp("~home_lat", 47.397742)), float(gp("~home_lon", 8.545594)),
                       float(gp("~home_alt", 488.0))),
        # PX4's rcS sets MAV_SYS_ID to instance + 1 (instance 0 keeps the default, 1)
        fc_params={**({"MAV_SYS_ID": instance + 1} if instance else {}), **dict(gp("~fcu_params", {}) or {})},
        gps_noise_sigma=float(gp("~gps_noise_sigma", 0.0)),
        spawn=spawn,  # type: ignore[arg-type]
        model_name=model_name,
        instance=instance,
    )


def _renderer(gp: GetParam) -> str:
    """~renderer, checked: one of the world's RENDERERS."""
    name = str(gp("~renderer", "fast")).strip()
    if name not in RENDERERS:
        raise ValueError(f"~renderer must be one of {', '.join(RENDERERS)}, got {name!r}")
    return name


def _mavlink_args(gp: GetParam, instance: int) -> Dict[str, object]:
    """MavlinkConfig.px4_sitl's arguments (but system_id, the FCU's) for PX4 SITL instance ``instance``."""
    return dict(bind=str(gp("~mavlink_bind", "127.0.0.1")),
                gcs_port=instance_port(int(gp("~mavlink_port", 18570)), instance),
                gcs_remote_port=int(gp("~mavlink_remote_port", 14550)),
                offboard_port=instance_port(int(gp("~mavlink_offboard_port", 14580)), instance),
                offboard_remote_port=instance_port(int(gp("~mavlink_offboard_remote_port", 14540)), instance),
                remote_host=str(gp("~mavlink_remote_host", "127.0.0.1")))
