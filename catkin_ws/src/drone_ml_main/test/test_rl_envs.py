"""FastTargetEnv and RosTargetEnv (thesis 5.2, tables 5.3 / 5.4): check_env, spaces, resets, rewards, episode rules.

RosTargetEnv runs against FakeControlNode, an in-process stand-in for actuate_RL_choice.py that plays the episodes
in a FastTargetEnv and answers on the interface of rl.ros_env (state_cam + JSON status), either by calling the link
directly or over fake rospy publishers / subscribers with the real std_msgs types. No ROS master is needed.
"""
import json
import math
import threading
import time
import warnings
from collections import defaultdict
from typing import Any, Callable, Dict, List, Optional

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.env_checker import check_env

from drone_ml_main import protocol
from drone_ml_main.protocol import ACTION_RESET, ACTION_SCAN
from drone_ml_main.rl import rewards as rw
from drone_ml_main.rl.fast_env import ENV_ID, FastTargetEnv, make_fast_vec_env
from drone_ml_main.rl.ros_env import (ControlNodeError, ControlNodeLink, ControlNodeTimeout, EpisodeStatus,
                                      RosTargetEnv, connect_rospy)
from drone_ml_main.rl.travel_model import TravelModel
from uav_common.scenarios import TargetLimits, scenario_positions


RULES = rw.EpisodeRules.from_params()
SIMPLE_MODEL = TravelModel(t_const_s=1.0, s_per_m=0.5, s_per_rad=0.0)  # t = 1 s + d / (2 m/s)
FIXED_TARGETS = [[4.0, 0.0], [8.0, 0.0], [12.0, 0.0], [16.0, 0.0], [20.0, 0.0]]


def _strict_check_env(env: gym.Env) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True, skip_render_check=True)


# --- fake control node ------------------------------------------------------------------------------------------

class FakeControlNode:
    """actuate_RL_choice.py stand-in: 100 resets, 101 scans (targ_LOC pre-initialised), 0..4 reach targets.

    ``emit_state(list_of_12_floats)`` and ``emit_status(an EpisodeStatus message)`` deliver its messages;
    ``delay_s`` > 0 answers from a timer thread, with the status *before* the new state (the env must wait for a
    consistent state).
    ``final_result`` is the result of the step that reaches the last target ("episode_done" or "reached").
    Episodes ending for another reason are reported as "episode_done" of action ``end_action`` (the real node
    uses -1: it ends the episode on its own).
    """

    def __init__(self, emit_state: Callable[[List[float]], None], emit_status: Callable[[Any], None],
                 delay_s: float = 0.0, final_result: str = "episode_done", end_action: Optional[int] = None,
                 travel_model: TravelModel = SIMPLE_MODEL) -> None:
        self.emit_state = emit_state
        self.emit_status = emit_status
        self.delay_s = delay_s
        self.final_result = final_result
        self.end_action = end_action
        self.sim = FastTargetEnv(nsteps=10 ** 6, travel_model=travel_model)
        self.seq = 0
        self.t_reset = 0.0
        self.scenario_seed: Optional[int] = None
        self.seeds_used: List[int] = []
        self.episodes = 0
        self.actions: List[int] = []
        self._obs = np.zeros(rw.OBS_SIZE, dtype=np.float32)

    def on_action(self, action: int) -> None:
        self.actions.append(int(action))
        if self.delay_s > 0.0:
            threading.Timer(self.delay_s, self._handle, (int(action),)).start()
        else:
            self._handle(int(action))

    def _status(self, action: int, result: str, t: float, reached: int, reason: Optional[str],
                since_reset: float = 0.0) -> Any:
        """``t``: the episode clock (from the end of the scan); ``since_reset``: sim s since the reset_done."""
        self.seq += 1
        return EpisodeStatus(self.seq, action, result, t, reached, reason, t=self.t_reset + since_reset).to_msg()

    def _handle(self, action: int) -> None:
        if action == ACTION_RESET:
            seed = self.scenario_seed if self.scenario_seed is not None else 1000 + self.episodes
            self.seeds_used.append(seed)
            self.sim.reset(seed=seed)
            self.episodes += 1
            self.t_reset = 1000.0 * seed  # the sim clock runs on across episodes (by the seed: shards merge exactly)
            state = np.zeros(rw.OBS_SIZE, dtype=np.float32)  # messages reset with [0, 0] rows (thesis 6.3.1)
            status = self._status(action, "reset_done", 0.0, 0, None)
        elif action == ACTION_SCAN:
            state = rw.build_observation(self.sim.targets, np.zeros(5, bool), self.sim.start_xy)
            status = self._status(action, "scan_done", 0.0, 0, None, self.sim.travel_model.scan_time_s)
        else:
            state, _, terminated, _, info = self.sim.step(action)
            result, answered = info["result"], action
            if terminated and info["done_reason"] == protocol.ALL_TARGET_REACHED:
                result = self.final_result
            elif terminated and self.end_action is not None:
                answered = self.end_action
            status = self._status(answered, result, info["episode_time_s"], info["targets_reached"],
                                  info["done_reason"], info["episode_time_thesis_clock_s"])
        if self.delay_s > 0.0:
            self.emit_status(status)
            time.sleep(self.delay_s)
            self.emit_state(list(map(float, state)))
        else:
            self.emit_state(list(map(float, state)))
            self.emit_status(status)


