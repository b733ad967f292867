"""Node ``actuate_RL_choice`` (scripts/actuate_RL_choice.py): the control node of thesis 5.1.3 / figure 4.1.

Each frontal frame (image + depth image + camera_info, same stamp) runs the chain of figure 4.1 at the camera rate
(10 Hz = actuatecomm_rate): U-Net mask -> contours -> pixel_coord -> cloud points (the organised cloud rebuilt from
the depth image and the pinhole, bit for bit the simulator's PointCloud2: uav_common.pinhole) -> local frame with the
pose of the frame's stamp -> buffer_matrix -> targ_LOC, then one step of the episode
(:mod:`drone_ml_main.control.episode`: phases, actions, guidance, done reasons) and one setpoint stamped with the
frame's time. Each downward depth image (3 Hz; its depths are the cloud's z) updates h_avg and the z PID and answers
with a setpoint too. Answering every frame with its own stamp is what the
simulator's lockstep waits for, so a mission is reproducible on an idle or a loaded machine. The vehicle is read and
commanded through the thesis's Commander (its DroneState pose, with the thesis 6.2.1 noise of PositionNoise), the
simulator's services (cubes, true position, unpause) through SimulatorServices.
This module is the ROS wiring; the logic is in drone_ml_main.control: action_gate (each frame held until the
policy answered the last status), frame_responder (each frame's setpoint, or a hold when its handling fails),
episode_world (the cubes, the truth and the legs log over ROS), camera_mount (the frontal mount from tf or table 2.1).

Every topic is relative, resolved in the node's namespace (drone_ml_main.names): the names below are the root
namespace's; in ``<group ns="uav1">`` they are /uav1/RL_choice, /uav1/mavros/state, ...
Subscribed: ``RL_choice`` (std_msgs/Int32, actions of table 5.1: 0-4 a targ_LOC row, 100 reset, 101 scan);
    depth_camera_frontal/rgb/image_raw + depth_camera_frontal/depth/image_raw + depth_camera_frontal/depth/camera_info
    (synchronised), depth_camera_downward/depth/image_raw; mavros (~mavros_ns) state, extended_state,
    local_position/pose and velocity_local.
Published: ``RL_episode_status`` (drone_ml_main/EpisodeStatus, latched, stamped with the frame's sim time): seq,
    action, result (reached | already_reached | unknown_target | episode_done | reset_done | scan_done), t (sim s),
    t_episode (s since the end of the scan), targets_reached, episode, target, uav_xy, uav_true_xy, target_xy (m),
    done_reason (a table 5.3 check or ""), true_targets (m, after a reset), state_cam, fallback_pose_wait,
    fallback_action_wait, fallback_callback_error, fallback_param_server (how often a bounded wait of this node ran
    out so far, failed frames, parameter reads the server did not answer), thesis_mode and switches (after a reset);
    ``BGRcam_state_env_topic`` (std_msgs/Float32MultiArray, state_cam flattened, 12 floats);
    ``prediction_img`` (mono8 U-Net mask) and ``contour_img`` (bgr8, thesis 4.1.3), when someone listens;
    ``~debug`` (drone_ml_main/ControlDebug per frontal frame, stamped with its sim time, frame ~map_frame: targ_LOC,
    pixel_coord, commands (m/s, rad/s), guidance mode, h_avg (m): what the figures of chapter 6 plot);
    mavros/setpoint_raw/local.
Services called: mavros set_mode and cmd/arming (OFFBOARD + arm after a reset), /gazebo/set_model_state (the
    cubes), /gazebo/get_model_state (the true position of model ~model_name for the summary),
    /gazebo/unpause_physics (~unpause): Gazebo's are global.

ROS params: every thesis table value from config/Iris_param.yaml (mission/<name>, loaded by the launch file), and
private: ~mavros_ns (mavros), ~model_name (iris), ~map_frame (map), ~base_frame (base_link) (drone_ml_main.names),
~scenario (vineyard_row), ~seed (0: the layout of episode n is seed + n - 1 unless
mission/RL_scenario_seed names it, as an RL environment does), ~preinit_targets (false; true = targ_LOC pre-initialised
with the cube positions after a reset, thesis 6.3.1), ~model (U-Net weights: a file or a shipped name, small (default) |
thesis64: segmentation.unet.SHIPPED_MODELS), ~unet_runtime (onnxruntime | torch: segmentation.runtimes; default
MISSION_RUNTIME, onnxruntime), ~threads (1, torch threads), ~camera_mount (tf: the frontal camera's pose
in ~base_frame from /tf_static, frame ~camera_frame, depth_camera_frontal_optical_frame, waiting up to ~tf_timeout 10 s;
table_2_1: the thesis's (0.1, 0, 0) m, 55 deg down), ~scan_amplitude_deg (60, deg each side), ~pose_wait (1.0 s wall to
wait for the pose of a frame's stamp), ~legs_log ("": a JSONL file to append one travel leg per target reached, for make
fit-travel-model), ~cube_centres (true: correct the centroid's surface point to the cube centre; false: the
thesis's centroid point as is), ~merge_duplicates (true), ~row_max_gaps (5: buffer rows tolerate this many free or
stray slices, robust to the thesis 6.2.1 noise; 0 = the thesis's full line of similar values, see
memory/allocation.py), ~lost_after_frames (30), ~drop_reached_row (true), ~workspace_detections (true),
~reach_confirm_frames (3) (the switches of drone_ml_main.thesis_mode), ~action_wait (30.0 s wall; 0 = never: after
each status the next camera frame waits up to this long for the policy's action, so with the simulator's lockstep
an action always takes effect at the same sim time; a policy that does not answer costs this wait once per status),
~unpause (false; true: the simulator was started paused, and this node unpauses it
once it streams setpoints, so the run starts at the same sim time whatever the start-up order of the nodes),
~wait_for_subscribers ("": comma-separated node names, e.g. the mission's rosbag recorder, that must be connected to
~debug and RL_episode_status before the physics starts, so a recording holds the run from its first frame; up to
~subscriber_wait 60 s wall, then the node stops with the names that never came).
"""
from __future__ import annotations

