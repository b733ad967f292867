"""Node ``iris_follow_targets`` (scripts/iris_follow_targets.py): a policy flies episodes through the control node.

Runs episodes against actuate_RL_choice: reset (100), scan (101), then one action per step chosen by the policy
(default ``nearest``, the deterministic policy of thesis 5.3; also optimal, rl, dqn_thesis, dqn_thesis_ros of
:mod:`drone_ml_main.rl.policies`) until the episode ends. When no target not yet reached is known (targ_LOC), the
UAV scans again instead (at most ~max_rescans times). After the last episode it writes OUT/summary.json
(:mod:`drone_ml_main.results.summary`) and exits, which ends a ``roslaunch`` whose node is ``required``. An episode
that cannot go on ends with a summary too: done_reason ``timeout`` (no answer within ~status_timeout) or
``lockstep_stall`` (the simulator's lockstep gate gave up on the control node and no frame's debug message came
for STALL_GRACE_S). OUT/progress.json holds the summary so far after every reach, for agri_uav/mission.py when a node
dies. A progress file OUT refuses (full, read-only) is warned about and the episode flies on; a summary it refuses
ends the node with that line (logfatal) and exit code 1, which agri_uav/mission.py reports as the fault.

ROS params (private): ~policy (nearest), ~episodes (1), ~max_steps (nst_eval, 10: thesis table 5.5 evaluation),
~max_rescans (3; 0 in thesis mode: drone_ml_main.thesis_mode), ~out (folder, "" = no file), ~scenario, ~seed,
~noise_sigma (for the summary only), ~gps_noise_sigma (likewise), ~appearance (likewise), ~unet (the control node's
U-Net, likewise; small), ~status_timeout (s wall per action, 600), ~simulator_node (uav_sim_bridge, relative:
whose ~lockstep_timeouts the summary's fallbacks report).
Topics (relative, resolved in the node's namespace): RL_choice (out, Int32), RL_episode_status (in,
drone_ml_main/EpisodeStatus) and BGRcam_state_env_topic (in), actuate_RL_choice/debug (in,
drone_ml_main/ControlDebug: the final targ_LOC); /tf_static once (world -> ~map_frame: moves the cubes' world
positions into map). Service: /gazebo/get_model_state (global; true cube positions, for the summary).
"""
from __future__ import annotations

import dataclasses
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import rospy
from std_msgs.msg import Float32MultiArray, Int32

from drone_ml_main import params, process_cpu, protocol, thesis_mode
from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.control.sim_services import GAZEBO_GET_MODEL_STATE, map_origin_or_world, model_position
from drone_ml_main.names import VehicleNames
from drone_ml_main.msg import ControlDebug, EpisodeStatus
from drone_ml_main.protocol_messages import debug_record, status_record
from drone_ml_main.results.summary import EpisodeRecord, episode_summary, lockstep_share, write_summary
from drone_ml_main.rl.policies import make_policy
from drone_ml_main.rl.rewards import known_open_targets
from drone_ml_main.segmentation.runtimes import MISSION_RUNTIME
from uav_common import seeds


NO_KNOWN_TARGET = "no_known_target"  # done_reason of the node's own: the rescans found nothing more to fly to
SERVICE_TIMEOUT_S = 60.0  # wall s for get_model_state to come up and to answer
TF_WAIT_S = 10.0  # wall s for world -> map on /tf_static (the simulator's is latched; Gazebo + PX4 have none)
DEBUG_WAIT_S = 10.0  # wall s to wait for the debug message of the last status's frame
STALL_GRACE_S = 5.0  # wall s without a frame's debug message after the lockstep gate gave up: the controller is stuck
PROGRESS_FILE = "progress.json"


