"""Training / evaluation smoke tests: a few hundred timesteps of each agent, the saved zip loads and acts, the
evaluation writes its JSON and figures."""
import json

import pytest

from drone_ml_main.rl.evaluate import THESIS_REFERENCE, format_table, run_evaluation
from drone_ml_main.rl.fast_env import FastTargetEnv
from drone_ml_main.rl.policies import agent_hash_path, file_sha256, load_agent, make_policy, verify_agent
from drone_ml_main.rl.train import dqn_thesis_hyperparameters, train


def test_dqn_thesis_uses_table_5_5():
    h = dqn_thesis_hyperparameters()
    assert (h["buffer_size"], h["batch_size"]) == (66, 64)
    assert h["policy_kwargs"] == {"net_arch": [64, 64]}


def test_the_trainable_agents_are_those_rl_policies_loads_each_with_its_budget(tmp_path):
    """The agent registry takes its names and algorithms from rl.policies; a config gets its agent's defaults."""
    from drone_ml_main.rl.policies import AGENT_POLICIES, DEFAULT_ALGORITHMS
    from drone_ml_main.rl.train import AGENT_TRAINING, AGENTS, Budget, _plan, TrainConfig

    assert AGENTS == ("dqn_thesis", "rl") and set(AGENT_TRAINING) == set(DEFAULT_ALGORITHMS)
    assert all(AGENT_TRAINING[a].algorithm == DEFAULT_ALGORITHMS[a] and a in AGENT_POLICIES for a in AGENTS)
    out = tmp_path / "agent.zip"
    dqn = _plan(TrainConfig("dqn_thesis", out=out))
    assert dqn.budget == Budget(600, 600 * 30, 1) and dqn.algorithm.__name__ == "DQN" and dqn.hyper["batch_size"] == 64
    assert _plan(TrainConfig("rl", out=out)).budget == Budget(None, 400_000, 8)
    ros = _plan(TrainConfig("rl", env="ros", out=out, ros_masters=["http://a:1", "http://b:2"]))
    assert ros.budget == Budget(None, 400_000, 2) and ros.every == 25 and ros.algorithm.__name__ == "MaskablePPO"
    with pytest.raises(ValueError, match="unknown agent 'ppo'; valid agents: dqn_thesis, rl"):
        train("ppo", out=out)
    with pytest.raises(TypeError, match="episode"):  # a misspelt option is refused, not ignored
        train("rl", episode=3, out=out)
    assert not out.exists()


def test_the_command_line_gives_the_config_it_names():
    from drone_ml_main.rl.train import TrainConfig, build_parser, config_from_args

    args = build_parser("rl.train", "fast", None).parse_args(
        ["--agent", "rl", "--seed", "4", "--ros-masters", "http://a:1,http://b:2", "--no-progress", "--resume",
         "--tensorboard", "tb", "--log-dir", "logs", "--checkpoint-every", "3"])
    assert config_from_args(args) == TrainConfig("rl", seed=4, ros_masters=["http://a:1", "http://b:2"],
                                                 progress=False, resume=True, tensorboard_dir="tb", log_dir="logs",
                                                 checkpoint_every=3)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """Tiny dqn_thesis and rl agents in a temporary agents folder (a few hundred timesteps each)."""
    root = tmp_path_factory.mktemp("agents")
    dqn = train("dqn_thesis", episodes=12, timesteps=400, out=root / "dqn_thesis.zip", tensorboard_dir=root / "tb",
                log_dir=root / "logs", progress=False, seed=1)
    rl = train("rl", timesteps=256, n_envs=2, out=root / "rl.zip", tensorboard_dir=None, log_dir=root / "logs",
               progress=False, seed=1)
    return root, dqn, rl


