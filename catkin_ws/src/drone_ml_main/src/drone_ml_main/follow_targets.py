"""The deterministic policy of thesis 5.3 (scripts/iris_follow_targets.py) and the mission summary.

Runs episodes against the control node (actuate_RL_choice): reset (100), scan (101), then one action per step,
chosen by the policy (default ``nearest``: the nearest target not yet reached, thesis 5.3), until the episode
ends. A target that is not in targ_LOC yet cannot be chosen; when none is known the UAV scans again (at most
~max_rescans times). After the last episode it writes OUT/summary.json (one episode: its summary; several: a
list plus the aggregate) and exits, which ends a ``roslaunch`` whose node is ``required``.

ROS params (private): ~policy (nearest), ~episodes (1), ~max_steps (nst_eval, 10: thesis table 5.5 evaluation),
~max_rescans (3), ~out (folder, "" = no file), ~scenario, ~seed, ~noise_sigma (for the summary only),
~gps_noise_sigma (likewise), ~status_timeout (s wall per action, 600).
Topics: RL_choice (out, Int32), RL_episode_status and BGRcam_state_env_topic (in), actuate_RL_choice/debug (in:
the final targ_LOC), /gazebo/get_model_state (true cube positions).
"""
from __future__ import annotations

import itertools
import json
import math
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np
import rospy
from gazebo_msgs.srv import GetModelState
from std_msgs.msg import Float32MultiArray, Int32, String

from drone_ml_main.guidance import nearest_target

Policy = Callable[[np.ndarray], int]


def nearest_policy(state_cam: np.ndarray) -> int:
    """Thesis 5.3 on a 6 x 2 state_cam (row 5 = UAV x, y)."""
    return nearest_target(state_cam, state_cam[-1])


def make_named_policy(name: str) -> Policy:
    """A policy by name: nearest here; optimal, rl, dqn_thesis from drone_ml_main.rl_policies when installed."""
    if name == "nearest":
        return nearest_policy
    try:
        from drone_ml_main import rl_policies
    except ImportError as exc:
        raise ValueError(f"policy '{name}' needs drone_ml_main.rl_policies: {exc}") from exc
    policy = rl_policies.make_policy(name)

    def act(state_cam: np.ndarray) -> int:
        return int(policy.act(np.asarray(state_cam, dtype=np.float32).ravel()))

    return act


def match_one_to_one(estimated: Sequence[Sequence[float]], true: Sequence[Sequence[float]]) -> List[int]:
    """For each true target, the index of its estimate minimising the total distance (all permutations; n <= 5).

    Estimates that are empty ([0, 0]) are still matched (they count as a large error), so a target never
    located shows up in the error figures instead of disappearing from them.
    """
    est = np.asarray(estimated, dtype=float).reshape(-1, 2)
    tru = np.asarray(true, dtype=float).reshape(-1, 2)
    best, best_cost = list(range(len(tru))), math.inf
    for perm in itertools.permutations(range(len(est)), len(tru)):
        cost = float(sum(np.hypot(*(est[j] - tru[i])) for i, j in enumerate(perm)))
        if cost < best_cost:
            best, best_cost = list(perm), cost
    return best


