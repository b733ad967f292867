"""The control node of thesis 5.1.3 / figure 4.1 (scripts/actuate_RL_choice.py): perception, memory, guidance.

Each frontal frame (image + organised cloud, same stamp) runs the whole chain of figure 4.1 at the camera rate
(10 Hz = actuatecomm_rate): U-Net mask -> contours -> pixel_coord -> cloud points -> local frame with the
DroneState pose -> buffer_matrix -> targ_LOC, then the selected target's guidance (memory / visual PID,
PID_buffer) and one setpoint on mavros/setpoint_raw/local stamped with the frame's time. Each downward cloud
(3 Hz) updates h_avg and the z PID and answers with a setpoint too. Answering every frame with its own stamp
is what the simulator's lockstep waits for, so a mission is reproducible on an idle or a loaded machine.

Actions on ``RL_choice`` (std_msgs/Int32, thesis table 5.1):
    0-4  select targ_LOC row n to reach ("already_reached" at once when it is flagged reached)
    100  reset: stop, fly to start_point, clear targ_LOC / state, move the cubes to a new scenario
    101  scan: yaw right, left and back at yaw_rate_search
Status on ``RL_episode_status`` (std_msgs/String, JSON): {"seq", "action", "result": reached | already_reached |
    unknown_target | episode_done | reset_done | scan_done, "t": sim s, "t_episode": s since the end of the scan,
    "targets_reached", "target", "uav_xy", "target_xy", "done_reason": all_target_reached | time_is_up |
    is_out_of_bonds | is_upside_down | is_disarmed | null, "true_targets": [[x, y], ...] (after a reset)}.
State on ``BGRcam_state_env_topic`` (std_msgs/Float32MultiArray): state_cam flattened (12 floats).
Also: ``prediction_img`` (mono8 U-Net mask), ``contour_img`` (bgr8, thesis 4.1.3), ``~debug`` (String JSON per
frontal frame: targ_LOC, pixel_coord, commands, guidance mode, h_avg; what the figures of chapter 6 plot).

ROS params: every thesis table value from config/Iris_param.yaml (global names, loaded by the launch file), and
private: ~scenario (vineyard_row), ~seed (0), ~preinit_targets (false; true = targ_LOC pre-initialised with
the cube positions after a reset, thesis 6.3.1); global RL_scenario_seed (int, unset: the layout of the next
reset, as an RL environment sets it), ~model (U-Net weights; default the shipped ones),
~threads (1, torch threads), ~scan_amplitude_deg (60, deg each side), ~pose_wait (1.0 s wall to wait for the
pose of a frame's stamp), ~legs_log (str, "": a JSONL file to append one travel leg per target reached, for make fit-travel-model),
~cube_centres (true: correct the centroid's surface point to the cube centre; false =
the thesis's centroid point as is), ~action_wait (30.0 s wall; 0 = never: after each status the next camera frame
waits up to this long for the policy's action, so with the simulator's lockstep an action always takes effect at
the same sim time and a mission is reproducible; a policy that does not answer costs this wait once per status),
~unpause (false; true: the simulator was started paused, and this node unpauses it once it streams setpoints, so
the run starts at the same sim time whatever the start-up order of the nodes).
"""
from __future__ import annotations

import bisect
import json
import math
import threading
import time
from collections import deque
from enum import Enum
from typing import Any, Deque, List, Optional, Sequence, Tuple

import numpy as np
import rospy
import torch
from gazebo_msgs.msg import ModelState
from gazebo_msgs.srv import GetModelState, SetModelState
from geometry_msgs.msg import PoseStamped, TwistStamped
from mavros_msgs.msg import ExtendedState, PositionTarget, State
from mavros_msgs.srv import CommandBool, SetMode
from message_filters import Subscriber as FilterSubscriber
from message_filters import TimeSynchronizer
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import Float32MultiArray, Int32, String
from std_srvs.srv import Empty

from drone_ml_main import params as P
from drone_ml_main.allocation import TargetAllocator
from drone_ml_main.altitude_control import AltitudePID, h_avg_from_cloud
from drone_ml_main.commander import POSITION_YAW_TYPE_MASK, VELOCITY_TYPE_MASK
from drone_ml_main.guidance import GuidanceParams, TargetGuidance
from drone_ml_main.mask_analysis import contour_image, pixel_coord_from_mask
from drone_ml_main.perception import cube_centres_xy, pid_state_from_points, store_index, targets_local_from_cloud
from drone_ml_main.segmentation import load_model, predict_mask
from drone_ml_main.target_memory import TargetMemory
from uav_common import frames
from uav_common.scenarios import scenario_positions
from uav_common.sensor_messages import bgr_image, cloud_to_array, image_to_bgr, mono8_image