def test_training_writes_loadable_agents_logs_and_metadata(trained):
    root, dqn, rl = trained
    assert dqn.episodes == 12                                   # stopped by the episode counter
    lines = (root / "logs" / "dqn_thesis_episodes.jsonl").read_text().splitlines()
    assert len(lines) == 12
    rec = json.loads(lines[0])
    assert rec["reward"] == pytest.approx(sum(rec["step_rewards"])) and rec["steps"] == len(rec["step_rewards"])
    meta = json.loads((root / "dqn_thesis.json").read_text())
    assert meta["algorithm"] == "DQN" and meta["episodes"] == 12 and meta["train_wall_s"] > 0
    assert meta["hyperparameters"]["buffer_size"] == 66 and len(meta["learning_curve"]["reward"]) == 12
    assert meta["lockstep_pipeline"] is None  # the fast environment has no simulator
    assert rl.timesteps >= 256 and json.loads((root / "rl.json").read_text())["algorithm"] == "MaskablePPO"
    assert any((root / "tb").iterdir())                         # TensorBoard event files
    assert not [p for p in root.iterdir() if p.name.endswith(".tmp")]  # atomic saves leave no temp files
    for result in (dqn, rl):  # the hash of what the run wrote, as sha256sum writes it: the agent loads as shipped
        assert agent_hash_path(result.model_path).read_text().split() == [file_sha256(result.model_path),
                                                                          result.model_path.name]
        verify_agent(result.model_path)
    env = FastTargetEnv(nsteps=10)
    for name in ("dqn_thesis", "rl"):
        model = load_agent(name, agents_dir=root)
        policy = make_policy(name, agents_dir=root)
        obs, _ = env.reset(seed=0)
        a = policy.act(obs)
        assert 0 <= a < 5 and model.observation_space == env.observation_space
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(2)
    assert make_policy("rl", agents_dir=root).act(obs) != 2     # masked agent never picks a reached row


def test_training_is_reproducible_from_the_seed(tmp_path, trained):
    _, dqn, _ = trained
    again = train("dqn_thesis", episodes=12, timesteps=400, out=tmp_path / "dqn.zip", tensorboard_dir=None,
                  log_dir=tmp_path, progress=False, seed=1)
    first = [json.loads(l)["reward"] for l in dqn.log_path.read_text().splitlines()]
    second = [json.loads(l)["reward"] for l in again.log_path.read_text().splitlines()]
    assert first == second


def test_evaluation_writes_json_table_and_figures(trained, tmp_path):
    root, _, _ = trained
    out = tmp_path / "rl_eval_fast.json"
    doc = run_evaluation("fast", episodes=3, seed=0, out=out, figures_dir=tmp_path / "fig", agents_dir=root,
                         progress=False, training_log_dir=root / "logs")
    saved = json.loads(out.read_text())
    assert saved["env"] == "fast" and saved["episodes"] == 3 and saved["nsteps"] == 10
    assert set(saved["policies"]) == {"nearest", "optimal", "rl", "dqn_thesis"}
    for s in saved["policies"].values():
        assert {"mean_reward", "std_reward", "success_rate", "mean_mission_time_s", "revisits"} <= set(s)
    assert saved["thesis_reference"] == THESIS_REFERENCE
    assert saved["policies"]["optimal"]["mean_reward"] >= saved["policies"]["nearest"]["mean_reward"] - 1e-9
    names = sorted(p.name for p in (tmp_path / "fig").iterdir())
    assert names == ["eval_reward_per_episode_fast.png", "training_cumulative_reward_dqn_thesis.png",
                     "training_cumulative_reward_rl.png", "training_step_reward_map_dqn_thesis.png",
                     "training_step_reward_map_rl.png"]
    table = format_table(doc)
    assert "141.29" in table and "77.41" in table and "optimal" in table
    with pytest.raises(ValueError, match="valid policies"):
        run_evaluation("fast", episodes=1, policy_names=["random"], out=tmp_path / "x.json", figures_dir=None)
    # the training figures are those of the agents evaluated
    run_evaluation("fast", episodes=1, policy_names=["nearest", "rl"], out=tmp_path / "y.json",
                   figures_dir=tmp_path / "fig2", agents_dir=trained[0], training_log_dir=trained[0] / "logs")
    assert sorted(p.name for p in (tmp_path / "fig2").iterdir()) == [
        "eval_reward_per_episode_fast.png", "training_cumulative_reward_rl.png", "training_step_reward_map_rl.png"]


# --- checkpoints: a long run survives a stop -------------------------------------------------------------------

