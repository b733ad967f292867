"""Node ``iris_follow_targets`` (scripts/iris_follow_targets.py): a policy flies episodes through the control node.

Runs episodes against actuate_RL_choice: reset (100), scan (101), then one action per step chosen by the policy
(default ``nearest``, the deterministic policy of thesis 5.3; also optimal, rl, dqn_thesis of
:mod:`drone_ml_main.rl.policies`) until the episode ends. When no target not yet reached is known (targ_LOC), the
UAV scans again instead (at most ~max_rescans times). After the last episode it writes OUT/summary.json
(:mod:`drone_ml_main.results.summary`) and exits, which ends a ``roslaunch`` whose node is ``required``.

ROS params (private): ~policy (nearest), ~episodes (1), ~max_steps (nst_eval, 10: thesis table 5.5 evaluation),
~max_rescans (3), ~out (folder, "" = no file), ~scenario, ~seed, ~noise_sigma (for the summary only),
~gps_noise_sigma (likewise), ~status_timeout (s wall per action, 600).
Topics: RL_choice (out, Int32), RL_episode_status and BGRcam_state_env_topic (in), actuate_RL_choice/debug (in:
the final targ_LOC). Service: /gazebo/get_model_state (true cube positions, for the summary).
"""
from __future__ import annotations

import json
import threading
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import rospy
from std_msgs.msg import Float32MultiArray, Int32, String

from drone_ml_main import protocol
from drone_ml_main.control.commander import GAZEBO_GET_MODEL_STATE, model_position
from drone_ml_main.results.summary import EpisodeRecord, episode_summary, write_summary
from drone_ml_main.rl.policies import make_policy
from drone_ml_main.rl.rewards import known_open_targets


NO_KNOWN_TARGET = "no_known_target"  # done_reason of the node's own: the rescans found nothing more to fly to
SERVICE_TIMEOUT_S = 60.0  # wall s for get_model_state to come up and to answer
DEBUG_WAIT_S = 10.0  # wall s to wait for the debug message of the last status's frame
TARGET_ANSWERS = (protocol.RESULT_REACHED, protocol.RESULT_ALREADY_REACHED, protocol.RESULT_UNKNOWN_TARGET)


class FollowTargets:
    """The policy node (see the module docstring)."""

    def __init__(self) -> None:
        gp = rospy.get_param
        self.policy_name = str(gp("~policy", "nearest"))
        self.policy = make_policy(self.policy_name)
        self.episodes = int(gp("~episodes", 1))
        self.max_steps = int(gp("~max_steps", 10))
        self.max_rescans = int(gp("~max_rescans", 3))
        self.out = str(gp("~out", ""))
        self.status_timeout = float(gp("~status_timeout", 600.0))
        self.meta = {"scenario": str(gp("~scenario", "vineyard_row")), "policy": self.policy_name,
                     "seed": int(gp("~seed", 0)), "noise_sigma": float(gp("~noise_sigma", 0.0)),
                     "gps_noise_sigma": float(gp("~gps_noise_sigma", 0.0))}
        self.cond = threading.Condition()
        self.statuses: List[Dict[str, Any]] = []
        self.state_cam = np.zeros((6, 2))
        self.last_debug: Optional[Dict[str, Any]] = None
        self.debug_timeouts = 0
        # latched: an action published while the control node's subscription is still connecting is not lost
        self.pub = rospy.Publisher(protocol.ACTION_TOPIC, Int32, queue_size=10, latch=True)
        rospy.Subscriber(protocol.STATUS_TOPIC, String, self._on_status, queue_size=50)
        rospy.Subscriber(protocol.STATE_TOPIC, Float32MultiArray, self._on_state, queue_size=10)
        rospy.Subscriber(protocol.DEBUG_TOPIC, String, self._on_debug, queue_size=10)
        rospy.wait_for_service(GAZEBO_GET_MODEL_STATE, timeout=SERVICE_TIMEOUT_S)

    def _on_status(self, msg: String) -> None:
        status = json.loads(msg.data)
        with self.cond:
            if "state_cam" in status:
                self.state_cam = np.asarray(status["state_cam"], dtype=float).reshape(6, 2)
            self.statuses.append(status)
            self.cond.notify_all()

    def _on_state(self, msg: Float32MultiArray) -> None:
        self.state_cam = np.asarray(msg.data, dtype=float).reshape(6, 2)

    def _on_debug(self, msg: String) -> None:
        with self.cond:
            self.last_debug = json.loads(msg.data)
            self.cond.notify_all()

    def act(self, action: int, wait_for: Sequence[str]) -> Dict[str, Any]:
        """Publish an action and wait for the status answering it (one of wait_for, or episode_done)."""
        with self.cond:
            n0 = len(self.statuses)
        while self.pub.get_num_connections() == 0 and not rospy.is_shutdown():
            time.sleep(0.05)
        self.pub.publish(Int32(data=action))
        deadline = time.monotonic() + self.status_timeout
        with self.cond:
            while not rospy.is_shutdown():
                for s in self.statuses[n0:]:
                    if s["result"] in wait_for or s["result"] == protocol.RESULT_EPISODE_DONE:
                        return s
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    raise TimeoutError(f"no answer to action {action} within {self.status_timeout:.0f} s")
                self.cond.wait(remaining)
        raise rospy.ROSInterruptException("shutdown")

    def run_episode(self) -> Dict[str, Any]:
        """Reset, scan, then the policy's choices until the episode ends (or max_steps); its summary."""
        wall0 = time.monotonic()
        record = EpisodeRecord(reset=self.act(protocol.ACTION_RESET, (protocol.RESULT_RESET_DONE,)))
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
                elif record.last["result"] == protocol.RESULT_ALREADY_REACHED:
                    record.revisits += 1
            record.done_reason = record.last.get("done_reason")
        record.wall_s = time.monotonic() - wall0
        truth = self.true_cubes(record.reset)
        summary = episode_summary(self.meta, record, truth, self.final_targ_LOC(record.last.get("t", 0.0)))
        if self.debug_timeouts:
            summary["debug_wait_timeouts"] = self.debug_timeouts
        return summary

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
            debug = self.last_debug
        return np.asarray(debug["targ_LOC"]) if debug else np.zeros((protocol.N_TARGETS, 2))

    def true_cubes(self, reset: Dict[str, Any]) -> List[Tuple[float, float]]:
        """The cubes where the simulator has them now (Gazebo get_model_state), else where the reset put them."""
        truth = []
        for i, xy in enumerate(reset.get("true_targets", [])):
            position = model_position(f"target_{i}", SERVICE_TIMEOUT_S)
            truth.append(position[:2] if position is not None else tuple(xy))
        return truth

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
    results = node.run()
    write_summary(node.out, results)
    rospy.signal_shutdown("episodes finished")