def fake_link(delay_s: float = 0.0, final_result: str = "episode_done", **node_kwargs: Any) -> ControlNodeLink:
    """A ControlNodeLink wired straight to a FakeControlNode (``link.node``)."""
    holder: Dict[str, FakeControlNode] = {}
    link = ControlNodeLink(lambda a: holder["node"].on_action(a),
                           set_scenario_seed=lambda s: setattr(holder["node"], "scenario_seed", s))
    holder["node"] = FakeControlNode(link.on_state, link.on_status, delay_s, final_result, **node_kwargs)
    link.node = holder["node"]  # type: ignore[attr-defined]
    return link


class FakeBus:
    """rospy.Publisher / rospy.Subscriber look-alikes delivering messages in-process (no master)."""

    def __init__(self) -> None:
        self.callbacks: Dict[str, List[Callable[[Any], None]]] = defaultdict(list)
        self.params: Dict[str, Any] = {}

    def publisher(self, topic: str, data_class: Any, queue_size: Optional[int] = None) -> "FakeBus._Pub":
        return FakeBus._Pub(self, topic, data_class)

    def subscriber(self, topic: str, data_class: Any, callback: Callable[[Any], None],
                   queue_size: Optional[int] = None) -> "FakeBus._Sub":
        self.callbacks[topic].append(callback)
        return FakeBus._Sub(self, topic, callback)

    class _Pub:
        def __init__(self, bus: "FakeBus", topic: str, data_class: Any) -> None:
            self.bus, self.topic, self.data_class = bus, topic, data_class

        def get_num_connections(self) -> int:
            return len(self.bus.callbacks[self.topic])

        def publish(self, msg: Any) -> None:
            assert isinstance(msg, self.data_class)
            for cb in list(self.bus.callbacks[self.topic]):
                cb(msg)

    class _Sub:
        def __init__(self, bus: "FakeBus", topic: str, callback: Callable[[Any], None]) -> None:
            self.bus, self.topic, self.callback = bus, topic, callback

        def unregister(self) -> None:
            self.bus.callbacks[self.topic].remove(self.callback)


def rospy_fake_link() -> ControlNodeLink:
    """connect_rospy over a FakeBus with a FakeControlNode subscribed to RL_choice (real std_msgs messages)."""
    from std_msgs.msg import Float32MultiArray, Int32

    from drone_ml_main.msg import EpisodeStatus as EpisodeStatusMsg

    bus = FakeBus()
    state_pub = bus.publisher("BGRcam_state_env_topic", Float32MultiArray)
    status_pub = bus.publisher("RL_episode_status", EpisodeStatusMsg)
    node = FakeControlNode(lambda s: state_pub.publish(Float32MultiArray(data=s)), status_pub.publish)
    bus.subscriber("RL_choice", Int32, lambda msg: node.on_action(msg.data))
    link = connect_rospy(publisher_factory=bus.publisher, subscriber_factory=bus.subscriber,
                         param_setter=lambda name, value: (bus.params.__setitem__(name, value),
                                                           setattr(node, "scenario_seed", value)),
                         connect_timeout_s=1.0)
    link.node, link.bus = node, bus  # type: ignore[attr-defined]
    return link


# --- check_env and spaces ---------------------------------------------------------------------------------------

def test_fast_env_passes_check_env_without_warnings():
    _strict_check_env(FastTargetEnv())
    _strict_check_env(FastTargetEnv(nsteps=10, scenario="vineyard_row"))


def test_ros_env_passes_check_env_with_the_fake_node():
    _strict_check_env(RosTargetEnv(link=fake_link(), state_timeout_s=1.0))


