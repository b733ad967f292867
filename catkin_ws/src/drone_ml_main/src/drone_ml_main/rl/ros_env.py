"""RosTargetEnv: the target-order task of thesis 5.2 played in the ROS simulation through actuate_RL_choice.py.

Message interface of the control node (thesis 5.2.3, figure 4.1):

- ``RL_choice`` (std_msgs/Int32), published here: 0..4 = reach that targ_LOC row, 100 = reset the episode (targets
  moved, UAV back to start_point), 101 = scan (right, left, back; targ_LOC pre-initialised, thesis 6.3.1);
- ``BGRcam_state_env_topic`` (std_msgs/Float32MultiArray, 12 floats), subscribed: the flattened state_cam;
- ``RL_episode_status`` (drone_ml_main/EpisodeStatus), subscribed: seq (one more per completed action), action,
  result (reached | already_reached | unknown_target | episode_done | reset_done | scan_done), t_episode (sim s
  since the end of the scan), targets_reached, done_reason (a table 5.3 check, "" none); other fields are ignored.
  The node may end an episode on its own (time_is_up in flight, out of bounds, ...) with an ``episode_done`` of
  action -1: that answers the pending step, or the next one at once.

reset = publish 100 and wait for ``reset_done``, then 101 and wait for ``scan_done``; step = publish the action and
wait for the status with a new seq; an ``unknown_target`` answer (empty targ_LOC row) scores 0. Every step's
``info`` also scores it on the thesis's clock, from the reset_done status's ``t`` (``episode_time_thesis_clock_s``,
``reward_thesis_clock``: the scan counts), whatever clock the control node runs its episode on. Every wait is
bounded by a wall-clock timeout and fails with :class:`ControlNodeTimeout` naming the topic and action. The reward
comes from the status through the same
:mod:`drone_ml_main.rl.rewards` functions as the fast environment; the observation is the latest state_cam that
agrees with the status (as many reached rows as ``targets_reached``).

The node is reached through a :class:`ControlNodeLink` (thread-safe mailbox). :func:`connect_rospy` wires one to
rospy publishers and subscribers; tests inject fake publisher / subscriber factories or drive the link directly,
so no ROS master is needed. The layout belongs to the control node; every reset names it through the link's
scenario-seed setter (:func:`connect_rospy`: the ROS parameter ``mission/RL_scenario_seed``) before action 100: the seed
given to ``reset(seed=...)`` (how rl.evaluate gives every policy the same episodes), else one drawn from the
environment's ``np_random`` (training: a new layout every episode, as the fast environment draws one). The reset's
info carries it as ``scenario_seed``.
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Collection, Dict, List, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from drone_ml_main import params as _params
from drone_ml_main import protocol
from drone_ml_main.rl import rewards as rw


LOG = logging.getLogger(__name__)

class ControlNodeError(RuntimeError):
    """The control node answered something the protocol does not allow here."""


class ControlNodeTimeout(TimeoutError):
    """No answer from the control node within the wall-clock timeout."""


@dataclass(frozen=True)
class EpisodeStatus:
    """One ``RL_episode_status`` message (see the module docstring); t_episode in sim s."""

    seq: int
    action: int
    result: str
    t_episode: float
    targets_reached: int
    done_reason: Optional[str]
    t: float = 0.0  # s sim, when the status was sent

    @classmethod
    def from_msg(cls, msg: Any) -> "EpisodeStatus":
        """The status of a drone_ml_main/EpisodeStatus message; ValueError naming the problem for a result or a
        done_reason the protocol does not know."""
        status = cls(seq=int(msg.seq), action=int(msg.action), result=str(msg.result),
                     t_episode=float(msg.t_episode), targets_reached=int(msg.targets_reached),
                     done_reason=str(msg.done_reason) or None, t=float(msg.t))
        if status.result not in protocol.RESULTS:
            raise ValueError(f"{protocol.STATUS_TOPIC}: unknown result {status.result!r}; valid: "
                             f"{', '.join(protocol.RESULTS)}")
        if status.done_reason is not None and status.done_reason not in protocol.DONE_REASONS:
            raise ValueError(f"{protocol.STATUS_TOPIC}: unknown done_reason {status.done_reason!r}; valid: "
                             f"{', '.join(protocol.DONE_REASONS)}")
        return status

    def to_msg(self) -> Any:
        """This status as a drone_ml_main/EpisodeStatus message (the fields it has; the others their defaults)."""
        from drone_ml_main.msg import EpisodeStatus as EpisodeStatusMsg

        return EpisodeStatusMsg(seq=self.seq, action=self.action, result=self.result, t=self.t,
                                t_episode=self.t_episode, targets_reached=self.targets_reached,
                                done_reason=self.done_reason or "")


class ControlNodeLink:
    """Thread-safe mailbox between the environment and the control node's three topics.

    ``publish_action(action)`` sends one RL_choice. Subscriber callbacks (any thread) feed :meth:`on_state` (the
    12 floats of a BGRcam_state_env_topic message) and :meth:`on_status` (an RL_episode_status message).
    ``close`` (optional) is called by :meth:`close` to unregister subscribers. ``set_scenario_seed`` (optional)
    hands the seed of the next scenario to the control node before a reset.
    """

    def __init__(self, publish_action: Callable[[int], None], close: Optional[Callable[[], None]] = None,
                 set_scenario_seed: Optional[Callable[[int], None]] = None) -> None:
        self._publish = publish_action
        self._close = close
        self.set_scenario_seed = set_scenario_seed
        self._cond = threading.Condition(threading.RLock())
        self._state: Optional[np.ndarray] = None
        self._state_count = 0
        self._statuses: List[Tuple[int, EpisodeStatus]] = []  # (arrival index, status), the recent ones
        self._status_count = 0
        self._consumed = 0  # arrival index of the last status returned by request

    # --- subscriber side ------------------------------------------------------------------------------------

    def on_state(self, data: Any) -> None:
        """Store a state_cam message (12 floats); malformed messages are logged and dropped."""
        try:
            obs = rw.observation_from_state_cam(data)
        except ValueError as exc:
            LOG.warning("%s: dropped message: %s", protocol.STATE_TOPIC, exc)
            return
        with self._cond:
            self._state = obs
            self._state_count += 1
            self._cond.notify_all()

    def on_status(self, msg: Any) -> None:
        """Store an episode status (a drone_ml_main/EpisodeStatus message); one the protocol does not allow is
        logged and dropped."""
        try:
            status = EpisodeStatus.from_msg(msg)
        except ValueError as exc:
            LOG.warning("%s", exc)
            return
        with self._cond:
            self._status_count += 1
            self._statuses.append((self._status_count, status))
            del self._statuses[:-64]  # only recent statuses matter
            self._cond.notify_all()

    # --- environment side -----------------------------------------------------------------------------------

    def request(self, action: int, expected: Collection[str], timeout_s: float,
                episode_end: bool = False) -> EpisodeStatus:
        """Publish ``action`` on RL_choice and return the first status answering it with a new seq.

        Statuses of other actions (late answers to an earlier request, latched repeats) are skipped. With
        ``episode_end`` an ``episode_done`` status of any action (the node ends an episode on its own, e.g.
        time_is_up in flight, with action -1) answers too, and one that arrived since the last answer is returned
        at once without publishing. ControlNodeTimeout after ``timeout_s`` wall s; ControlNodeError when the
        result is not in ``expected``.
        """
        with self._cond:
            if episode_end:
                for index, status in self._statuses:
                    if index > self._consumed and status.result == protocol.RESULT_EPISODE_DONE:
                        return self._consume(index, status, action, expected)
            seen = self._status_count
            seq0 = self._statuses[-1][1].seq if self._statuses else None
        self._publish(int(action))
        deadline = time.monotonic() + float(timeout_s)
        with self._cond:
            while True:
                new = [(index, status) for index, status in self._statuses if index > seen]
                seen = self._status_count
                for index, status in new:
                    answers = status.action == int(action) and status.seq != seq0
                    ends = episode_end and status.result == protocol.RESULT_EPISODE_DONE
                    if answers or ends:
                        return self._consume(index, status, action, expected)
                    LOG.info("%s: skipped status of another request: %s", protocol.STATUS_TOPIC, status)
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    raise ControlNodeTimeout(
                        f"no {protocol.STATUS_TOPIC} answer to action {action} on {protocol.ACTION_TOPIC} within "
                        f"{timeout_s:.1f} s (wall); is actuate_RL_choice.py running and connected?")
                self._cond.wait(remaining)

    def _consume(self, index: int, status: EpisodeStatus, action: int, expected: Collection[str]) -> EpisodeStatus:
        self._consumed = index
        if status.result not in expected:
            raise ControlNodeError(f"action {action}: control node answered {status.result!r} "
                                   f"(expected {' or '.join(sorted(expected))}): {status}")
        return status

    def wait_state(self, predicate: Callable[[np.ndarray], bool], timeout_s: float,
                   require: bool = False) -> np.ndarray:
        """The latest state satisfying ``predicate``, waiting up to ``timeout_s`` wall s for one.

        When none arrives in time: ControlNodeTimeout if ``require`` or no state was ever received, else the
        latest state (logged as a warning).
        """
        deadline = time.monotonic() + float(timeout_s)
        with self._cond:
            while True:
                if self._state is not None and predicate(self._state):
                    return self._state.copy()
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    if self._state is None or require:
                        raise ControlNodeTimeout(f"no suitable {protocol.STATE_TOPIC} message within {timeout_s:.1f} s "
                                                 f"(wall); is actuate_RL_choice.py publishing state_cam?")
                    LOG.warning("%s: no state consistent with the last status within %.1f s, using the latest",
                                protocol.STATE_TOPIC, timeout_s)
                    return self._state.copy()
                self._cond.wait(remaining)

    def close(self) -> None:
        """Unregister the subscribers (when the link was built with a ``close`` callable)."""
        if self._close is not None:
            self._close()
            self._close = None


def connect_rospy(action_topic: str = protocol.ACTION_TOPIC, state_topic: str = protocol.STATE_TOPIC,
                  status_topic: str = protocol.STATUS_TOPIC,
                  node_name: str = "start_RL_learning", connect_timeout_s: float = 30.0,
                  publisher_factory: Optional[Callable[..., Any]] = None,
                  subscriber_factory: Optional[Callable[..., Any]] = None,
                  scenario_seed_param: Optional[str] = _params.mission_name(protocol.SCENARIO_SEED_PARAM),
                  param_setter: Optional[Callable[[str, Any], None]] = None) -> ControlNodeLink:
    """A :class:`ControlNodeLink` on rospy topics (std_msgs Int32 / Float32MultiArray, drone_ml_main/EpisodeStatus).

    With the default factories (rospy.Publisher / rospy.Subscriber) the node ``node_name`` is initialised when
    rospy is not yet. Before the first action the publisher waits up to ``connect_timeout_s`` wall s for a
    subscriber (the control node), so the first RL_choice is not lost. ``scenario_seed_param`` (None: never set)
    is the parameter :meth:`RosTargetEnv.reset` sets to its seed, through ``param_setter`` (default rospy.set_param).
    """
    import rospy
    from std_msgs.msg import Float32MultiArray, Int32

    from drone_ml_main.msg import EpisodeStatus as EpisodeStatusMsg

    if publisher_factory is None and subscriber_factory is None and not rospy.core.is_initialized():
        # Ctrl-C stays a KeyboardInterrupt (not rospy's shutdown): rl.train checkpoints the run on it
        rospy.init_node(node_name, anonymous=False, disable_signals=True)
    make_pub = publisher_factory if publisher_factory is not None else rospy.Publisher
    make_sub = subscriber_factory if subscriber_factory is not None else rospy.Subscriber
    publisher = make_pub(action_topic, Int32, queue_size=10)
    connected = threading.Event()

    def publish(action: int) -> None:
        if not connected.is_set():
            deadline = time.monotonic() + connect_timeout_s
            count = getattr(publisher, "get_num_connections", None)
            while count is not None and count() == 0:
                if time.monotonic() > deadline:
                    raise ControlNodeTimeout(f"nobody subscribes to {action_topic} after {connect_timeout_s:.1f} s "
                                             f"(wall); start actuate_RL_choice.py")
                time.sleep(0.05)
            connected.set()
        publisher.publish(Int32(data=int(action)))

    subscribers: List[Any] = []

    def close() -> None:
        for sub in subscribers:
            unregister = getattr(sub, "unregister", None)
            if unregister is not None:
                unregister()

    setter = param_setter if param_setter is not None else rospy.set_param
    seed_setter = None if scenario_seed_param is None else (lambda seed: setter(scenario_seed_param, int(seed)))
    link = ControlNodeLink(publish, close, seed_setter)
    subscribers.append(make_sub(state_topic, Float32MultiArray, lambda msg: link.on_state(list(msg.data)),
                                queue_size=10))
    subscribers.append(make_sub(status_topic, EpisodeStatusMsg, link.on_status, queue_size=10))
    return link


def env_in_master(master_uri: str, nsteps: Optional[int] = None) -> "RosTargetEnv":
    """A RosTargetEnv on the simulator whose ROS master is ``master_uri``, for a process of its own (one
    SubprocVecEnv worker per simulator: rospy holds one master per process, read at init_node)."""
    import os

    import rospy

    if rospy.core.is_initialized():
        if os.environ.get("ROS_MASTER_URI") != master_uri:
            raise RuntimeError(f"this process's rospy node is on {os.environ.get('ROS_MASTER_URI')}, not "
                               f"{master_uri}: build each simulator's environment in a process of its own")
    else:
        os.environ["ROS_MASTER_URI"] = master_uri
        rospy.init_node("start_RL_learning", anonymous=True, disable_signals=True)
    return RosTargetEnv(nsteps=nsteps)


def simulator_lockstep_pipeline(master_uri: Optional[str] = None) -> Optional[bool]:
    """The simulator's ~lockstep_pipeline (each setpoint one gated frame late) on the master ``master_uri`` (None:
    this process's, ROS_MASTER_URI); None when no simulator parameter says (another simulator, no master). Needs
    no rospy node, so a trainer can ask each of its simulators' masters."""
    import rosgraph

    try:
        value = rosgraph.Master("/rl_env", master_uri=master_uri).getParam(
            f"/{protocol.SIMULATOR_NODE}/lockstep_pipeline")
    except (rosgraph.MasterError, OSError):  # not set, or no master answers
        return None
    return bool(value)