class EpisodeAborted(RuntimeError):
    """The episode cannot go on; ``reason`` becomes the summary's done_reason."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason
TARGET_ANSWERS = (protocol.RESULT_REACHED, protocol.RESULT_ALREADY_REACHED, protocol.RESULT_UNKNOWN_TARGET)


class FollowTargets:
    """The policy node (see the module docstring)."""

    def __init__(self) -> None:
        gp = rospy.get_param
        self.policy_name = str(gp("~policy", "nearest"))
        self.policy = make_policy(self.policy_name)
        self.episodes = int(gp("~episodes", 1))
        self.max_steps = int(gp("~max_steps", 10))
        self.thesis_mode, switches = thesis_mode.from_ros()
        self.max_rescans = int(gp("~max_rescans", switches["max_rescans"]))  # thesis mode: 0, no rescans
        self.out = str(gp("~out", ""))
        self.status_timeout = float(gp("~status_timeout", 600.0))
        self.simulator_node = str(gp("~simulator_node", protocol.SIMULATOR_NODE))
        self.launch_pid = process_cpu.launch_root()  # the summary's cpu_ms_per_sim_s reads its processes
        seed = int(gp("~seed", 0))
        self.meta = {"scenario": str(gp("~scenario", "vineyard_row")), "policy": self.policy_name,
                     "seed": seed, "seed_range": seeds.range_of(seed), "appearance": str(gp("~appearance", "default")),
                     "noise_sigma": float(gp("~noise_sigma", 0.0)),
                     "gps_noise_sigma": float(gp("~gps_noise_sigma", 0.0)), "unet": str(gp("~unet", "small")),
                     "unet_runtime": str(gp("~unet_runtime", MISSION_RUNTIME))}
        self.cond = threading.Condition()
        self.statuses: List[Dict[str, Any]] = []
        self.state_cam = np.zeros((6, 2))
        self.last_debug: Optional[Dict[str, Any]] = None
        self.debug_timeouts = 0
        self._origin: Optional[Tuple[float, float, float]] = None  # map's origin in the world (map_origin)
        self.last_debug_wall = time.monotonic()  # when the control node last answered a frame (its debug message)
        # latched: an action published while the control node's subscription is still connecting is not lost
        self.pub = rospy.Publisher(protocol.ACTION_TOPIC, Int32, queue_size=10, latch=True)
        rospy.Subscriber(protocol.STATUS_TOPIC, EpisodeStatus, self._on_status, queue_size=50)
        rospy.Subscriber(protocol.STATE_TOPIC, Float32MultiArray, self._on_state, queue_size=10)
        rospy.Subscriber(protocol.DEBUG_TOPIC, ControlDebug, self._on_debug, queue_size=10)
        rospy.wait_for_service(GAZEBO_GET_MODEL_STATE, timeout=SERVICE_TIMEOUT_S)

    def _on_status(self, msg: EpisodeStatus) -> None:
        status = status_record(msg)
        with self.cond:
            if "state_cam" in status:
                self.state_cam = np.asarray(status["state_cam"], dtype=float).reshape(6, 2)
            self.statuses.append(status)
            self.cond.notify_all()

    def _on_state(self, msg: Float32MultiArray) -> None:
        self.state_cam = np.asarray(msg.data, dtype=float).reshape(6, 2)

    def _on_debug(self, msg: ControlDebug) -> None:
        with self.cond:
            self.last_debug = debug_record(msg)
            self.last_debug_wall = time.monotonic()
            self.cond.notify_all()

    def act(self, action: int, wait_for: Sequence[str]) -> Dict[str, Any]:
        """Publish an action and wait for the status answering it (one of wait_for, or episode_done)."""
        with self.cond:
            n0 = len(self.statuses)
        while self.pub.get_num_connections() == 0 and not rospy.is_shutdown():
            time.sleep(0.05)
        self.pub.publish(Int32(data=action))
        deadline = time.monotonic() + self.status_timeout
        stalls0, stalled_since = self.lockstep_timeouts(), None
        while not rospy.is_shutdown():
            with self.cond:
                for s in self.statuses[n0:]:
                    if s["result"] in wait_for or s["result"] == protocol.RESULT_EPISODE_DONE:
                        return s
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    raise EpisodeAborted("timeout", f"no answer to action {action} within {self.status_timeout:.0f} s")
                self.cond.wait(min(remaining, 1.0))
            if stalled_since is None and self.lockstep_timeouts() > stalls0:
                stalled_since = time.monotonic()  # the gate gave up on a frame: is the control node still there?
            quiet = time.monotonic() - max(self.last_debug_wall, stalled_since or 0.0)
            if stalled_since is not None and quiet > STALL_GRACE_S:
                raise EpisodeAborted("lockstep_stall", f"the control node stopped answering frames (action {action}):"
                                                       f" the simulator's lockstep gate gave up, no frame for "
                                                       f"{quiet:.0f} s")
        raise rospy.ROSInterruptException("shutdown")

    def lockstep_timeouts(self) -> int:
        """Frames the simulator's lockstep gate went on without an answer so far (its ~lockstep_timeouts)."""
        return int(rospy.get_param(f"{self.simulator_node}/lockstep_timeouts", 0))

    def lockstep_pipeline(self) -> bool:
        """The simulator ran pipelined lockstep (its ~lockstep_pipeline): setpoints one gated frame late."""
        return bool(rospy.get_param(f"{self.simulator_node}/lockstep_pipeline", False))

    def gate_call_timeouts(self) -> int:
        """Service requests the simulator's pipelined gate withdrew unanswered so far (its ~gate_call_timeouts)."""
        return int(rospy.get_param(f"{self.simulator_node}/gate_call_timeouts", 0))

    def lockstep_wall(self) -> Optional[Dict[str, Any]]:
        """The simulator's ~lockstep_wall reading (None without lockstep): see results.summary.lockstep_share."""
        return rospy.get_param(f"{self.simulator_node}/lockstep_wall", None)

    def launch_cpu(self) -> Optional[Dict[str, float]]:
        """CPU s so far of each process of this node's roslaunch (process_cpu.tree_cpu), None without one."""
        return process_cpu.tree_cpu(self.launch_pid) if self.launch_pid is not None else None

    def run_episode(self) -> Dict[str, Any]:
        """Reset, scan, then the policy's choices until the episode ends (or max_steps); its summary, also when
        the episode is aborted (done_reason: the abort's reason)."""
        record = EpisodeRecord(reset=self.act(protocol.ACTION_RESET, (protocol.RESULT_RESET_DONE,)))
        self.meta.update(thesis_mode=bool(record.reset.get("thesis_mode", self.thesis_mode)),
                         switches=dict(record.reset.get("switches", {}), max_rescans=self.max_rescans),
                         lockstep_pipeline=self.lockstep_pipeline())
        wall0 = time.monotonic()  # the real-time factor's interval starts where its sim time does: reset_done
        gate0, cpu0 = self.lockstep_wall(), self.launch_cpu()
        aborted = False
        try:
            self.fly_episode(record)
        except EpisodeAborted as exc:
            rospy.logerr(f"iris_follow_targets: episode aborted: {exc}")
            record.done_reason, aborted = exc.reason, True
        record.wall_s = time.monotonic() - wall0
        record.lockstep_wall = lockstep_share(gate0, self.lockstep_wall())
        record.launch_cpu = (cpu0, self.launch_cpu()) if cpu0 is not None else None
        truth = self.true_cubes(record.reset)
        # after an abort no debug message of the last status's frame is coming: take the latest one
        targ_LOC = self.latest_targ_LOC() if aborted else self.final_targ_LOC(record.last.get("t", 0.0))
        record.fallbacks = self.fallbacks(record.last)
        return episode_summary(self.meta, record, truth, targ_LOC)

    def fly_episode(self, record: EpisodeRecord) -> None:
        """The scan and the policy's choices, into ``record``; EpisodeAborted when the episode cannot go on."""
        record.last = self.act(protocol.ACTION_SCAN, (protocol.RESULT_SCAN_DONE,))
        record.done_reason = record.last.get("done_reason")
        while record.done_reason is None and record.steps < self.max_steps:
            obs = np.asarray(self.state_cam, dtype=np.float32).ravel()
            if not known_open_targets(obs).any():  # nothing known left to fly to: look again
                if record.rescans >= self.max_rescans:
                    record.done_reason = NO_KNOWN_TARGET
                    break
                record.rescans += 1
                record.last = self.act(protocol.ACTION_SCAN, (protocol.RESULT_SCAN_DONE,))
            else:
                record.steps += 1
                record.last = self.act(int(self.policy.act(obs)), TARGET_ANSWERS)
                if record.last["result"] == protocol.RESULT_REACHED:
                    record.reached.append(record.last)
                    self.write_progress(record)
                elif record.last["result"] == protocol.RESULT_ALREADY_REACHED:
                    record.revisits += 1
            record.done_reason = record.last.get("done_reason")

    def write_progress(self, record: EpisodeRecord) -> None:
        """OUT/progress.json: the summary so far (done_reason in_progress), kept if a node dies mid-mission."""
        if not self.out:
            return
        partial = dataclasses.replace(record, done_reason="in_progress", fallbacks=self.fallbacks(record.last))
        truth = [tuple(xy) for xy in record.reset.get("true_targets", [])]
        try:
            atomic_write_json(Path(self.out) / PROGRESS_FILE,
                              episode_summary(self.meta, partial, truth, self.latest_targ_LOC()))
        except OSError as exc:  # only a fallback for a fault: the episode and its summary do not depend on it
            rospy.logwarn(f"iris_follow_targets: cannot write {PROGRESS_FILE}: {exc}")

    def fallbacks(self, last: Dict[str, Any]) -> Dict[str, int]:
        """Every fallback so far: the control node's (in its last status: bounded waits, failed frames, parameter
        reads the server did not answer), the simulator's lockstep gate (its ~lockstep_timeouts and, pipelined,
        ~gate_call_timeouts parameters), this
        node's wait for the last debug message and its own parameter reads the server did not answer."""
        counts = {"pose_wait": 0, "action_wait": 0}
        counts.update({k: int(v) for k, v in (last.get("fallbacks") or {}).items()})
        # the control node's parameter reads answered from the yaml, and this node's own
        counts["param_server"] = counts.get("param_server", 0) + params.unreachable_read_count()
        counts["lockstep_gate"] = self.lockstep_timeouts()
        counts["gate_call"] = self.gate_call_timeouts()
        counts["debug_wait"] = self.debug_timeouts
        return counts

    def final_targ_LOC(self, t: float) -> np.ndarray:
        """targ_LOC of the control node's debug message of the frame at sim time ``t`` (the last status's): the
        debug goes out after the statuses of its frame, so wait for it (bounded; a timeout is counted)."""
        deadline = time.monotonic() + DEBUG_WAIT_S
        with self.cond:
            while (self.last_debug is None or self.last_debug.get("t", -1.0) < t - 1e-6) and not rospy.is_shutdown():
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    self.debug_timeouts += 1
                    rospy.logwarn(f"iris_follow_targets: no debug message of t={t:.2f} within {DEBUG_WAIT_S} s; "
                                  "the summary uses the latest targ_LOC")
                    break
                self.cond.wait(remaining)
            return self.latest_targ_LOC()  # under the same hold of the lock: the message waited for

    def latest_targ_LOC(self) -> np.ndarray:
        """targ_LOC of the latest debug message (empty rows before the first); self.cond is re-entrant."""
        with self.cond:
            debug = self.last_debug
        return np.asarray(debug["targ_LOC"]) if debug else np.zeros((protocol.N_TARGETS, 2))

    def true_cubes(self, reset: Dict[str, Any]) -> List[Tuple[float, float]]:
        """The cubes where the simulator has them now (Gazebo get_model_state), else where the reset put them."""
        truth = []
        for i, xy in enumerate(reset.get("true_targets", [])):
            position = model_position(f"target_{i}", SERVICE_TIMEOUT_S, self.map_origin())
            truth.append(position[:2] if position is not None else tuple(xy))
        return truth

    def map_origin(self) -> Tuple[float, float, float]:
        """The map frame's origin in the world (Gazebo's model poses are in the world), looked up once."""
        if self._origin is None:
            map_frame = VehicleNames.from_params(rospy.get_param).map_frame
            self._origin = map_origin_or_world(map_frame, TF_WAIT_S, "iris_follow_targets")
        return self._origin

    def run(self) -> List[Dict[str, Any]]:
        """Every episode's summary, in order."""
        results = []
        for ep in range(self.episodes):
            s = self.run_episode()
            s["episode"] = ep
            results.append(s)
            rospy.loginfo("iris_follow_targets: episode %d: success=%s reached=%d time=%s s loc.err=%s",
                          ep, s["success"], s["targets_reached"], s["mission_time_s"],
                          s["localization_error_m"]["mean"])
        return results


def main() -> None:
    """Entry point of scripts/iris_follow_targets.py."""
    rospy.init_node("iris_follow_targets")
    try:
        node = FollowTargets()
    except (ValueError, FileNotFoundError) as exc:
        rospy.logfatal(f"iris_follow_targets: {exc}")
        raise SystemExit(2)
    try:
        results = node.run()
    except rospy.ROSInterruptException:
        return  # shut down mid-mission (a required node died): agri_uav/mission.py writes the summary with the reason
    try:
        write_summary(node.out, results)
    except OSError as exc:  # OUT full or read-only: agri_uav/mission.py reports this line as the fault
        rospy.logfatal(f"iris_follow_targets: cannot write the summary: {exc}")
        raise SystemExit(1)
    rospy.signal_shutdown("episodes finished")