def test_ros_env_passes_check_env_over_fake_rospy_topics():
    link = rospy_fake_link()
    env = RosTargetEnv(link=link, state_timeout_s=1.0)
    _strict_check_env(env)
    env.close()
    assert link.bus.callbacks["RL_episode_status"] == []  # type: ignore[attr-defined]


@pytest.mark.parametrize("make", [lambda: FastTargetEnv(), lambda: RosTargetEnv(link=fake_link())])
def test_spaces_are_the_thesis_state_and_five_actions(make):
    env = make()
    assert isinstance(env.observation_space, spaces.Box)
    assert env.observation_space.shape == (12,) and env.observation_space.dtype == np.float32
    flagged = rw.build_observation(np.full((5, 2), 7.0), np.ones(5, bool), (21.0, -9.0))
    assert env.observation_space.contains(flagged)
    assert np.all(flagged[:10] == 100.0)
    assert env.action_space == spaces.Discrete(5)


def test_gymnasium_make_and_vectorised_envs_with_masks():
    env = gym.make(ENV_ID, nsteps=10)
    obs, _ = env.reset(seed=1)
    assert obs.shape == (12,)
    venv = make_fast_vec_env(n_envs=3, seed=5)
    obs = venv.reset()
    assert obs.shape == (3, 12)
    masks = np.array(venv.env_method("action_masks"))
    assert masks.shape == (3, 5) and masks.all()
    obs, rewards, dones, infos = venv.step(np.zeros(3, dtype=np.int64))
    assert not np.array(venv.env_method("action_masks"))[:, 0].any()
    # different seeds per sub-env -> different scenarios
    assert not np.allclose(obs[0, 2:10], obs[1, 2:10])
    venv.close()


# --- resets -------------------------------------------------------------------------------------------------------

def test_reset_preinitialises_targ_LOC_with_the_scenario_and_puts_the_uav_at_the_start():
    env = FastTargetEnv()
    obs, info = env.reset(seed=42)
    expected = scenario_positions("scattered", info["scenario_seed"], TargetLimits())
    np.testing.assert_allclose(obs[:10].reshape(5, 2), expected, atol=1e-5)
    assert obs[10:].tolist() == [0.0, 0.0]                    # start_point [0, 0, 2.5]
    assert info["scan_time_s"] == pytest.approx(env.travel_model.scan_time_s)
    assert info["scan_time_s"] > 0.0
    x_lo, x_hi, y_lo, y_hi = TargetLimits().target_box
    rows = obs[:10].reshape(5, 2)
    assert np.all((rows[:, 0] >= x_lo) & (rows[:, 0] <= x_hi) & (rows[:, 1] >= y_lo) & (rows[:, 1] <= y_hi))


def test_reset_is_reproducible_from_the_seed_and_varies_between_episodes():
    a, b = FastTargetEnv(), FastTargetEnv()
    oa, _ = a.reset(seed=7)
    ob, _ = b.reset(seed=7)
    np.testing.assert_array_equal(oa, ob)
    oa2, _ = a.reset()
    assert not np.allclose(oa2, oa)
    oc, _ = b.reset(seed=8)
    assert not np.allclose(oc, oa)


def test_vineyard_row_scenario_and_fixed_targets_option():
    env = FastTargetEnv(scenario="vineyard_row")
    obs, _ = env.reset(seed=3)
    np.testing.assert_allclose(obs[:10].reshape(5, 2), scenario_positions("vineyard_row", 0), atol=1e-5)
    obs, info = env.reset(seed=0, options={"targets": FIXED_TARGETS})
    np.testing.assert_allclose(obs[:10].reshape(5, 2), FIXED_TARGETS)
    assert info["scenario_seed"] is None
    with pytest.raises(ValueError):
        env.reset(options={"targets": [[1.0, 2.0]]})
    with pytest.raises(ValueError, match="unknown scenario"):
        FastTargetEnv(scenario="orchard")


def test_ros_reset_sends_100_then_101_and_returns_the_scanned_state():
    link = rospy_fake_link()
    env = RosTargetEnv(link=link)
    obs, info = env.reset(seed=11)
    node = link.node  # type: ignore[attr-defined]
    assert node.actions == [ACTION_RESET, ACTION_SCAN]
    assert link.bus.params["mission/RL_scenario_seed"] == 11  # type: ignore[attr-defined]
    np.testing.assert_allclose(obs[:10].reshape(5, 2), node.sim.targets, atol=1e-5)
    assert not rw.reached_from_observation(obs).any()
    assert info["scan_seq"] == info["reset_seq"] + 1


