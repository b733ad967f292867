"""Target-order policies: nearest (thesis 5.3), optimal (vs an independent brute force), shipped agents, names."""
import itertools
import math

import numpy as np
import pytest
import torch as th

from drone_ml_main.rl import rewards as rw
from drone_ml_main.rl.fast_env import FastTargetEnv
from drone_ml_main.rl.policies import (POLICY_NAMES, NearestPolicy, OptimalPolicy, TargetFeatures, agent_path,
                                       best_order, make_policy, train_command)
from drone_ml_main.rl.travel_model import TravelModel


MODEL = TravelModel(t_const_s=3.0, s_per_m=0.5, s_per_rad=1.5)  # turning matters: 180 deg costs 4.7 s


def _brute_force(start, yaw0, points, model):
    """Reference: try every order with plain math (no numpy, no TravelModel helpers beyond its constants)."""
    best_t, best_p = math.inf, None
    for perm in itertools.permutations(range(len(points))):
        x, y, yaw, total = start[0], start[1], yaw0, 0.0
        for i in perm:
            px, py = points[i]
            d = math.hypot(px - x, py - y)
            bearing = math.atan2(py - y, px - x)
            turn = abs((bearing - yaw + math.pi) % (2 * math.pi) - math.pi) if d > 1e-6 else 0.0
            total += model.t_const_s + model.s_per_m * d + model.s_per_rad * turn
            if d > 1e-6:
                yaw = bearing
            x, y = px, py
        if total < best_t - 1e-12:
            best_t, best_p = total, perm
    return best_p, best_t