import math
import threading
import time
from typing import Any, Dict, NamedTuple, Optional, Tuple

import numpy as np
import rospy
import torch
from mavros_msgs.msg import ExtendedState
from message_filters import Subscriber as FilterSubscriber
from message_filters import TimeSynchronizer
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float32MultiArray, Int32

from drone_ml_main import params, protocol, thesis_mode
from drone_ml_main.control.action_gate import ActionGate
from drone_ml_main.control.altitude_control import AltitudePID, h_avg_from_cloud
from drone_ml_main.control.camera_mount import FRONTAL_OPTICAL_FRAME, camera_mount
from drone_ml_main.control.commander import MODE_OFFBOARD, Commander
from drone_ml_main.control.episode import Episode, EpisodeConfig, FrameInput, SetpointCommand, SetpointKind
from drone_ml_main.control.episode_world import RosEpisodeWorld
from drone_ml_main.control.frame_responder import SETPOINT_WIRE, FrameResponder, VehicleSample, position_target
from drone_ml_main.control.guidance import GuidanceParams, TargetGuidance
from drone_ml_main.control.sim_services import GAZEBO_SET_MODEL_STATE, SimulatorServices
from drone_ml_main.memory.allocation import TargetAllocator
from drone_ml_main.memory.target_memory import TargetMemory
from drone_ml_main.msg import ControlDebug, EpisodeStatus
from drone_ml_main.names import VehicleNames
from drone_ml_main.perception.mask_analysis import contour_image, pixel_coord_from_mask
from drone_ml_main.perception.projection import (cube_centres_xy, pid_state_from_points, store_index,
                                                 targets_local_from_cloud)
from drone_ml_main.protocol_messages import control_debug, episode_status
from drone_ml_main.segmentation.runtimes import MISSION_RUNTIME
from drone_ml_main.segmentation.unet import INPUT_HEIGHT, INPUT_WIDTH, load_inference_model, predict_mask
from uav_common.pinhole import intrinsics_from_k, organised_points
from uav_common.sensor_messages import bgr_image, image_to_bgr, image_to_depth, mono8_image