ACTION_RESET = 100
# sim s in RESET after which "at the start point" relaxes from the 0.1 m / 0.1 m/s box to pos_toll_RL / 0.5 m/s:
# with a noisy FCU estimate (the bridge's GPS noise) the believed position wanders and the box may never hold
RESET_PATIENCE_S = 30.0
RESET_RELAXED_SPEED = 0.5  # m/s
ACTION_SCAN = 101
N_TARGETS = 5

POSITION_YAW_MASK = POSITION_YAW_TYPE_MASK
VELOCITY_MASK = VELOCITY_TYPE_MASK
HOLD_XY_VZ_MASK = (PositionTarget.IGNORE_PZ | PositionTarget.IGNORE_VX | PositionTarget.IGNORE_VY
                   | PositionTarget.IGNORE_AFX | PositionTarget.IGNORE_AFY | PositionTarget.IGNORE_AFZ
                   | PositionTarget.IGNORE_YAW_RATE)


class Phase(Enum):
    IDLE = "idle"          # no episode yet: hold where we are
    RESET = "reset"        # flying to start_point
    SCAN = "scan"          # turning right, left, back
    CHASE = "chase"        # guidance toward the selected target
    HOVER = "hover"        # between actions: hold position, altitude by the z PID
    DONE = "done"          # episode ended: hold


class StampedBuffer:
    """Messages by stamp; :meth:`at` returns the newest one stamped at or before t (waiting for it, bounded)."""

    def __init__(self, maxlen: int = 400) -> None:
        self._stamps: Deque[float] = deque(maxlen=maxlen)
        self._items: Deque[Any] = deque(maxlen=maxlen)
        self._cond = threading.Condition()

    def add(self, stamp: float, item: Any) -> None:
        with self._cond:
            if self._stamps and stamp < self._stamps[-1]:
                self._stamps.clear()  # time went backwards (a new run): start over
                self._items.clear()
            self._stamps.append(stamp)
            self._items.append(item)
            self._cond.notify_all()

    def at(self, t: float, wall_timeout: float) -> Optional[Any]:
        deadline = time.monotonic() + wall_timeout
        with self._cond:
            while not self._stamps or self._stamps[-1] < t - 1e-6:
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    break
                self._cond.wait(remaining)
            if not self._stamps:
                return None
            stamps = list(self._stamps)
            i = bisect.bisect_right(stamps, t + 1e-6) - 1
            return self._items[max(i, 0)]


def stamped_noise(seed: int, stamp: float, sigma: float) -> Tuple[float, float]:
    """N(0, sigma) x/y noise for one pose, keyed by (seed, stamp): the same run always sees the same noise."""
    if sigma <= 0.0:
        return 0.0, 0.0
    rng = np.random.default_rng([int(seed), int(round(stamp * 1e6))])
    dx, dy = rng.normal(0.0, sigma, 2)
    return float(dx), float(dy)