def _is_scanned_state(obs: np.ndarray) -> bool:
    """A state_cam after the scan: every targ_LOC row filled (not [0, 0]) and none flagged reached."""
    rows = obs.reshape(protocol.N_TARGETS + 1, 2)[: protocol.N_TARGETS]
    empty = (rows[:, 0] == 0.0) & (rows[:, 1] == 0.0)
    return not empty.any() and not rw.reached_from_observation(obs).any()


class RosTargetEnv(gym.Env):
    """Target-order environment over the ROS control node (see the module docstring).

    link: the control node connection (default: :func:`connect_rospy` on the thesis topics).
    nsteps: maximum steps per episode (default table 5.5 nsteps = 30; nst_eval = 10 to evaluate).
    step_timeout_s / reset_timeout_s: wall s to wait for a step's / the reset's and the scan's status.
    state_timeout_s: wall s to wait for a state_cam that agrees with a status.
    ``lockstep_pipeline``: whether the simulator behind the control node runs pipelined lockstep (None: not known;
    :func:`simulator_lockstep_pipeline` reads it), for the documents that report what this environment played.
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(self, link: Optional[ControlNodeLink] = None, nsteps: Optional[int] = None,
                 params: Optional[Dict[str, Any]] = None, step_timeout_s: float = 300.0,
                 reset_timeout_s: float = 600.0, state_timeout_s: float = 5.0) -> None:
        super().__init__()
        self.nsteps = int(nsteps) if nsteps is not None else _params.get_int("nsteps", params)
        if self.nsteps < 1:
            raise ValueError(f"nsteps must be >= 1, got {self.nsteps}")
        for name, value in (("step_timeout_s", step_timeout_s), ("reset_timeout_s", reset_timeout_s),
                            ("state_timeout_s", state_timeout_s)):
            if not value > 0.0:
                raise ValueError(f"{name} must be positive, got {value}")
        self.rules = rw.EpisodeRules.from_params(params)
        self.step_timeout_s = float(step_timeout_s)
        self.reset_timeout_s = float(reset_timeout_s)
        self.state_timeout_s = float(state_timeout_s)
        self.observation_space = rw.observation_space()
        self.action_space = spaces.Discrete(protocol.N_TARGETS)
        self.link = link if link is not None else connect_rospy()
        self.lockstep_pipeline: Optional[bool] = None
        self._obs = np.zeros(rw.OBS_SIZE, dtype=np.float32)
        self._targets_reached = 0
        self._steps = 0
        self._revisits = 0
        self._reset_once = False
        self._t_reset = 0.0  # s sim of the reset_done status: where the thesis's clock starts

    def action_masks(self) -> np.ndarray:
        """(5,) bool: True for the targets not yet reached in the latest observation (MaskablePPO)."""
        return rw.action_mask(self._obs)

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Action 100 (wait for reset_done), then 101 (wait for scan_done); the observation after the scan.

        The observation is the first state_cam with targ_LOC filled and nothing reached (the latest one, with a
        logged warning, when none arrives within state_timeout_s).
        """
        super().reset(seed=seed)
        # Every reset names its layout: the given seed (rl.evaluate: the same episodes for every policy), else one
        # drawn from np_random as the fast environment draws its own (a training run's layouts all differ; left
        # unset, the control node would keep the last one named: the whole run on one layout)
        scenario_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2 ** 31 - 1))
        if self.link.set_scenario_seed is not None:
            self.link.set_scenario_seed(scenario_seed)
        reset_status = self.link.request(protocol.ACTION_RESET, {protocol.RESULT_RESET_DONE}, self.reset_timeout_s)
        scan_status = self.link.request(protocol.ACTION_SCAN, {protocol.RESULT_SCAN_DONE}, self.reset_timeout_s)
        self._obs = self.link.wait_state(_is_scanned_state, self.state_timeout_s)
        self._targets_reached = 0
        self._steps = 0
        self._revisits = 0
        self._reset_once = True
        self._t_reset = reset_status.t
        return self._obs.copy(), {"reset_seq": reset_status.seq, "scan_seq": scan_status.seq,
                                  "t_episode": scan_status.t_episode, "scenario_seed": scenario_seed}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        """Publish ``action`` (0..4), wait for its status, score it with rl.rewards (table 5.4)."""
        if not self._reset_once:
            raise RuntimeError("RosTargetEnv.step() called before reset()")
        a = int(action)
        if not 0 <= a < protocol.N_TARGETS:
            raise ValueError(f"action {action!r} out of range 0..{protocol.N_TARGETS - 1}")
        status = self.link.request(a, protocol.STEP_RESULTS, self.step_timeout_s, episode_end=True)
        if status.result == protocol.RESULT_EPISODE_DONE and status.done_reason is None:
            raise ControlNodeError(f"episode_done without a done_reason: {status}")
        self._steps += 1
        revisit = status.result == protocol.RESULT_ALREADY_REACHED
        newly_reached = status.targets_reached > self._targets_reached
        self._revisits += int(revisit)
        self._targets_reached = status.targets_reached
        reason = status.done_reason
        terminated = rw.episode_done(reason)
        truncated = (not terminated) and self._steps >= self.nsteps
        reward = rw.step_reward(self.rules, newly_reached, revisit, reason, status.t_episode)
        t_thesis = status.t - self._t_reset
        reward_thesis = rw.step_reward(self.rules, newly_reached, revisit, reason, t_thesis)
        expected_flags = status.targets_reached
        self._obs = self.link.wait_state(
            lambda obs: int(rw.reached_from_observation(obs).sum()) == expected_flags, self.state_timeout_s)
        info = {"result": status.result, "episode_time_s": status.t_episode, "targets_reached": status.targets_reached,
                "done_reason": reason, "revisit": revisit, "revisits": self._revisits,
                "is_success": reason == protocol.ALL_TARGET_REACHED, "seq": status.seq,
                "episode_time_thesis_clock_s": t_thesis, "reward_thesis_clock": float(reward_thesis)}
        return self._obs.copy(), float(reward), terminated, truncated, info

    def close(self) -> None:
        self.link.close()
        super().close()