def test_ros_resets_without_a_seed_name_a_new_layout_each_as_the_fast_env_draws_one():
    """A training run seeds its environments once (SB3's first reset); every later reset must still get a new
    layout, not the last seed left in RL_scenario_seed (the control node keeps using a parameter once set)."""
    link = rospy_fake_link()
    env = RosTargetEnv(link=link)
    named = [env.reset(seed=5)[1]["scenario_seed"]] + [env.reset()[1]["scenario_seed"] for _ in range(3)]
    assert named[0] == 5 and len(set(named)) == 4, named
    assert link.bus.params["mission/RL_scenario_seed"] == named[-1]  # type: ignore[attr-defined]
    again = RosTargetEnv(link=rospy_fake_link())
    assert [again.reset(seed=5)[1]["scenario_seed"]] + [again.reset()[1]["scenario_seed"] for _ in range(3)] == named


# --- rewards and episode rules (tables 5.3 / 5.4) -------------------------------------------------------------------

def test_rules_from_the_yaml_are_table_5_4():
    assert RULES.time_limit_s == 100.0
    assert (RULES.x_min, RULES.x_max, RULES.y_min, RULES.y_max, RULES.z_min, RULES.z_max) == (-2, 22, -10, 15, -5, 10)
    assert RULES.max_roll_rad == pytest.approx(math.pi / 2) and RULES.max_pitch_rad == pytest.approx(math.pi / 2)
    assert RULES.reward_action_out_of_bounds == -10.0
    assert RULES == rw.EpisodeRules()


@pytest.mark.parametrize("t", [0.0, 30.0, 45.5, 90.0])
def test_all_reached_reward_is_250_minus_0_03_t_squared(t):
    assert rw.all_targets_reward(t, RULES) == pytest.approx(250.0 - 0.03 * t * t)
    assert rw.step_reward(RULES, True, False, protocol.ALL_TARGET_REACHED, t) == pytest.approx(250.0 - 0.03 * t * t)


def test_step_reward_cases_of_table_5_4():
    assert rw.step_reward(RULES, newly_reached=True, revisit=False, reason=None, t_s=12.0) == 0.0
    assert rw.step_reward(RULES, newly_reached=False, revisit=True, reason=None, t_s=12.0) == -10.0
    assert rw.step_reward(RULES, False, False, protocol.IS_OUT_OF_BONDS, 12.0) == 0.0
    assert rw.step_reward(RULES, False, False, protocol.IS_UPSIDE_DOWN, 12.0) == 0.0
    assert rw.step_reward(RULES, False, False, protocol.TIME_IS_UP, 100.0) == 0.0
    assert rw.step_reward(RULES, False, True, protocol.TIME_IS_UP, 100.0) == -10.0


def test_episode_checks_of_table_5_3():
    assert not rw.is_out_of_bonds((0.0, 0.0, 2.5), RULES)
    assert not rw.is_out_of_bonds((22.0, 15.0, 10.0), RULES)             # the limits themselves are inside
    for pos in [(-2.1, 0, 2), (22.1, 0, 2), (0, -10.1, 2), (0, 15.1, 2), (0, 0, 10.1), (0, 0, -5.1)]:
        assert rw.is_out_of_bonds(pos, RULES), pos
    assert not rw.is_upside_down(math.radians(89.0), math.radians(-89.0), RULES)
    assert rw.is_upside_down(math.radians(91.0), 0.0, RULES)
    assert rw.is_upside_down(0.0, math.radians(-91.0), RULES)
    assert rw.is_disarmed(armed=False, on_ground=True)
    assert not rw.is_disarmed(armed=True, on_ground=True) and not rw.is_disarmed(armed=False, on_ground=False)
    assert not rw.time_is_up(99.99, RULES) and rw.time_is_up(100.0, RULES)
    assert rw.all_target_reached([True] * 5) and not rw.all_target_reached([True] * 4 + [False])
    # thesis order: the first check that holds is the reason; episode_done is any of them
    assert rw.done_reason(RULES, 100.0, [True] * 5, position_xyz=(30.0, 0.0, 2.5)) == protocol.IS_OUT_OF_BONDS
    assert rw.done_reason(RULES, 100.0, [True] * 5) == protocol.TIME_IS_UP
    assert rw.done_reason(RULES, 50.0, [True] * 5) == protocol.ALL_TARGET_REACHED
    assert rw.done_reason(RULES, 50.0, [False] * 5, roll_rad=3.0) == protocol.IS_UPSIDE_DOWN
    assert rw.done_reason(RULES, 50.0, [False] * 5, armed=False, on_ground=True) == protocol.IS_DISARMED
    assert rw.done_reason(RULES, 50.0, [False] * 5) is None
    assert not rw.episode_done(None) and rw.episode_done(protocol.TIME_IS_UP)
    with pytest.raises(ValueError):
        rw.episode_done("crashed")