class FollowTargets:
    def __init__(self) -> None:
        gp = rospy.get_param
        self.policy_name = str(gp("~policy", "nearest"))
        self.policy = make_named_policy(self.policy_name)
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
        # latched: an action published while the control node's subscription is still connecting is not lost
        self.pub = rospy.Publisher("RL_choice", Int32, queue_size=10, latch=True)
        rospy.Subscriber("RL_episode_status", String, self._on_status, queue_size=50)
        rospy.Subscriber("BGRcam_state_env_topic", Float32MultiArray, self._on_state, queue_size=10)
        rospy.Subscriber("actuate_RL_choice/debug", String, self._on_debug, queue_size=10)
        rospy.wait_for_service("/gazebo/get_model_state", timeout=60.0)
        self.get_model = rospy.ServiceProxy("/gazebo/get_model_state", GetModelState)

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
        self.last_debug = json.loads(msg.data)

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
                    if s["result"] in wait_for or s["result"] == "episode_done":
                        return s
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    raise TimeoutError(f"no answer to action {action} within {self.status_timeout:.0f} s")
                self.cond.wait(remaining)
        raise rospy.ROSInterruptException("shutdown")

    def run_episode(self) -> Dict[str, Any]:
        wall0 = time.monotonic()
        reset = self.act(100, ("reset_done",))
        t_reset = reset["t"]
        scan = self.act(101, ("scan_done",))
        reached: List[Dict[str, Any]] = []
        steps = rescans = revisits = 0
        done_reason = scan.get("done_reason")
        last = scan
        while done_reason is None and steps < self.max_steps:
            action = self.policy(self.state_cam)
            if action < 0 or action > 4:
                if rescans >= self.max_rescans:
                    done_reason = "no_known_target"
                    break
                rescans += 1
                last = self.act(101, ("scan_done",))
                done_reason = last.get("done_reason")
                continue
            steps += 1
            last = self.act(action, ("reached", "already_reached", "unknown_target"))
            if last["result"] == "reached":
                reached.append(last)
            elif last["result"] == "already_reached":
                revisits += 1
            done_reason = last.get("done_reason")
        wall = time.monotonic() - wall0
        return self.summarise(reset, reached, last, done_reason, revisits, rescans, steps, wall, t_reset)

    def summarise(self, reset: Dict[str, Any], reached: List[Dict[str, Any]], last: Dict[str, Any],
                  done_reason: Optional[str], revisits: int, rescans: int, steps: int, wall: float,
                  t_reset: float) -> Dict[str, Any]:
        true_xy = [tuple(p) for p in reset.get("true_targets", [])]
        truth = []
        for i in range(len(true_xy)):
            s = self.get_model(model_name=f"target_{i}", relative_entity_name="map")
            truth.append((s.pose.position.x, s.pose.position.y) if s.success else true_xy[i])
        targ_LOC = np.asarray(self.last_debug["targ_LOC"]) if self.last_debug else np.zeros((5, 2))
        match = match_one_to_one(targ_LOC, truth) if truth else []
        errors = [float(np.hypot(*(targ_LOC[j] - np.asarray(truth[i])))) for i, j in enumerate(match)]
        per_target = []
        for i, j in enumerate(match):
            hit = None
            for r in reached:
                # the reach event over this true cube: where the UAV truly was when it declared it reached (with
                # GPS noise the estimated target_xy is in the FCU's drifted frame, up to metres off); else its target
                where = r.get("uav_true_xy") or r.get("target_xy")
                if where and math.hypot(where[0] - truth[i][0], where[1] - truth[i][1]) < 2.0:
                    hit = r
                    break
            entry = {"true_xy": [round(c, 3) for c in truth[i]], "estimated_xy": [round(float(c), 3) for c in targ_LOC[j]],
                     "reached_at_s": round(hit["t_episode"], 2) if hit else None, "reach_error_m": None}
            if hit and hit.get("uav_true_xy"):
                entry["reach_error_m"] = round(math.hypot(hit["uav_true_xy"][0] - truth[i][0],
                                                          hit["uav_true_xy"][1] - truth[i][1]), 3)
            per_target.append(entry)
        n_reached = sum(1 for e in per_target if e["reached_at_s"] is not None)
        success = done_reason == "all_target_reached" and n_reached == len(truth) == 5 and revisits == 0
        t_end = last.get("t", t_reset)
        summary = dict(self.meta)
        summary.update({
            "success": bool(success), "targets_reached": n_reached, "done_reason": done_reason,
            "mission_time_s": round(reached[-1]["t_episode"], 2) if reached else None,
            "localization_error_m": {"mean": round(float(np.mean(errors)), 3) if errors else None,
                                     "max": round(float(np.max(errors)), 3) if errors else None},
            "per_target": per_target, "revisits": revisits, "rescans": rescans, "steps": steps,
            "real_time_factor": round((t_end - t_reset) / wall, 2) if wall > 0 else None,
            "wall_time_s": round(wall, 1)})
        return summary

    def run(self) -> List[Dict[str, Any]]:
        results = []
        for ep in range(self.episodes):
            s = self.run_episode()
            s["episode"] = ep
            results.append(s)
            rospy.loginfo("iris_follow_targets: episode %d: success=%s reached=%d time=%s s loc.err=%s",
                          ep, s["success"], s["targets_reached"], s["mission_time_s"],
                          s["localization_error_m"]["mean"])
        return results


def write_summary(out: str, results: List[Dict[str, Any]]) -> None:
    if not out:
        return
    Path(out).mkdir(parents=True, exist_ok=True)
    body: Any = results[0] if len(results) == 1 else {
        "episodes": results, "success_rate": float(np.mean([r["success"] for r in results]))}
    tmp = Path(out) / "summary.json.tmp"
    tmp.write_text(json.dumps(body, indent=2))
    tmp.replace(Path(out) / "summary.json")


def main() -> None:
    """Entry point of scripts/iris_follow_targets.py."""
    rospy.init_node("iris_follow_targets")
    try:
        node = FollowTargets()
    except ValueError as exc:
        rospy.logfatal(f"iris_follow_targets: {exc}")
        raise SystemExit(2)
    results = node.run()
    write_summary(node.out, results)
    rospy.signal_shutdown("episodes finished")