class ActuateRLChoice:
    """See the module docstring."""

    def __init__(self) -> None:
        gp = rospy.get_param
        self.scenario = str(gp("~scenario", "vineyard_row"))
        self.seed = int(gp("~seed", 0))
        self.preinit = bool(gp("~preinit_targets", False))
        self.scan_amplitude = math.radians(float(gp("~scan_amplitude_deg", 60.0)))
        self.pose_wait = float(gp("~pose_wait", 1.0))
        self.action_wait = float(gp("~action_wait", 30.0))
        if self.action_wait < 0.0:
            raise ValueError(f"~action_wait must be >= 0 s, got {self.action_wait}")
        # the policy's next action, and whether the camera callbacks hold their answer until it comes
        self._action_cond = threading.Condition()
        self._pending_action: Optional[int] = None
        self._awaiting_action = self.action_wait > 0.0
        # beyond the thesis: locate the cube centre behind the seen face (perception.cube_centres_xy)
        self.cube_centres = bool(gp("~cube_centres", True))
        self.noise_sigma = float(P.get_param("position_noise_sigma"))
        if self.noise_sigma < 0.0:
            raise ValueError(f"position_noise_sigma must be >= 0, got {self.noise_sigma}")
        self.noise_seed = int(P.get_param("noise_seed"))
        self.start_point = P.get_vec3("start_point")
        self.start_yaw = P.get_rad("start_yaw")
        self.yaw_rate_search = P.get_rad("yaw_rate_search")
        self.time_limit = P.get_float("time_limit")
        self.limits = {k: P.get_float(k) for k in ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")}
        self.max_roll, self.max_pitch = P.get_rad("max_roll"), P.get_rad("max_pitch")
        self.pos_toll_RL = P.get_float("pos_toll_RL")
        self._reset_from: Optional[float] = None  # sim time of the last action 100
        torch.set_num_threads(int(gp("~threads", 1)))
        model_path = gp("~model", "") or None
        # channels-last weights: the same masks, faster CPU kernels (see seg_eval.prepare_for_inference)
        self.model = load_model(model_path).to(memory_format=torch.channels_last)

        self.allocator = TargetAllocator.from_params()
        self.allocator.merge_duplicates = bool(gp("~merge_duplicates", True))
        # frames of memory guidance spent at the stored position without seeing the target: then it is forgotten
        self.lost_after = int(gp("~lost_after_frames", 30))
        self._unseen_near = 0
        # legs for the fast RL environment's travel-time model: one JSON line per target reached
        self.legs_log = str(gp("~legs_log", ""))
        self._leg_start: Optional[Tuple[float, float, float, float]] = None  # t, x, y, yaw
        self.memory = TargetMemory.from_params()
        self.guidance = TargetGuidance(GuidanceParams.from_params())
        self.z_pid = AltitudePID.from_params()

        self.lock = threading.RLock()
        self.phase = Phase.IDLE
        self.target = -1
        self.episode = 0
        self.t_scan_end: Optional[float] = None
        self.scan_plan: List[Tuple[float, float]] = []  # (end time, yaw at the end) of each scan leg
        self.scan_from = (0.0, 0.0)  # (start time, start yaw) of the current leg
        self.hold_xy = (0.0, 0.0)
        self.vz_cmd = 0.0
        self.h_avg: Optional[float] = None
        self.last_cmd = (0.0, 0.0, 0.0)
        self.seq = 0
        self.revisits = 0
        self._uav_xy = (0.0, 0.0)
        self._engage_at: Optional[float] = None  # sim time to ask for OFFBOARD + arm (the stream runs by then)
        self.true_targets: List[Tuple[float, float]] = []
        self.fcu_state = State()
        self.landed_state = 0
        self.poses = StampedBuffer()
        self.velocities = StampedBuffer()

        ns = "/mavros"
        self.pub_sp = rospy.Publisher(f"{ns}/setpoint_raw/local", PositionTarget, queue_size=20, tcp_nodelay=True)
        self.pub_state = rospy.Publisher("BGRcam_state_env_topic", Float32MultiArray, queue_size=10, latch=True)
        self.pub_status = rospy.Publisher("RL_episode_status", String, queue_size=50, latch=True)
        self.pub_pred = rospy.Publisher("prediction_img", Image, queue_size=2)
        self.pub_contour = rospy.Publisher("contour_img", Image, queue_size=2)
        self.pub_debug = rospy.Publisher("~debug", String, queue_size=50)
        for srv in ("set_mode", "cmd/arming"):
            rospy.wait_for_service(f"{ns}/{srv}", timeout=60.0)
        rospy.wait_for_service("/gazebo/set_model_state", timeout=60.0)
        self.srv_mode = rospy.ServiceProxy(f"{ns}/set_mode", SetMode, persistent=True)
        self.srv_arm = rospy.ServiceProxy(f"{ns}/cmd/arming", CommandBool, persistent=True)
        self.srv_model = rospy.ServiceProxy("/gazebo/set_model_state", SetModelState, persistent=True)
        self.srv_get_model = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState, persistent=True)

        rospy.Subscriber(f"{ns}/state", State, self._on_state, queue_size=10)
        rospy.Subscriber(f"{ns}/extended_state", ExtendedState,
                         lambda m: setattr(self, "landed_state", m.landed_state), queue_size=10)
        rospy.Subscriber(f"{ns}/local_position/pose", PoseStamped, self._on_pose, queue_size=200, tcp_nodelay=True)
        rospy.Subscriber(f"{ns}/local_position/velocity_local", TwistStamped,
                         lambda m: self.velocities.add(m.header.stamp.to_sec(), m), queue_size=200,
                         tcp_nodelay=True)
        big = 2 ** 24
        img_sub = FilterSubscriber("/depth_camera_frontal/rgb/image_raw", Image, queue_size=10, buff_size=big,
                                   tcp_nodelay=True)
        cloud_sub = FilterSubscriber("/depth_camera_frontal/depth/points", PointCloud2, queue_size=10,
                                     buff_size=big, tcp_nodelay=True)
        self.sync = TimeSynchronizer([img_sub, cloud_sub], 20)
        self.sync.registerCallback(self.bgr_points_frontal_callback)
        rospy.Subscriber("/depth_camera_downward/depth/points", PointCloud2, self.depth_points_downward_callback,
                         queue_size=10, tcp_nodelay=True)
        rospy.Subscriber("RL_choice", Int32, self.callback_action_choice, queue_size=10)
        if bool(gp("~unpause", False)):
            self._start_physics()
        rospy.loginfo("actuate_RL_choice: ready (scenario %s, seed %d, noise sigma %.2f m)", self.scenario,
                      self.seed, self.noise_sigma)

    # --- inputs -------------------------------------------------------------------------------------------

    def _on_state(self, msg: State) -> None:
        self.fcu_state = msg

    def _on_pose(self, msg: PoseStamped) -> None:
        t = msg.header.stamp.to_sec()
        dx, dy = stamped_noise(self.noise_seed, t, self.noise_sigma)  # thesis 6.2.1: on x, y before DroneState
        p, o = msg.pose.position, msg.pose.orientation
        self.poses.add(t, ((p.x + dx, p.y + dy, p.z), (o.x, o.y, o.z, o.w), (dx, dy)))

    def callback_action_choice(self, msg: Int32) -> None:
        """Thesis callback_action_choice: actions take effect at the next frontal frame (a defined sim time)."""
        action = int(msg.data)
        if action not in (0, 1, 2, 3, 4, ACTION_RESET, ACTION_SCAN):
            rospy.logwarn(f"actuate_RL_choice: ignoring unknown action {action} (valid: 0-4, 100, 101)")
            return
        with self._action_cond:
            self._pending_action = action
            self._awaiting_action = False
            self._action_cond.notify_all()

    def _wait_for_action(self, t: float) -> None:
        """Hold this frame's answer (so the lockstep simulator) until the policy answers the last status."""
        with self._action_cond:
            if not self._awaiting_action or self._pending_action is not None:
                return
            answered = self._action_cond.wait_for(
                lambda: self._pending_action is not None or not self._awaiting_action or rospy.is_shutdown(),
                timeout=self.action_wait)
            if not answered:
                self._awaiting_action = False  # once per status: a node without a policy still runs
                rospy.logwarn(f"actuate_RL_choice: no action on RL_choice within {self.action_wait:.1f} s wall "
                              f"(frame t={t:.2f}); going on")

    def _take_action(self) -> Optional[int]:
        with self._action_cond:
            action, self._pending_action = self._pending_action, None
            return action

    def _start_physics(self) -> None:
        """Stream from sim time 0 (a hold setpoint), then unpause: the lockstep gate holds from the first frame."""
        deadline = time.monotonic() + 30.0
        while self.pub_sp.get_num_connections() == 0 and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.05)
        self._send(rospy.Time(0), POSITION_YAW_MASK, PositionTarget.FRAME_LOCAL_NED,
                   position=(0.0, 0.0, self.start_point[2]), yaw=self.start_yaw)
        time.sleep(0.3)  # wall clock (sim time is paused): the setpoint is at the simulator before physics runs
        rospy.wait_for_service("/gazebo/unpause_physics", timeout=60.0)
        rospy.ServiceProxy("/gazebo/unpause_physics", Empty)()
        rospy.loginfo("actuate_RL_choice: physics unpaused")

    # --- status / state out -------------------------------------------------------------------------------

    def _publish_status(self, t: float, action: int, result: str, **extra: Any) -> None:
        self.seq += 1
        t_ep = (t - self.t_scan_end) if self.t_scan_end is not None else 0.0
        body = {"seq": self.seq, "action": action, "result": result, "t": round(t, 4), "t_episode": round(t_ep, 4),
                "targets_reached": self.memory.n_reached, "episode": self.episode, "done_reason": None}
        body.update(extra)
        # the state after this event goes out first (and inside the status), so a policy never acts on a stale one
        state = self.state_cam(self._uav_xy)
        body["state_cam"] = np.round(state, 4).tolist()
        with self._action_cond:  # before the status goes out: the answer may come back at once
            self._awaiting_action = self.action_wait > 0.0
        self.pub_state.publish(Float32MultiArray(data=state.astype(np.float32).ravel().tolist()))
        self.pub_status.publish(String(data=json.dumps(body)))
        rospy.loginfo(f"actuate_RL_choice: {result} (action {action}) t={t:.2f} "
                      f"reached={self.memory.n_reached} {extra.get('done_reason') or ''}")

    def state_cam(self, uav_xy: Sequence[float]) -> np.ndarray:
        return self.memory.state_cam(self.allocator.targ_LOC, uav_xy)

    # --- setpoints ----------------------------------------------------------------------------------------

    def _send(self, stamp: rospy.Time, mask: int, frame: int, position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0),
              yaw: float = 0.0, yaw_rate: float = 0.0) -> None:
        sp = PositionTarget(coordinate_frame=frame, type_mask=mask, yaw=yaw, yaw_rate=yaw_rate)
        sp.header.stamp = stamp
        sp.position.x, sp.position.y, sp.position.z = position
        sp.velocity.x, sp.velocity.y, sp.velocity.z = velocity
        self.pub_sp.publish(sp)

    def _answer(self, stamp: rospy.Time, pos: Sequence[float], yaw: float) -> None:
        """The setpoint of the current phase (the answer to one camera frame)."""
        t = stamp.to_sec()
        if self.phase in (Phase.IDLE, Phase.RESET):
            target = self.start_point if self.phase == Phase.RESET else (self.hold_xy[0], self.hold_xy[1],
                                                                          self.start_point[2])
            self._send(stamp, POSITION_YAW_MASK, PositionTarget.FRAME_LOCAL_NED, position=target,
                       yaw=self.start_yaw)
        elif self.phase == Phase.SCAN:
            self._send(stamp, POSITION_YAW_MASK, PositionTarget.FRAME_LOCAL_NED, position=self.start_point,
                       yaw=self._scan_yaw(t))
        elif self.phase == Phase.CHASE:
            vx, vy, yaw_rate = self.last_cmd
            self._send(stamp, VELOCITY_MASK, PositionTarget.FRAME_BODY_NED, velocity=(vx, vy, self.vz_cmd),
                       yaw_rate=yaw_rate)
        else:  # HOVER / DONE: hold x, y; z from the downward camera's PID
            self._send(stamp, HOLD_XY_VZ_MASK, PositionTarget.FRAME_LOCAL_NED,
                       position=(self.hold_xy[0], self.hold_xy[1], 0.0), velocity=(0.0, 0.0, self.vz_cmd), yaw=yaw)

    def _scan_yaw(self, t: float) -> float:
        t0, yaw0 = self.scan_from
        for t_end, yaw_end in self.scan_plan:
            if t <= t_end:
                frac = (t - t0) / max(t_end - t0, 1e-6)
                return yaw0 + frac * (yaw_end - yaw0)
            t0, yaw0 = t_end, yaw_end
        return self.scan_plan[-1][1] if self.scan_plan else yaw0

    # --- actions --------------------------------------------------------------------------------------------

    def _start_action(self, action: int, t: float, pos: Sequence[float], yaw: float) -> None:
        if action == ACTION_RESET:
            self.episode += 1
            self._reset_from = t
            self.phase = Phase.RESET
            self.target = -1
            if not (self.fcu_state.armed and self.fcu_state.mode == "OFFBOARD"):
                # PX4 accepts OFFBOARD only once setpoints stream (> 2 Hz): every frame is answered from now on
                self._engage_at = t + 0.3
            return
        if action == ACTION_SCAN:
            self.phase = Phase.SCAN
            a, y0 = self.scan_amplitude, self.start_yaw
            per_rad = 1.0 / self.yaw_rate_search
            # right (clockwise, negative ENU yaw), left, back to the start heading
            self.scan_from = (t, yaw)
            t1 = t + abs(frames.wrap_pi(y0 - a - yaw)) * per_rad
            t2 = t1 + 2.0 * a * per_rad
            t3 = t2 + a * per_rad
            self.scan_plan = [(t1, y0 - a), (t2, y0 + a), (t3, y0)]
            return
        row = action
        if self.memory.is_reached(row, self.allocator.targ_LOC):
            self._publish_status(t, action, "already_reached", target=row)
            self.revisits += 1
            return
        if not np.any(self.allocator.targ_LOC[row] != 0.0):
            self._publish_status(t, action, "unknown_target", target=row)
            return
        self.target = row
        self._leg_start = (t, pos[0], pos[1], yaw)
        self._unseen_near = 0
        self.guidance.reset()
        self.phase = Phase.CHASE

    def _finish_reset(self, t: float) -> None:
        self.allocator.reset()
        self.memory.reset()
        self.guidance.reset()
        self.t_scan_end = None
        self.revisits = 0
        # an RL environment names the episode's layout (rl_ros_env sets RL_scenario_seed before action 100),
        # so every policy of an evaluation flies the same episodes; otherwise seed + episode number
        layout_seed = rospy.get_param("RL_scenario_seed", None)
        if layout_seed is None:
            layout_seed = self.seed + self.episode - 1
        positions = scenario_positions(self.scenario, int(layout_seed))
        moved = []
        for i, (x, y) in enumerate(positions):
            ms = ModelState(model_name=f"target_{i}", reference_frame="map")
            ms.pose.position.x, ms.pose.position.y = x, y
            ms.pose.orientation.w = 1.0
            ok = self.srv_model(model_state=ms).success
            if not ok:
                rospy.logerr(f"actuate_RL_choice: could not move target_{i}")
            moved.append([round(x, 4), round(y, 4)])
        self.true_targets = moved
        if self.preinit:
            self.allocator.preinitialise(np.array(positions))
        self.phase = Phase.HOVER
        self.hold_xy = (self.start_point[0], self.start_point[1])
        self._publish_status(t, ACTION_RESET, "reset_done", true_targets=moved)

    # --- episode checks (table 5.3) ------------------------------------------------------------------------

    def _done_reason(self, t: float, pos: Sequence[float], roll: float, pitch: float) -> Optional[str]:
        L = self.limits
        if self.memory.n_reached >= N_TARGETS:
            return "all_target_reached"
        if not (L["x_min"] <= pos[0] <= L["x_max"] and L["y_min"] <= pos[1] <= L["y_max"]
                and L["z_min"] <= pos[2] <= L["z_max"]):
            return "is_out_of_bonds"
        if abs(roll) > self.max_roll or abs(pitch) > self.max_pitch:
            return "is_upside_down"
        if not self.fcu_state.armed:
            return "is_disarmed"
        if self.t_scan_end is not None and t - self.t_scan_end >= self.time_limit:
            return "time_is_up"
        return None

    # --- the camera callbacks -----------------------------------------------------------------------------

    def _state_at(self, t: float) -> Tuple[Optional[Any], Optional[Any]]:
        """(noisy pose, velocity) stamped at or just before t, waiting briefly for the frame's own stamp."""
        return self.poses.at(t, self.pose_wait), self.velocities.at(t, self.pose_wait)

    def bgr_points_frontal_callback(self, img: Image, cloud_msg: PointCloud2) -> None:
        """Figure 4.1: mask -> pixel_coord -> targ_LOC -> guidance -> one setpoint stamped with this frame."""
        stamp = img.header.stamp
        t = stamp.to_sec()
        self._wait_for_action(t)
        with self.lock:
            pose, vel = self._state_at(t)
            if pose is None or vel is None:
                rospy.logwarn_throttle(5.0, "actuate_RL_choice: no pose yet; frame skipped")
                return
            pos, quat, noise = pose
            self._uav_xy = (pos[0], pos[1])
            roll, pitch, yaw = frames.euler_from_quat(quat)
            v = vel.twist.linear
            bgr = image_to_bgr(img)
            mask = predict_mask(self.model, bgr)
            pixel_coord = pixel_coord_from_mask(mask)
            cloud = cloud_to_array(cloud_msg)
            seen_xy, cam_points = targets_local_from_cloud(pixel_coord, cloud, pos, quat)
            if self.cube_centres:
                seen_xy = cube_centres_xy(pixel_coord, mask, cloud, pos, quat)
            pid_state = pid_state_from_points(cam_points)
            if self.phase != Phase.RESET:
                self.allocator.update(seen_xy)
                for kept, freed in self.allocator.last_merges:
                    if freed == self.target:
                        # the followed row was one of two rows holding one target: follow the merged row
                        rospy.loginfo(f"actuate_RL_choice: target row {freed} merged into row {kept}")
                        self.target = kept
            targ_LOC = self.allocator.targ_LOC

            action = self._take_action()
            if action is not None:
                self._start_action(action, t, pos, yaw)
            engage = self._engage_at is not None and t >= self._engage_at - 1e-6
            mode = None
            # The environment's own checks (reset done, table 5.3 bounds) use the FCU pose without the thesis's
            # added noise: the noise is a disturbance of the guidance, not a teleport of the vehicle.
            fcu_pos = (pos[0] - noise[0], pos[1] - noise[1], pos[2])
            if self.phase == Phase.RESET:
                near = max(abs(fcu_pos[0] - self.start_point[0]), abs(fcu_pos[1] - self.start_point[1]),
                           abs(fcu_pos[2] - self.start_point[2]))
                speed = math.sqrt(v.x ** 2 + v.y ** 2 + v.z ** 2)
                patient = self._reset_from is not None and t - self._reset_from >= RESET_PATIENCE_S
                if (near <= 0.1 and speed <= 0.1) or (patient and near <= self.pos_toll_RL
                                                      and speed <= RESET_RELAXED_SPEED):
                    self._finish_reset(t)
            elif self.phase == Phase.SCAN and t >= self.scan_plan[-1][0]:
                if self.t_scan_end is None:  # the episode clock starts at the first scan's end, not at a rescan
                    self.t_scan_end = t
                self.phase = Phase.HOVER
                self.hold_xy = (pos[0], pos[1])
                self._publish_status(t, ACTION_SCAN, "scan_done")
            elif self.phase == Phase.CHASE:
                index = store_index(targ_LOC, seen_xy)
                row = index[self.target]
                cmd = self.guidance.command(self.target, targ_LOC, pos[:2], yaw,
                                            pid_state[row] if row >= 0 else None, (v.x, v.y))
                mode = cmd.mode.value
                self.last_cmd = (cmd.vx, cmd.vy, cmd.yaw_rate)
                stored = targ_LOC[self.target]
                if not cmd.mode.is_visual and math.hypot(stored[0] - pos[0], stored[1] - pos[1]) < 1.5:
                    self._unseen_near += 1
                else:
                    self._unseen_near = 0
                if self._unseen_near >= self.lost_after:
                    # over the stored position and still nothing in view: a phantom row (noise), forget it
                    rospy.logwarn(f"actuate_RL_choice: target row {self.target} not found at its stored position "
                                  f"({stored[0]:.1f}, {stored[1]:.1f}); forgetting it")
                    self.allocator.forget(self.target)
                    self.phase = Phase.HOVER
                    self.hold_xy = (pos[0], pos[1])
                    self.last_cmd = (0.0, 0.0, 0.0)
                    self._publish_status(t, self.target, "unknown_target", target=self.target, lost=True)
                    targ_LOC = self.allocator.targ_LOC
                if cmd.reached:
                    self._log_leg(t, targ_LOC[self.target])
                    self.memory.mark_reached(self.target, targ_LOC[self.target])
                    truth = self._true_xy()
                    self.phase = Phase.HOVER
                    self.hold_xy = (pos[0], pos[1])
                    reason = self._done_reason(t, fcu_pos, roll, pitch)
                    self._publish_status(t, self.target, "reached", target=self.target,
                                         uav_xy=[round(pos[0], 4), round(pos[1], 4)],
                                         uav_true_xy=truth,
                                         target_xy=[round(float(c), 4) for c in targ_LOC[self.target]],
                                         done_reason=reason)
                    if reason is not None:
                        self.phase = Phase.DONE
            if self.t_scan_end is not None and self.phase in (Phase.CHASE, Phase.HOVER):
                reason = self._done_reason(t, fcu_pos, roll, pitch)
                if reason is not None and reason != "all_target_reached":
                    self.phase = Phase.DONE
                    self._publish_status(t, -1, "episode_done", done_reason=reason)
            if self.phase == Phase.IDLE:
                self.hold_xy = (pos[0], pos[1]) if self.fcu_state.armed else (0.0, 0.0)
            if engage:
                # OFFBOARD, then arm, before this frame is answered: a lockstep simulator is held at this frame
                # until the answer, so both happen at this frame's sim time (the stream has run since action 100)
                ok = self.srv_mode(base_mode=0, custom_mode="OFFBOARD").mode_sent
                ok = ok and self.srv_arm(value=True).success
                if ok:
                    self._engage_at = None
                else:
                    rospy.logwarn_throttle(2.0, "actuate_RL_choice: OFFBOARD/arm refused; retrying next frame")
            self._answer(stamp, pos, yaw)
            seen_row = store_index(targ_LOC, seen_xy)[self.target] if self.target >= 0 else -1
            state = self.state_cam(pos[:2])
            self.pub_state.publish(Float32MultiArray(data=state.astype(np.float32).ravel().tolist()))
            debug = {"t": round(t, 4), "phase": self.phase.value, "target": self.target, "mode": mode,
                     "targ_LOC": np.round(targ_LOC, 4).tolist(), "pixel_coord": pixel_coord.tolist(),
                     "seen": int(len(seen_xy)), "seen_xy": np.round(np.asarray(seen_xy), 4).tolist(), "cmd": [round(c, 4) for c in self.last_cmd],
                     "vz_cmd": round(self.vz_cmd, 4), "h_avg": self.h_avg, "uav": [round(c, 4) for c in pos],
                     "yaw": round(yaw, 4), "noise": [round(c, 4) for c in noise],
                     "pid_state": np.round(pid_state[seen_row], 4).tolist() if seen_row >= 0 else None}
            self.pub_debug.publish(String(data=json.dumps(debug)))
        if self.pub_pred.get_num_connections():
            self.pub_pred.publish(mono8_image(mask, t, img.header.frame_id))
        if self.pub_contour.get_num_connections():
            self.pub_contour.publish(bgr_image(contour_image(bgr, mask), t, img.header.frame_id))

    def depth_points_downward_callback(self, cloud_msg: PointCloud2) -> None:
        """Thesis 5.1.2 z control: h_avg from the downward cloud, PID to h_avg_des; answers with a setpoint."""
        stamp = cloud_msg.header.stamp
        t = stamp.to_sec()
        self._wait_for_action(t)
        with self.lock:
            pose, vel = self._state_at(t)
            if pose is None or vel is None:
                return
            pos, quat, _ = pose
            roll, pitch, yaw = frames.euler_from_quat(quat)
            cloud = cloud_to_array(cloud_msg)
            h = h_avg_from_cloud(cloud[:, :, 2], roll, pitch)
            if h is not None:
                self.h_avg = round(float(h), 4)
                self.vz_cmd = self.z_pid.command(h, vel.twist.linear.z)
            self._answer(stamp, pos, yaw)

    def _log_leg(self, t: float, target_xy: Sequence[float]) -> None:
        """Append {from_xy, from_yaw, to_xy, travel_time_s} to ~legs_log (travel_model.fit reads it)."""
        if not self.legs_log or self._leg_start is None:
            return
        t0, x0, y0, yaw0 = self._leg_start
        leg = {"from_xy": [round(x0, 4), round(y0, 4)], "from_yaw": round(yaw0, 5),
               "to_xy": [round(float(target_xy[0]), 4), round(float(target_xy[1]), 4)],
               "travel_time_s": round(t - t0, 3)}
        try:
            with open(self.legs_log, "a") as f:
                f.write(json.dumps(leg) + "\n")
        except OSError as exc:
            rospy.logwarn_throttle(30.0, f"actuate_RL_choice: cannot log legs to {self.legs_log}: {exc}")
        self._leg_start = None

    def _true_xy(self) -> Optional[List[float]]:
        """The true UAV position (simulator), for the reach error the summary reports; not used for control."""
        try:
            s = self.srv_get_model(model_name="iris", relative_entity_name="map")
        except rospy.ServiceException:
            return None
        return [round(s.pose.position.x, 4), round(s.pose.position.y, 4)] if s.success else None


def main() -> None:
    """Entry point of scripts/actuate_RL_choice.py."""
    rospy.init_node("actuate_RL_choice")
    try:
        ActuateRLChoice()
    except (ValueError, FileNotFoundError, rospy.ROSException) as exc:
        rospy.logfatal(f"actuate_RL_choice: {exc}")
        raise SystemExit(2)
    rospy.spin()