def test_fast_env_all_reached_reward_at_the_episode_time():
    env = FastTargetEnv(travel_model=SIMPLE_MODEL)
    env.reset(seed=0, options={"targets": FIXED_TARGETS})
    rewards, infos = [], []
    for a in range(5):
        _, r, terminated, truncated, info = env.step(a)
        rewards.append(r)
        infos.append(info)
    t = 5 * 1.0 + 20.0 * 0.5                                  # five legs of 4 m along x: 15 s
    assert info["episode_time_s"] == pytest.approx(t)
    assert rewards[:4] == [0.0] * 4
    assert rewards[4] == pytest.approx(250.0 - 0.03 * t * t)
    assert terminated and not truncated and info["done_reason"] == protocol.ALL_TARGET_REACHED and info["is_success"]


def test_fast_env_revisit_costs_10_and_no_time_and_nsteps_truncates():
    env = FastTargetEnv(nsteps=6, travel_model=SIMPLE_MODEL)
    obs, _ = env.reset(seed=0, options={"targets": FIXED_TARGETS})
    obs, r, terminated, truncated, info = env.step(2)
    assert r == 0.0 and obs[4:6].tolist() == [100.0, 100.0] and obs[10:].tolist() == [12.0, 0.0]
    t = info["episode_time_s"]
    for k in range(4):
        obs, r, terminated, truncated, info = env.step(2)
        assert r == -10.0 and info["revisit"] and info["result"] == "already_reached"
        assert info["episode_time_s"] == t and not terminated and not truncated
    obs, r, terminated, truncated, info = env.step(2)          # 6th step
    assert r == -10.0 and truncated and not terminated and info["revisits"] == 5


def test_fast_env_time_is_up_ends_the_episode_without_reaching():
    slow = TravelModel(t_const_s=0.0, s_per_m=10.0, s_per_rad=0.0)   # 0.1 m/s
    env = FastTargetEnv(travel_model=slow)
    env.reset(seed=0, options={"targets": FIXED_TARGETS})
    obs, r, terminated, truncated, info = env.step(0)         # 4 m: 40 s
    assert not terminated and info["episode_time_s"] == pytest.approx(40.0)
    obs, r, terminated, truncated, info = env.step(4)         # 16 m: 160 s > 100 s left
    assert terminated and info["done_reason"] == protocol.TIME_IS_UP and r == 0.0
    assert info["episode_time_s"] == 100.0 and info["targets_reached"] == 1
    assert obs[8:10].tolist() != [100.0, 100.0]


def test_fast_env_rejects_bad_use():
    env = FastTargetEnv()
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(5)
    with pytest.raises(ValueError):
        FastTargetEnv(nsteps=0)


def test_observation_building_flags_and_clips():
    obs = rw.build_observation([[1, 2], [3, 4], [5, 6], [7, 8], [9, 10]], [False, True, False, False, True],
                               (250.0, -3.0))
    assert obs.dtype == np.float32
    assert obs.tolist() == [1, 2, 100, 100, 5, 6, 7, 8, 100, 100, 99, -3]
    assert rw.reached_from_observation(obs).tolist() == [False, True, False, False, True]
    assert rw.action_mask(obs).tolist() == [True, False, True, True, False]
    empty_row = rw.build_observation([[1, 2], [0, 0], [5, 6], [7, 8], [9, 10]], [False] * 5, (0.0, 0.0))
    assert rw.action_mask(empty_row).tolist() == [True, False, True, True, True]
    np.testing.assert_array_equal(rw.observation_from_state_cam(obs.reshape(6, 2)), obs)
    with pytest.raises(ValueError):
        rw.observation_from_state_cam([0.0] * 11)