class _Envs:
    """Fast environments that record every reset's layout seed and whose ``stop_at``-th reset (over all of them,
    None: never) raises ``error``: a run stopped from outside."""

    def __init__(self, monkeypatch, stop_at=None, error: BaseException = KeyboardInterrupt()) -> None:
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import DummyVecEnv

        from drone_ml_main.rl import train as train_module

        self.layouts = []
        envs = self

        class Recording(FastTargetEnv):
            def reset(self, **kwargs):
                if stop_at is not None and len(envs.layouts) + 1 == stop_at:
                    raise error
                obs, info = super().reset(**kwargs)
                envs.layouts.append(info["scenario_seed"])
                return obs, info

        def make(env, n_envs, seed, nsteps, scenario, factory, masters):
            return make_vec_env(Recording, n_envs=n_envs, seed=seed, vec_env_cls=DummyVecEnv,
                                env_kwargs={"nsteps": nsteps, "scenario": scenario})

        monkeypatch.setattr(train_module, "_make_env", make)


def _dqn(tmp_path, **kwargs):
    return train("dqn_thesis", episodes=12, timesteps=400, out=tmp_path / "dqn.zip", tensorboard_dir=None,
                 log_dir=tmp_path / "logs", progress=False, seed=1, checkpoint_every=4, **kwargs)


def _latest(tmp_path):
    return tmp_path / "dqn_checkpoint" / json.loads((tmp_path / "dqn_checkpoint" / "latest.json").read_text())[
        "checkpoint"]


def _log(tmp_path):
    return [json.loads(line) for line in (tmp_path / "logs" / "dqn_thesis_episodes.jsonl").read_text().splitlines()]


def test_a_stopped_run_leaves_a_checkpoint_and_resume_finishes_it_on_new_layouts(tmp_path, monkeypatch):
    from drone_ml_main.rl.train import TrainingStopped

    with monkeypatch.context() as patched:
        first = _Envs(patched, stop_at=8)  # the 8th reset: after 7 episodes, inside the 7th's last step
        with pytest.raises(TrainingStopped, match="after 6 episodes .KeyboardInterrupt.; checkpoint .*ep000006_002"):
            _dqn(tmp_path)
    folder = _latest(tmp_path)
    state = json.loads((folder / "state.json").read_text())
    assert folder.name == "ep000006_002" and state["episodes_done"] == 6 and len(state["records"]) == 6, state
    assert (folder / "replay_buffer.pkl").is_file() and state["train_wall_s"] > 0
    assert [p.name for p in (tmp_path / "dqn_checkpoint").glob("ep*")] == [folder.name]  # ep000004_001 superseded
    assert not (tmp_path / "dqn.zip").exists()                       # no agent until the run is finished
    assert [r["episode"] for r in _log(tmp_path)] == list(range(6))  # the log was kept, to the stop
    with monkeypatch.context() as patched:
        second = _Envs(patched)
        result = _dqn(tmp_path, resume=True)
    assert result.episodes == 12 and (tmp_path / "dqn.zip").is_file() and not (tmp_path / "dqn_checkpoint").exists()
    assert not set(second.layouts) & set(first.layouts), (first.layouts, second.layouts)  # new layouts, not again
    logged = _log(tmp_path)
    assert [r["episode"] for r in logged] == list(range(12)) and logged[:6] == state["records"]
    meta = json.loads((tmp_path / "dqn.json").read_text())
    assert meta["episodes"] == 12 and meta["train_wall_s"] > state["train_wall_s"], meta
    assert meta["resumed_at_episodes"] == [6], meta


def test_a_crash_keeps_the_run_and_a_fresh_start_over_it_is_refused(tmp_path, monkeypatch):
    from drone_ml_main.rl.checkpoint import CheckpointError
    from drone_ml_main.rl.train import TrainingCrashed

    with monkeypatch.context() as patched:
        _Envs(patched, stop_at=11, error=RuntimeError("simulated crash"))
        with pytest.raises(TrainingCrashed, match="after 9 episodes .RuntimeError: simulated crash.") as crashed:
            _dqn(tmp_path)
    assert isinstance(crashed.value.__cause__, RuntimeError)
    assert _latest(tmp_path).name == "ep000009_003"  # periodic saves 4 and 8, then the crash's
    with pytest.raises(CheckpointError, match="a stopped run's checkpoint is in .*: continue it with --resume"):
        _dqn(tmp_path)
    assert len(_log(tmp_path)) == 9  # the refused fresh start touched nothing
    with pytest.raises(CheckpointError, match=r"other settings: seed 1 \(now 2\)"):
        train("dqn_thesis", episodes=12, timesteps=400, out=tmp_path / "dqn.zip", tensorboard_dir=None,
              log_dir=tmp_path / "logs", progress=False, seed=2, resume=True)
    assert _dqn(tmp_path, resume=True).episodes == 12