def _play(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    policy.reset()
    total, done, info = 0.0, False, {}
    while not done:
        obs, r, terminated, truncated, info = env.step(policy.act(obs))
        total += r
        done = terminated or truncated
    return total, info


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_best_order_matches_brute_force_on_small_cases(k):
    rng = np.random.default_rng(k)
    for _ in range(25):
        pts = [tuple(p) for p in rng.uniform(-10, 20, size=(k, 2))]
        start, yaw = tuple(rng.uniform(-2, 2, 2)), float(rng.uniform(-math.pi, math.pi))
        order, t = best_order(start, yaw, pts, MODEL)
        ref_order, ref_t = _brute_force(start, yaw, pts, MODEL)
        assert t == pytest.approx(ref_t, abs=1e-9)
        assert MODEL.tour_time(start, yaw, [pts[i] for i in order]) == pytest.approx(ref_t, abs=1e-9)
        assert sorted(order) == list(range(k))


def test_best_order_beats_nearest_first_where_the_thesis_says_it_does():
    # Figure 5.4a: the nearest target lies in the middle of a line, nearest-first doubles back.
    pts = [(6.0, 0.0), (2.0, 0.0), (10.0, 0.0), (14.0, 0.0)]
    start = (5.0, -0.5)
    order, t = best_order(start, 0.0, pts, MODEL)
    nearest = [0, 1, 2, 3]  # 6 (nearest), then 2, then 10, 14
    assert t < MODEL.tour_time(start, 0.0, [pts[i] for i in nearest])
    assert order[0] in (1, 3)  # start from an end of the row


def test_nearest_picks_the_nearest_unreached_target():
    obs = rw.build_observation([[5, 5], [1, 1], [9, 0], [2, -1], [20, 3]], [False, True, False, False, False], (1, 0))
    assert NearestPolicy().act(obs) == 3                        # (1, 1) is nearer but already reached
    obs = rw.build_observation([[5, 5], [1, 1], [9, 0], [2, -1], [20, 3]], [True] * 5, (1, 0))
    assert NearestPolicy().act(obs) == 0                        # nothing left: any row


def test_optimal_policy_executes_the_best_order_in_the_fast_env():
    env = FastTargetEnv(nsteps=10, travel_model=MODEL)
    policy = OptimalPolicy(travel_model=MODEL)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        order, t_best = best_order(env.start_xy, env.start_yaw_rad, env.targets, MODEL)
        policy.reset()
        actions, done = [], False
        while not done:
            a = policy.act(obs)
            actions.append(a)
            obs, r, terminated, truncated, info = env.step(a)
            done = terminated or truncated
        assert tuple(actions) == order
        assert info["episode_time_s"] == pytest.approx(t_best)
        assert r == pytest.approx(250.0 - 0.03 * t_best ** 2)


def test_optimal_is_never_worse_than_nearest_on_random_episodes():
    env = FastTargetEnv(nsteps=10, travel_model=MODEL)
    optimal, nearest = OptimalPolicy(travel_model=MODEL), NearestPolicy()
    gains = []
    for seed in range(150):
        r_opt, info_opt = _play(env, optimal, seed)
        r_near, _ = _play(env, nearest, seed)
        assert info_opt["is_success"]
        assert r_opt >= r_near - 1e-9
        gains.append(r_opt - r_near)
    assert max(gains) > 1.0                                     # and it is sometimes strictly better


def test_optimal_replans_when_the_episode_departs_from_the_plan():
    env = FastTargetEnv(nsteps=10, travel_model=MODEL)
    policy = OptimalPolicy(travel_model=MODEL)
    obs, _ = env.reset(seed=3)
    first = policy.act(obs)
    other = (first + 1) % 5
    obs, *_ = env.step(other)                                   # someone else chose: reached a different target
    a = policy.act(obs)
    remaining = [i for i in range(5) if i != other]
    yaw = env.uav_yaw
    order, _ = best_order(env.targets[other], yaw, env.targets[remaining], MODEL)
    assert a == remaining[order[0]]
    # a new scenario without reset() is detected from the observation
    obs, _ = env.reset(seed=4)
    order, _ = best_order(env.start_xy, env.start_yaw_rad, env.targets, MODEL)
    assert policy.act(obs) == order[0]


def test_optimal_never_chooses_an_empty_row():
    """ROS environment: a targ_LOC row merged away is [0, 0]; choosing it would only burn a step (unknown_target)."""
    targets = [[6.0, 2.0], [12.0, -4.0], [0.0, 0.0], [16.0, 5.0], [9.0, 9.0]]
    policy = OptimalPolicy(travel_model=MODEL)
    obs = rw.build_observation(targets, [False] * 5, (0.0, 0.0))
    order, _ = best_order((0.0, 0.0), 0.0, np.array([t for i, t in enumerate(targets) if i != 2]), MODEL)
    assert policy.act(obs) == [0, 1, 3, 4][order[0]]
    chosen: set = set()
    reached = [False] * 5
    a = -1
    for _ in range(4):  # follow the plan to the end: row 2 never comes up
        uav = targets[a] if chosen else (0.0, 0.0)  # on the target reached last
        a = policy.act(rw.build_observation(targets, reached, uav))
        assert a != 2 and a not in chosen, (a, chosen)
        chosen.add(a)
        reached[a] = True
    # only the empty row is left: it is the one legal choice
    assert policy.act(rw.build_observation(targets, reached, (9.0, 9.0))) == 2
    assert rw.action_mask(rw.build_observation(targets, reached, (9.0, 9.0))).tolist() == [False, False, True,
                                                                                           False, False]


def test_unknown_policy_names_list_the_valid_ones():
    with pytest.raises(ValueError) as err:
        make_policy("greedy")
    for name in POLICY_NAMES:
        assert name in str(err.value)
    with pytest.raises(FileNotFoundError, match="make train-rl AGENT=rl"):
        make_policy("rl", agents_dir="/nonexistent")


def test_the_simulator_trained_dqn_is_taken_by_name_but_not_evaluated_by_default():
    from drone_ml_main.rl.evaluate import THESIS_REFERENCE, check_policy_names, parser, thesis_reference
    from drone_ml_main.rl.policies import KNOWN_POLICIES

    assert "dqn_thesis_ros" in KNOWN_POLICIES and "dqn_thesis_ros" not in POLICY_NAMES
    assert parser().parse_args([]).policies.split(",") == list(POLICY_NAMES)
    check_policy_names(["nearest", "dqn_thesis_ros"])
    with pytest.raises(ValueError) as err:
        make_policy("greedy")
    assert "dqn_thesis_ros" in str(err.value)
    with pytest.raises(FileNotFoundError, match="make train-rl AGENT=dqn_thesis ENV=ros"):
        make_policy("dqn_thesis_ros", agents_dir="/nonexistent")
    # the thesis's DQN was trained in its simulator: its 77.41 stands beside both of ours
    reference = THESIS_REFERENCE["mean_reward"]
    assert thesis_reference(reference, "dqn_thesis_ros") == thesis_reference(reference, "dqn_thesis") == 77.41
    assert thesis_reference(reference, "optimal") is None


def test_target_features_scale_and_mask_reached_rows():
    obs = rw.build_observation([[20, 0], [0, 20], [10, 10], [5, 5], [15, 0]], [False, True, False, False, False],
                               (0, 0))
    extractor = TargetFeatures(rw.observation_space())
    f = extractor(th.as_tensor(obs[None]))
    assert f.shape == (1, TargetFeatures.N_FEATURES)
    rel, dist, reached = f[0, :10].reshape(5, 2), f[0, 10:15], f[0, 15:20]
    assert rel[0].tolist() == [1.0, 0.0] and rel[1].tolist() == [0.0, 0.0]
    assert dist[0].item() == pytest.approx(1.0) and reached.tolist() == [0, 1, 0, 0, 0]
    pair = f[0, 20:30]
    assert pair[0].item() == 0.0                                # pair (0, 1): row 1 reached
    assert pair[1].item() == pytest.approx(math.hypot(10, -10) / 20)  # pair (0, 2)


@pytest.mark.parametrize("name", ["rl", "dqn_thesis", "dqn_thesis_ros"])
def test_shipped_agents_load_and_act(name):
    if not agent_path(name).exists():
        pytest.skip(f"{agent_path(name)} not trained yet ({train_command(name)})")
    policy = make_policy(name)
    env = FastTargetEnv(nsteps=10)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        done = False
        while not done:
            a = policy.act(obs)
            assert 0 <= a < 5
            if name == "rl":
                assert not rw.reached_from_observation(obs)[a]  # masked: never a reached target
            obs, r, terminated, truncated, info = env.step(a)
            done = terminated or truncated


# --- agents are code: shipped ones are checked against their recorded SHA-256 ------------------------------------

def _copy_agent(root, name="rl", suffixes=(".zip", ".json", ".zip.sha256")):
    """The shipped agent's files under root (a tmp dir): the zip, its metadata and its recorded hash."""
    import shutil

    if not agent_path(name).exists():
        pytest.skip(f"{agent_path(name)} not trained yet ({train_command(name)})")
    for suffix in suffixes:
        shutil.copy(agent_path(name).with_name(name + suffix), root / (name + suffix))
    return root / f"{name}.zip"


@pytest.mark.parametrize("name", ["rl", "dqn_thesis", "dqn_thesis_ros"])
def test_shipped_agents_match_their_recorded_sha256(name):
    from drone_ml_main.rl.policies import agent_hash_path, file_sha256, verify_agent

    zip_path = agent_path(name)
    if not zip_path.exists():
        pytest.skip(f"{zip_path} not trained yet ({train_command(name)})")
    assert agent_hash_path(zip_path).read_text().split() == [file_sha256(zip_path), zip_path.name]  # sha256sum -c
    verify_agent(zip_path)


def test_a_shipped_agent_with_one_byte_changed_is_refused_naming_the_file(tmp_path):
    import re

    from drone_ml_main.rl.policies import AgentIntegrityError, load_agent

    zip_path = _copy_agent(tmp_path)
    make_policy("rl", agents_dir=tmp_path)  # the copy with its recorded hash loads
    data = bytearray(zip_path.read_bytes())
    data[len(data) // 2] ^= 0x01
    zip_path.write_bytes(bytes(data))
    with pytest.raises(AgentIntegrityError, match=re.escape(str(zip_path))) as err:
        load_agent("rl", agents_dir=tmp_path)
    assert "sha256sum rl.zip > rl.zip.sha256" in str(err.value)  # how to record a deliberate retraining
    assert isinstance(err.value, ValueError)  # what the policy node stops on with one line (exit 2)


def test_a_shipped_agent_without_a_recorded_hash_is_refused(tmp_path, monkeypatch):
    from drone_ml_main.rl import policies

    _copy_agent(tmp_path, suffixes=(".zip", ".json"))
    monkeypatch.setattr(policies, "DEFAULT_AGENTS_DIR", tmp_path)  # as if the package's config/agents
    with pytest.raises(policies.AgentIntegrityError, match="no recorded SHA-256"):
        make_policy("rl")


def test_a_simulator_trained_agent_in_the_package_is_a_shipped_one(tmp_path, monkeypatch):
    from drone_ml_main.rl import policies

    zip_path = _copy_agent(tmp_path, suffixes=(".zip", ".json"))
    zip_path.rename(tmp_path / "dqn_thesis_ros.zip")
    monkeypatch.setattr(policies, "DEFAULT_AGENTS_DIR", tmp_path)
    with pytest.raises(policies.AgentIntegrityError, match="no recorded SHA-256"):
        make_policy("dqn_thesis_ros")


def test_a_user_given_agent_loads_with_a_note_that_it_is_trusted_code(tmp_path, caplog):
    import logging

    from drone_ml_main.rl.policies import AgentPolicy, load_agent

    zip_path = _copy_agent(tmp_path, suffixes=(".zip", ".json"))
    mine = zip_path.rename(tmp_path / "mine.zip")
    (tmp_path / "rl.json").rename(tmp_path / "mine.json")
    with caplog.at_level(logging.WARNING, logger="drone_ml_main.rl.policies"):
        policy = AgentPolicy(load_agent("mine", path=mine), "mine")
    assert any("trust" in r.getMessage() and str(mine) in r.getMessage() for r in caplog.records), caplog.text
    obs = rw.build_observation([[5, 5], [1, 1], [9, 0], [2, -1], [20, 3]], [False] * 5, (0, 0))
    assert 0 <= policy.act(obs) < 5


# --- agent metadata is unsigned: the classes it names come from an allow-list, never from an import ---------------

def _with_policy_kwargs(root, policy_kwargs):
    """The shipped rl agent copied under root (its zip still matching its recorded hash) with its metadata's
    policy_kwargs replaced."""
    import json

    zip_path = _copy_agent(root)
    meta_path = root / "rl.json"
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    meta["hyperparameters"]["policy_kwargs"] = policy_kwargs
    meta_path.write_text(json.dumps(meta), encoding="utf-8")
    return zip_path, meta_path


@pytest.mark.parametrize("named", ["os.system", "subprocess.Popen", "torch.nn.Module",
                                   "drone_ml_main.rl.policies.NearestPolicy"])
def test_metadata_naming_a_class_the_project_does_not_save_is_refused(tmp_path, named):
    from drone_ml_main.rl.policies import AgentMetadataError, load_agent

    _, meta_path = _with_policy_kwargs(tmp_path, {"features_extractor_class": named, "net_arch": [8]})
    with pytest.raises(AgentMetadataError) as err:
        load_agent("rl", agents_dir=tmp_path)
    text = str(err.value)
    assert repr(named) in text and "features_extractor_class" in text and str(meta_path) in text
    assert "allowed: drone_ml_main.rl.policies.TargetFeatures" in text
    assert isinstance(err.value, ValueError)  # a node stops on it with one line, as on a bad hash


def test_metadata_is_checked_before_anything_it_names_is_imported(tmp_path, monkeypatch):
    import sys

    from drone_ml_main.rl.policies import AgentMetadataError, load_agent

    modules = tmp_path / "elsewhere"
    modules.mkdir()
    marker = tmp_path / "imported"
    (modules / "planted_extractor.py").write_text(f"open({str(marker)!r}, 'w').close()\nclass Features: pass\n")
    monkeypatch.syspath_prepend(str(modules))
    agents = tmp_path / "agents"
    agents.mkdir()
    _with_policy_kwargs(agents, {"features_extractor_class": "planted_extractor.Features"})
    with pytest.raises(AgentMetadataError, match="planted_extractor.Features"):
        load_agent("rl", agents_dir=agents)
    assert not marker.exists() and "planted_extractor" not in sys.modules


@pytest.mark.parametrize("policy_kwargs", [{"features_extractor_class": 3}, {"activation_class": ["os", "system"]},
                                           ["drone_ml_main.rl.policies.TargetFeatures"]])
def test_malformed_class_fields_in_metadata_are_refused(tmp_path, policy_kwargs):
    from drone_ml_main.rl.policies import AgentMetadataError, load_agent

    _with_policy_kwargs(tmp_path, policy_kwargs)
    with pytest.raises(AgentMetadataError, match="rl.json"):
        load_agent("rl", agents_dir=tmp_path)


def test_every_class_the_project_saves_is_allowed():
    from drone_ml_main.rl import train
    from drone_ml_main.rl.policies import AGENT_METADATA_CLASSES

    for hyper in (train.rl_hyperparameters(), train.dqn_thesis_hyperparameters()):
        saved = train._jsonable(hyper)["policy_kwargs"]  # as rl.train writes the metadata
        for key, name in saved.items():
            if key.endswith("_class"):
                assert AGENT_METADATA_CLASSES.get(name) is hyper["policy_kwargs"][key], name
    assert AGENT_METADATA_CLASSES == {"drone_ml_main.rl.policies.TargetFeatures": TargetFeatures}