# --- RosTargetEnv protocol ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("final_result", ["episode_done", "reached"])
def test_ros_env_rewards_come_from_the_status_like_the_fast_env(final_result):
    link = fake_link(final_result=final_result)
    ros = RosTargetEnv(link=link, nsteps=10)
    fast = FastTargetEnv(nsteps=10, travel_model=SIMPLE_MODEL)
    obs_r, _ = ros.reset(seed=5)
    obs_f, _ = fast.reset(seed=5)
    np.testing.assert_allclose(obs_r, obs_f)
    for a in [3, 3, 0, 1, 2, 4]:
        obs_r, r_r, te_r, tr_r, info_r = ros.step(a)
        obs_f, r_f, te_f, tr_f, info_f = fast.step(a)
        np.testing.assert_allclose(obs_r, obs_f)
        assert r_r == pytest.approx(r_f) and (te_r, tr_r) == (te_f, tr_f)
        assert info_r["done_reason"] == info_f["done_reason"]
    assert te_r and r_r == pytest.approx(250.0 - 0.03 * info_f["episode_time_s"] ** 2)
    assert info_r["revisits"] == 1


def test_ros_env_waits_for_a_state_consistent_with_a_late_status():
    env = RosTargetEnv(link=fake_link(delay_s=0.05), nsteps=10, state_timeout_s=2.0)
    obs, _ = env.reset(seed=1)
    assert np.any(obs[:10] != 0.0)                            # pre-initialised targ_LOC, not the reset zeros
    obs, r, *_ = env.step(0)
    assert obs[0:2].tolist() == [100.0, 100.0]


def test_ros_env_takes_an_episode_end_of_the_node_as_the_answer():
    slow = TravelModel(t_const_s=0.0, s_per_m=10.0, s_per_rad=0.0)
    env = RosTargetEnv(link=fake_link(end_action=-1, travel_model=slow), nsteps=10)
    env.reset(seed=2)
    far = int(np.argmax(np.hypot(*env._obs[:10].reshape(5, 2).T)))
    obs, r, terminated, truncated, info = env.step(far)        # > 10 m at 0.1 m/s: time_is_up in flight
    assert terminated and info["done_reason"] == protocol.TIME_IS_UP and r == 0.0


def test_ros_env_ends_at_once_when_the_node_ended_the_episode_while_idle():
    link = fake_link()
    env = RosTargetEnv(link=link, nsteps=10)
    env.reset(seed=2)
    sent = len(link.node.actions)  # type: ignore[attr-defined]
    link.on_status(EpisodeStatus(99, -1, "episode_done", 40.0, 0, protocol.IS_OUT_OF_BONDS).to_msg())
    obs, r, terminated, truncated, info = env.step(0)
    assert terminated and info["done_reason"] == protocol.IS_OUT_OF_BONDS and r == 0.0
    assert len(link.node.actions) == sent                       # nothing published: the episode is over
    env.reset(seed=3)                                           # the old end does not leak into the next episode
    obs, r, terminated, *_ = env.step(0)
    assert not terminated


def test_ros_env_unknown_target_scores_zero():
    link: ControlNodeLink
    answers = {100: "reset_done", 101: "scan_done", 3: "unknown_target"}
    seq = iter(range(1, 100))

    def node(action: int) -> None:                              # scripted node: one fixed answer per action
        link.on_state([5.0, 1.0] * 5 + [0.0, 0.0])
        link.on_status(EpisodeStatus(next(seq), action, answers[action], 0.0, 0, None).to_msg())

    link = ControlNodeLink(node)
    env = RosTargetEnv(link=link, state_timeout_s=0.1)
    env.reset()
    obs, r, terminated, truncated, info = env.step(3)
    assert r == 0.0 and not terminated and info["result"] == "unknown_target"


def test_ros_env_step_times_out_with_a_clear_error():
    link = ControlNodeLink(lambda a: None)
    env = RosTargetEnv(link=link, reset_timeout_s=0.2)
    with pytest.raises(ControlNodeTimeout, match="RL_choice"):
        env.reset()