def test_a_checkpoint_whose_agent_changed_is_refused_and_one_without_hashes_loads_with_a_note(tmp_path, monkeypatch,
                                                                                               caplog):
    """A checkpoint is unpickled on resume: its files are checked against the SHA-256 state.json recorded."""
    import logging
    import re

    from drone_ml_main.rl.checkpoint import CheckpointError
    from drone_ml_main.rl.train import TrainingStopped

    with monkeypatch.context() as patched:
        _Envs(patched, stop_at=8)
        with pytest.raises(TrainingStopped):
            _dqn(tmp_path)
    folder = _latest(tmp_path)
    state = json.loads((folder / "state.json").read_text())
    assert sorted(state["sha256"]) == ["model.zip", "replay_buffer.pkl"], state.get("sha256")
    model = folder / "model.zip"
    good = model.read_bytes()
    model.write_bytes(good[:-1] + bytes([good[-1] ^ 1]))
    with pytest.raises(CheckpointError, match=re.escape(str(model)) + " differs from the SHA-256"):
        _dqn(tmp_path, resume=True)
    model.write_bytes(good)
    del state["sha256"]  # as an older version wrote them
    (folder / "state.json").write_text(json.dumps(state))
    with monkeypatch.context() as patched, caplog.at_level(logging.WARNING, logger="drone_ml_main.rl.checkpoint"):
        _Envs(patched)
        assert _dqn(tmp_path, resume=True).episodes == 12
    assert "records no SHA-256" in caplog.text


def test_resume_without_a_checkpoint_is_one_line_and_exit_2(tmp_path, capsys):
    from drone_ml_main.rl.train import main

    code = main(["--agent", "dqn_thesis", "--episodes", "4", "--out", str(tmp_path / "dqn.zip"), "--resume",
                 "--no-progress", "--log-dir", str(tmp_path), "--tensorboard", str(tmp_path / "tb")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("rl.train: no checkpoint to resume from in ") and "Traceback" not in err, err


def test_sigterm_and_an_ignored_sigint_stop_a_run_as_ctrl_c_does():
    """A run started in the background inherits SIGINT ignored; a scheduler stops with SIGTERM: both must reach
    the run as the KeyboardInterrupt that writes its checkpoint."""
    import os
    import signal
    import time

    from drone_ml_main.rl.train import stop_on_signals

    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        stop_on_signals()
        for sig in (signal.SIGINT, signal.SIGTERM):
            with pytest.raises(KeyboardInterrupt, match=signal.Signals(sig).name):
                os.kill(os.getpid(), sig)
                time.sleep(1.0)  # the handler runs as soon as the signal is delivered: this sleep is cut short
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def test_training_metadata_says_whether_its_simulators_ran_pipelined_lockstep(monkeypatch):
    """Every simulator's master is asked; one answer when they agree, each one's when they do not; None (not
    known) where no master answers."""
    from drone_ml_main.rl import ros_env, train as train_module

    answers = {"http://a:1": True, "http://b:2": True, "http://c:3": False, None: False}
    monkeypatch.setattr(ros_env, "simulator_lockstep_pipeline", lambda uri=None: answers[uri])
    assert train_module._lockstep_pipeline("ros", ["http://a:1", "http://b:2"]) is True
    assert train_module._lockstep_pipeline("ros", ["http://a:1", "http://c:3"]) == [True, False]
    assert train_module._lockstep_pipeline("ros", []) is False  # one simulator, this process's master
    assert train_module._lockstep_pipeline("fast", ["http://a:1"]) is None
    monkeypatch.undo()
    assert ros_env.simulator_lockstep_pipeline("http://127.0.0.1:9") is None  # nothing listens there