# the node's logic lives in drone_ml_main.control; its names stay importable from here, where tests and tools
# have imported them from
__all__ = ["ActionGate", "ActuateRLChoice", "FRONTAL_OPTICAL_FRAME", "FrameResponder", "FrontalSeen",
           "RosEpisodeWorld", "SETPOINT_WIRE", "VehicleSample", "camera_mount", "main", "position_target"]


class FrontalSeen(NamedTuple):
    """One frontal frame after its episode step: image and mask (for the image topics), the episode's input,
    the centroids and the guidance mode (for ~debug)."""

    bgr: np.ndarray
    mask: np.ndarray
    frame: FrameInput
    pixel_coord: np.ndarray
    mode: Optional[str]


class ActuateRLChoice:
    """The control node (see the module docstring): perception and ROS wiring around an :class:`Episode`; each
    frame is answered by its :class:`FrameResponder` (``self.responder``)."""

    def __init__(self) -> None:
        gp = rospy.get_param
        pose_wait = float(gp("~pose_wait", 1.0))
        self.gate = ActionGate(float(gp("~action_wait", 30.0)))
        self.thesis_mode, sw = self._switches()
        # beyond the thesis: locate the cube centre behind the seen face (projection.cube_centres_xy)
        self.cube_centres = sw["cube_centres"]
        self.names = VehicleNames.from_params(gp)
        self.mount = camera_mount(str(gp("~camera_mount", "tf")), str(gp("~camera_frame", FRONTAL_OPTICAL_FRAME)),
                                  float(gp("~tf_timeout", 10.0)), self.names.base_frame)
        torch.set_num_threads(int(gp("~threads", 1)))
        # ONNX Runtime by default, or torch's channels-last frozen graph: the same target pixels (segmentation.runtimes)
        runtime = str(gp("~unet_runtime", MISSION_RUNTIME))
        self.model = load_inference_model(gp("~model", "") or None, runtime=runtime)[0]
        # the frame size's graph is traced now, not inside the first frame's answer
        predict_mask(self.model, np.zeros((INPUT_HEIGHT, INPUT_WIDTH, 3), dtype=np.uint8))
        self.commander = Commander(self.names, history=True)
        self.commander.updateStateAct()
        self.sim = SimulatorServices(self.names)
        # beyond the thesis: merged noise-split rows, gap-tolerant rows (memory/allocation.py)
        allocator = TargetAllocator.from_params(merge_duplicates=sw["merge_duplicates"], max_gaps=sw["row_max_gaps"])
        world = RosEpisodeWorld(self.sim, str(gp("~scenario", "vineyard_row")), int(gp("~seed", 0)),
                                str(gp("~legs_log", "")))
        config = EpisodeConfig.from_params(math.radians(float(gp("~scan_amplitude_deg", 60.0))),
                                           sw["lost_after_frames"], clock_from_reset=sw["episode_clock"] == "reset",
                                           drop_reached_row=sw["drop_reached_row"],
                                           workspace_detections=sw["workspace_detections"])
        guidance = TargetGuidance(GuidanceParams.from_params(far_yaw_bearing=sw["far_yaw"] == "bearing",
                                                             reach_confirm_frames=sw["reach_confirm_frames"]))
        memory = TargetMemory.from_params(by_row=sw["reached_flags"] == "row")
        self.episode = Episode(config, allocator, memory, guidance, world,
                               preinit_targets=bool(gp("~preinit_targets", False)))
        self.z_pid = AltitudePID.from_params()
        self.h_avg: Optional[float] = None
        self.lock = threading.RLock()
        self.responder = FrameResponder(self.gate, self.lock, self.commander, self.episode, pose_wait)
        self._advertise()
        self._subscribe()
        if bool(gp("~unpause", False)):
            self._wait_for_subscribers(str(gp("~wait_for_subscribers", "")), float(gp("~subscriber_wait", 60.0)))
            self._start_physics()
        rospy.loginfo("actuate_RL_choice: ready (scenario %s, seed %d, noise sigma %.2f m)", world.scenario,
                      world.seed, self.commander.noise.sigma)

    def _switches(self) -> Tuple[bool, Dict[str, Any]]:
        """(thesis_mode, effective switches): the mission's thesis_mode / switches parameters (mission/thesis_mode,
        mission/switches: drone_ml_main.thesis_mode, read by params.mission_param), then this node's private
        parameters of the switches' names (the older way to set them) on top."""
        # ranges are checked where the values are used: TargetAllocator (row_max_gaps), EpisodeConfig (lost_after)
        mode = bool(params.mission_param(thesis_mode.THESIS_MODE_PARAM, False))
        private = {name: rospy.get_param(f"~{name}") for name in thesis_mode.BY_NAME if rospy.has_param(f"~{name}")}
        sw = thesis_mode.effective(mode, dict(params.mission_param(thesis_mode.SWITCHES_PARAM, {}) or {}, **private))
        self.switches = sw
        return mode, sw

    def _advertise(self) -> None:
        self.pub_state = rospy.Publisher(protocol.STATE_TOPIC, Float32MultiArray, queue_size=10, latch=True)
        self.pub_status = rospy.Publisher(protocol.STATUS_TOPIC, EpisodeStatus, queue_size=50, latch=True)
        self.pub_pred = rospy.Publisher(protocol.PREDICTION_TOPIC, Image, queue_size=2)
        self.pub_contour = rospy.Publisher(protocol.CONTOUR_TOPIC, Image, queue_size=2)
        self.pub_debug = rospy.Publisher("~debug", ControlDebug, queue_size=50)
        for service in (self.commander.topic("set_mode"), self.commander.topic("cmd/arming"), GAZEBO_SET_MODEL_STATE):
            rospy.wait_for_service(service, timeout=60.0)

    def _subscribe(self) -> None:
        big = 2 ** 24
        image = FilterSubscriber(protocol.FRONTAL_IMAGE_TOPIC, Image, queue_size=10, buff_size=big, tcp_nodelay=True)
        depth = FilterSubscriber(protocol.FRONTAL_DEPTH_TOPIC, Image, queue_size=10, buff_size=big, tcp_nodelay=True)
        info = FilterSubscriber(protocol.FRONTAL_DEPTH_INFO_TOPIC, CameraInfo, queue_size=10, tcp_nodelay=True)
        self.sync = TimeSynchronizer([image, depth, info], 20)
        self.sync.registerCallback(self.bgr_points_frontal_callback)
        rospy.Subscriber(protocol.DOWNWARD_DEPTH_TOPIC, Image, self.depth_points_downward_callback,
                         queue_size=10, tcp_nodelay=True)
        rospy.Subscriber(protocol.ACTION_TOPIC, Int32, self.callback_action_choice, queue_size=10)

    def _wait_for_subscribers(self, names: str, timeout_s: float) -> None:
        """Hold the start until every node named (comma-separated) is connected to ~debug and RL_episode_status:
        under a loaded machine a recorder may subscribe after the first frames, and the recording would miss them.
        ValueError with the missing names after ``timeout_s`` wall (sim time is paused meanwhile)."""
        wanted = {rospy.resolve_name(n.strip()) for n in names.split(",") if n.strip()}
        publishers = (self.pub_debug, self.pub_status)

        def missing() -> set:
            connected = [{stat[1] for stat in pub.impl.get_stats_info()} for pub in publishers]
            return {name for name in wanted if not all(name in c for c in connected)}

        deadline = time.monotonic() + timeout_s
        while missing() and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.05)
        if missing():
            raise ValueError(f"{', '.join(sorted(missing()))} not subscribed to {self.pub_debug.resolved_name} and "
                             f"{self.pub_status.resolved_name} within {timeout_s:.0f} s (~wait_for_subscribers)")

    def _start_physics(self) -> None:
        """Stream from sim time 0 (a hold setpoint), then unpause: the lockstep gate holds from the first frame."""
        deadline = time.monotonic() + 30.0
        while self.commander.setpoint_connections() == 0 and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.05)
        start = self.episode.config
        hold = SetpointCommand(SetpointKind.POSITION_YAW, position=(0.0, 0.0, start.start_point[2]),
                               yaw=start.start_yaw)
        self.commander.publishSetpoint(position_target(rospy.Time(0), hold))
        time.sleep(0.3)  # wall clock (sim time is paused): the setpoint is at the simulator before physics runs
        if self.sim.unpausePhysics():
            rospy.loginfo("actuate_RL_choice: physics unpaused")

    # --- inputs ---------------------------------------------------------------------------------------------------

    def callback_action_choice(self, msg: Int32) -> None:
        """Thesis callback_action_choice: actions take effect at the next frontal frame (a defined sim time)."""
        action = int(msg.data)
        if action not in protocol.ACTIONS:
            rospy.logwarn(f"actuate_RL_choice: ignoring unknown action {action} (valid: 0-{protocol.N_TARGETS - 1}, "
                          f"{protocol.ACTION_RESET}, {protocol.ACTION_SCAN})")
            return
        self.gate.put(action)

    def bgr_points_frontal_callback(self, img: Image, depth: Image, info: CameraInfo) -> None:
        """Figure 4.1: mask -> pixel_coord -> targ_LOC -> episode step -> one setpoint stamped with this frame."""
        seen = self.responder.answer_frame(img.header.stamp,
                                           lambda t, state: self._frontal(t, state, img, depth, info),
                                           after=lambda seen: self._publish_debug(img.header.stamp, seen))
        if seen is None:
            rospy.logwarn_throttle(5.0, "actuate_RL_choice: frame skipped (no pose yet, or its handling failed)")
            return
        t = img.header.stamp.to_sec()
        if self.pub_pred.get_num_connections():
            self.pub_pred.publish(mono8_image(seen.mask, t, img.header.frame_id))
        if self.pub_contour.get_num_connections():
            self.pub_contour.publish(bgr_image(contour_image(seen.bgr, seen.mask), t, img.header.frame_id))

    def depth_points_downward_callback(self, depth: Image) -> None:
        """Thesis 5.1.2 z control: h_avg from the downward depths, PID to h_avg_des; answers with a setpoint."""
        self.responder.answer_frame(depth.header.stamp, lambda t, state: self._downward(state, depth))

    def _frontal(self, t: float, state: VehicleSample, img: Image, depth: Image, info: CameraInfo) -> FrontalSeen:
        """Perception and the episode step of one frontal frame (statuses published, OFFBOARD asked for)."""
        bgr = image_to_bgr(img)
        mask = predict_mask(self.model, bgr)
        pixel_coord = pixel_coord_from_mask(mask)
        cloud = organised_points(image_to_depth(depth), intrinsics_from_k(info.K))
        frame = self._perceive(t, state, pixel_coord, mask, cloud)
        result = self.episode.on_frame(frame, self.gate.take())
        for body, state_cam in result.statuses:
            self._publish_status(img.header.stamp, body, state_cam)
        if result.engage:
            self._engage()
        return FrontalSeen(bgr, mask, frame, pixel_coord, result.mode)

    def _downward(self, state: VehicleSample, depth: Image) -> None:
        roll, pitch, _ = state.rpy
        h = h_avg_from_cloud(image_to_depth(depth), roll, pitch)  # the cloud's z is the depth
        if h is not None:
            self.h_avg = round(float(h), 4)
            self.episode.vz_cmd = self.z_pid.command(h, state.velocity[2])

    def _perceive(self, t: float, state: VehicleSample, pixel_coord: np.ndarray, mask: np.ndarray,
                  cloud: np.ndarray) -> FrameInput:
        """Figure 4.1 from pixel_coord on: the seen targets in the local frame and their PID_state."""
        pos, quat = state.position, state.orientation
        roll, pitch, yaw = state.rpy
        seen_xy, cam_points = targets_local_from_cloud(pixel_coord, cloud, pos, quat, mount=self.mount)
        if self.cube_centres:
            seen_xy = cube_centres_xy(pixel_coord, mask, cloud, pos, quat, mount=self.mount)
        fcu = self.commander.state
        return FrameInput(t=t, position=pos, noise_xy=state.noise, roll=roll, pitch=pitch, yaw=yaw,
                          velocity=state.velocity,
                          armed=fcu.armed, offboard=fcu.mode == MODE_OFFBOARD,
                          on_ground=self.commander.landed_state == ExtendedState.LANDED_STATE_ON_GROUND,
                          seen_xy=seen_xy, pid_state=pid_state_from_points(cam_points))

    # --- outputs ---------------------------------------------------------------------------------------------------

    @property
    def callback_errors(self) -> int:
        """Frames whose handling raised, answered with a hold setpoint (the responder's count)."""
        return self.responder.callback_errors

    def fallbacks(self) -> Dict[str, int]:
        """Every bounded wait of this node that ran out so far: a frame read an older pose (pose_wait) or went on
        without the policy's answer (action_wait); and the frames whose handling failed and were answered with a
        hold (callback_error); parameter reads the parameter server did not answer, answered from Iris_param.yaml
        (param_server, drone_ml_main.params.unreachable_reads). A reproducible mission has none."""
        return {"pose_wait": self.commander.state_wait_timeouts, "action_wait": self.gate.timeouts,
                "callback_error": self.callback_errors, "param_server": params.unreachable_read_count()}

    def _publish_status(self, stamp: rospy.Time, body: Dict[str, Any], state_cam: np.ndarray) -> None:
        body = dict(body, fallbacks=self.fallbacks())
        if body["result"] == protocol.RESULT_RESET_DONE:  # what this episode runs with, for its summary
            body.update(thesis_mode=self.thesis_mode, switches=self.switches)
        self.gate.status_sent()
        self.pub_state.publish(Float32MultiArray(data=state_cam.astype(np.float32).ravel().tolist()))
        self.pub_status.publish(episode_status(body, stamp, self.names.map_frame))
        rospy.loginfo(f"actuate_RL_choice: {body['result']} (action {body['action']}) t={body['t']:.2f} "
                      f"reached={body['targets_reached']} {body.get('done_reason') or ''}")

    def _engage(self) -> None:
        """OFFBOARD, then arm, before this frame is answered: a lockstep simulator is held at this frame until the
        answer, so both happen at this frame's sim time (the stream has run since action 100)."""
        if self.commander.setOffboardMode(stream=False) and self.commander.setArm():
            self.episode.engaged()
        else:
            rospy.logwarn_throttle(2.0, "actuate_RL_choice: OFFBOARD/arm refused; retrying next frame")

    def _publish_debug(self, stamp: rospy.Time, seen: FrontalSeen) -> None:
        """The frame's state on BGRcam_state_env_topic and everything the chapter-6 figures plot on ~debug."""
        frame, pixel_coord, mode = seen.frame, seen.pixel_coord, seen.mode
        ep = self.episode
        targ_LOC = ep.allocator.targ_LOC
        seen_row = store_index(targ_LOC, frame.seen_xy)[ep.target] if ep.target >= 0 else -1
        state = ep.state_cam(frame.position[:2])
        self.pub_state.publish(Float32MultiArray(data=state.astype(np.float32).ravel().tolist()))
        debug = {"t": round(frame.t, 4), "phase": ep.phase.value, "target": ep.target, "mode": mode,
                 "targ_LOC": np.round(targ_LOC, 4).tolist(), "pixel_coord": pixel_coord.tolist(),
                 "seen": int(len(frame.seen_xy)), "seen_xy": np.round(np.asarray(frame.seen_xy), 4).tolist(),
                 "cmd": [round(c, 4) for c in ep.last_cmd], "vz_cmd": round(ep.vz_cmd, 4), "h_avg": self.h_avg,
                 "uav": [round(c, 4) for c in frame.position], "yaw": round(frame.yaw, 4),
                 "noise": [round(c, 4) for c in frame.noise_xy],
                 "pid_state": np.round(frame.pid_state[seen_row], 4).tolist() if seen_row >= 0 else None}
        self.pub_debug.publish(control_debug(debug, stamp, self.names.map_frame))


def main() -> None:
    """Entry point of scripts/actuate_RL_choice.py."""
    rospy.init_node("actuate_RL_choice")
    try:
        ActuateRLChoice()
    except (ValueError, TypeError, KeyError, FileNotFoundError, rospy.ROSException) as exc:
        # TypeError / KeyError: a parameter set on the server with the wrong type, or missing (rosparam set ...)
        rospy.logfatal(f"actuate_RL_choice: {exc}")
        raise SystemExit(2)
    rospy.spin()