def test_ros_env_rejects_protocol_violations_and_skips_stale_statuses():
    sent: List[int] = []
    link = ControlNodeLink(sent.append)
    link.on_status(EpisodeStatus(1, 100, "scan_done", 0.0, 0, None).to_msg())
    with pytest.raises(ControlNodeError, match="reset_done"):
        threading.Timer(0.05, link.on_status, (EpisodeStatus(2, 100, "scan_done", 0.0, 0, None).to_msg(),)).start()
        link.request(100, {"reset_done"}, 2.0)
    # a late answer to another action is skipped; the answer to ours is returned
    threading.Timer(0.02, link.on_status, (EpisodeStatus(3, 4, "reached", 1.0, 1, None).to_msg(),)).start()
    threading.Timer(0.06, link.on_status, (EpisodeStatus(4, 2, "reached", 2.0, 2, None).to_msg(),)).start()
    status = link.request(2, {"reached"}, 2.0)
    assert status.seq == 4 and sent == [100, 2]
    link.on_status(EpisodeStatus(5, 2, "flying", 0.0, 0, None).to_msg())  # off-protocol: dropped, not raised
    with pytest.raises(ValueError, match="unknown result"):
        EpisodeStatus.from_msg(EpisodeStatus(1, 0, "flying", 0.0, 0, None).to_msg())
    with pytest.raises(ValueError, match="unknown done_reason"):
        EpisodeStatus.from_msg(EpisodeStatus(1, 0, "episode_done", 0.0, 0, "bored").to_msg())
    assert EpisodeStatus.from_msg(EpisodeStatus(6, 1, "reached", 2.5, 3, None).to_msg()) == \
        EpisodeStatus(6, 1, "reached", 2.5, 3, None)  # "" on the wire is no done_reason


def test_ros_env_connect_times_out_without_a_subscriber():
    bus = FakeBus()
    link = connect_rospy(publisher_factory=bus.publisher, subscriber_factory=bus.subscriber, connect_timeout_s=0.1,
                         param_setter=lambda n, v: None)
    with pytest.raises(ControlNodeTimeout, match="nobody subscribes"):
        RosTargetEnv(link=link).reset()


def test_sb3_learns_on_the_ros_env_with_the_fake_node(tmp_path):
    from drone_ml_main.rl.train import train

    link = fake_link()
    result = train("dqn_thesis", env="ros", episodes=5, timesteps=120, out=tmp_path / "dqn_ros.zip",
                   tensorboard_dir=None, log_dir=tmp_path, progress=False,
                   env_factory=lambda: RosTargetEnv(link=link))
    assert result.model_path.exists() and result.episodes >= 1
    assert link.node.actions[:2] == [ACTION_RESET, ACTION_SCAN]  # type: ignore[attr-defined]


def test_ros_evaluation_gives_every_policy_the_same_scenarios(tmp_path):
    from drone_ml_main.rl.evaluate import run_evaluation

    link = fake_link()
    doc = run_evaluation("ros", episodes=2, seed=7, policy_names=["nearest", "optimal"], out=tmp_path / "ros.json",
                         figures_dir=None, env=RosTargetEnv(link=link, nsteps=10), progress=False)
    assert link.node.seeds_used == [7, 8, 7, 8]  # type: ignore[attr-defined]
    assert doc["env"] == "ros" and doc["nsteps"] == 10 and doc["policies"]["nearest"]["success_rate"] == 1.0


def test_both_envs_score_the_thesis_clock_from_the_reset_so_the_scan_counts():
    ros = RosTargetEnv(link=fake_link(), nsteps=10)
    fast = FastTargetEnv(nsteps=10, travel_model=SIMPLE_MODEL)
    for env in (ros, fast):
        env.reset(seed=3)
        total, total_thesis = 0.0, 0.0
        for a in range(5):
            _, reward, terminated, _, info = env.step(a)
            total += reward
            total_thesis += info["reward_thesis_clock"]
        assert terminated and info["done_reason"] == protocol.ALL_TARGET_REACHED
        t, scan = info["episode_time_s"], SIMPLE_MODEL.scan_time_s
        assert info["episode_time_thesis_clock_s"] == pytest.approx(t + scan) and scan > 0.0
        assert total - total_thesis == pytest.approx(0.03 * ((t + scan) ** 2 - t ** 2))


def test_evaluation_reports_the_thesis_clock_and_shards_merge_into_the_whole(tmp_path):
    from drone_ml_main.rl.evaluate import merge_reports, run_evaluation, shard_episodes

    kwargs = dict(policy_names=["nearest", "optimal"], figures_dir=None, progress=False)
    whole = run_evaluation("ros", episodes=5, seed=7, out=tmp_path / "whole.json",
                           env=RosTargetEnv(link=fake_link(), nsteps=10), **kwargs)
    assert shard_episodes(7, 5, 3) == [(7, 2), (9, 2), (11, 1)] and shard_episodes(7, 2, 4) == [(7, 1), (8, 1)]
    parts = [run_evaluation("ros", episodes=n, seed=first, out=tmp_path / f"part{first}.json",
                            env=RosTargetEnv(link=fake_link(), nsteps=10), **kwargs)
             for first, n in reversed(shard_episodes(7, 5, 3))]
    merged = merge_reports(parts)
    for key in ("policies", "per_episode", "episode_results", "seed", "episodes", "nsteps", "goals"):
        assert merged[key] == whole[key], key
    nearest = whole["policies"]["nearest"]
    assert nearest["mean_reward_thesis_clock"] < nearest["mean_reward"]  # the scan's seconds cost reward
    with pytest.raises(ValueError, match="do not join"):
        merge_reports([parts[0], parts[2]])


def test_an_evaluation_says_whether_its_simulator_ran_pipelined_lockstep(tmp_path):
    """The ROS environment's simulator in pipelined lockstep (each setpoint one frame late) labels the document;
    the fast environment has no simulator (None); shards of different lockstep modes do not merge."""
    from drone_ml_main.rl.evaluate import merge_reports, run_evaluation

    kwargs = dict(policy_names=["nearest"], figures_dir=None, progress=False)
    docs = []
    for first, pipelined in ((7, True), (8, False)):
        env = RosTargetEnv(link=fake_link(), nsteps=10)
        env.lockstep_pipeline = pipelined
        docs.append(run_evaluation("ros", episodes=1, seed=first, out=tmp_path / f"{first}.json", env=env, **kwargs))
    assert [d["lockstep_pipeline"] for d in docs] == [True, False]
    assert json.loads((tmp_path / "7.json").read_text())["lockstep_pipeline"] is True
    with pytest.raises(ValueError, match="lockstep modes"):
        merge_reports(docs)
    docs[1]["lockstep_pipeline"] = True
    assert merge_reports(docs)["lockstep_pipeline"] is True
    fast = run_evaluation("fast", episodes=1, seed=7, out=tmp_path / "fast.json", **kwargs)
    assert fast["lockstep_pipeline"] is None


def test_training_runs_on_several_simulators_at_once(tmp_path):
    """Two environments (each its own fake control node, as each simulator has its own) in one training run: the
    episodes of both are logged; without masters or a factory, n_envs > 1 is refused with what is missing."""
    from drone_ml_main.rl.train import train

    result = train("dqn_thesis", env="ros", episodes=6, n_envs=2, out=tmp_path / "dqn_ros.zip", tensorboard_dir=None,
                   log_dir=tmp_path, progress=False, env_factory=lambda: RosTargetEnv(link=fake_link(), nsteps=10))
    meta = json.loads(result.metadata_path.read_text())
    assert meta["n_envs"] == 2 and result.episodes >= 6
    with pytest.raises(ValueError, match="that many masters"):
        train("dqn_thesis", env="ros", episodes=1, n_envs=2, out=tmp_path / "x.zip", tensorboard_dir=None,
              log_dir=None, progress=False)
    with pytest.raises(ValueError, match="one environment per simulator"):
        train("dqn_thesis", env="ros", episodes=1, n_envs=3, out=tmp_path / "x.zip", tensorboard_dir=None,
              log_dir=None, progress=False, ros_masters=["http://127.0.0.1:1", "http://127.0.0.1:2"])


def _generated_message_md5(queue: Any) -> None:
    from drone_ml_main.msg import EpisodeStatus as Generated

    queue.put(Generated._md5sum)


def test_worker_processes_find_the_generated_messages_and_run_environments():
    """A forkserver child inherits catkin's sys.path (the source package first) and must still import
    drone_ml_main.msg; SubprocVecEnv workers (the several-simulator training) build, seed and step environments."""
    import functools
    import multiprocessing

    from drone_ml_main.msg import EpisodeStatus as Generated
    from drone_ml_main.rl.train import _subproc_envs

    ctx = multiprocessing.get_context("forkserver")
    queue = ctx.Queue()
    child = ctx.Process(target=_generated_message_md5, args=(queue,))
    child.start()
    assert queue.get(timeout=60) == Generated._md5sum
    child.join(timeout=30)
    vec = _subproc_envs([functools.partial(FastTargetEnv, nsteps=10)] * 2, seed=4)
    try:
        obs = vec.reset()
        assert obs.shape == (2, rw.OBS_SIZE) and not np.array_equal(obs[0], obs[1])  # seeds 4 and 5
        _, rewards, _, _ = vec.step(np.array([0, 1]))
        assert rewards.shape == (2,)
    finally:
        vec.close()
