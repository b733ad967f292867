"""agri_uav/rl_ros.py (`make eval-rl ENV=ros`, `make train-rl ENV=ros`): settings refused before any simulator starts,
and a Ctrl-C that gives the module the time to end on its own (rl.train's checkpoint) before the simulators stop."""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Iterator

import pytest
from launch_dump import ROOT, launch_params

from agri_uav import rl_ros


@pytest.mark.parametrize("argv, what", [
    (["rl.train", "--workers", "2", "--ray-address", "local"], "--ray-address with rl.evaluate only"),
    (["nodes.take_snapshots", "--workers", "2"], "not with nodes.take_snapshots"),
    (["rl.evaluate", "--workers", "0"], "WORKERS must be a positive integer"),
])
def test_settings_it_cannot_run_are_refused_before_anything_starts(argv, what, capsys) -> None:
    assert rl_ros.main(argv) == 2
    err = capsys.readouterr().err
    assert what in err and "Traceback" not in err, err


@contextlib.contextmanager
def _tool_running(tool: str, ready: Path) -> Iterator[subprocess.Popen]:
    """The tool's Python code ``tool`` running in a session of its own, once its module wrote ``ready``; its
    process group is killed on the way out if it is still there."""
    proc = subprocess.Popen([sys.executable, "-c", tool], start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while not ready.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert ready.exists(), f"the module did not start (tool exit code {proc.poll()})"
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.mark.parametrize("stop", ["ctrl_c", "sigterm"])
def test_a_stop_lets_the_module_finish_before_the_tool_returns(tmp_path: Path, stop: str) -> None:
    """The terminal's SIGINT reaches the tool and its module alike; a SIGTERM sent to the tool alone reaches the
    module as a SIGINT. Either way the tool waits for the module, which here takes a second to write its file (as
    rl.train writes its checkpoint), and returns the module's exit code."""
    ready, saved = tmp_path / "ready", tmp_path / "saved"
    module = textwrap.dedent(f"""
        import sys, time
        open({str(ready)!r}, "w").close()
        try:
            time.sleep(60)
        except KeyboardInterrupt:
            time.sleep(1.0)
            open({str(saved)!r}, "w").write("checkpoint")
            sys.exit(130)
    """)
    tool = textwrap.dedent(f"""
        import signal, sys
        signal.signal(signal.SIGINT, signal.default_int_handler)  # a terminal's, even when make test runs in a
        from agri_uav import rl_ros                                # shell's background job, which ignores SIGINT
        sys.exit(rl_ros.run_child([sys.executable, "-c", {module!r}], None))
    """)
    with _tool_running(tool, ready) as proc:
        if stop == "ctrl_c":
            os.killpg(proc.pid, signal.SIGINT)  # the whole foreground process group
        else:
            proc.send_signal(signal.SIGTERM)  # the tool's process only
        assert proc.wait(timeout=60) == 130
        assert saved.read_text() == "checkpoint"


def test_a_module_deaf_to_sigint_is_killed_after_the_stop_bound(tmp_path: Path) -> None:
    """A SIGTERM to the tool whose module ignores SIGINT (a module started from a background job) ends in a kill
    after CHILD_STOP_S, not in a wait without end."""
    ready = tmp_path / "ready"
    module = f"import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); open({str(ready)!r}, 'w').close(); " \
             "time.sleep(60)"
    tool = textwrap.dedent(f"""
        import sys
        from agri_uav import rl_ros
        rl_ros.CHILD_STOP_S = 1.0
        sys.exit(rl_ros.run_child([sys.executable, "-c", {module!r}], None))
    """)
    with _tool_running(tool, ready) as proc:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == (-signal.SIGKILL) & 0xFF  # the tool exits with the killed module's -9


def test_the_module_runs_from_a_run_pools_worker_thread_too() -> None:
    """Evaluation shards call run_child in the run pool's threads, where no signal handler may be set."""
    import concurrent.futures as cf

    with cf.ThreadPoolExecutor(max_workers=1) as pool:
        code = pool.submit(rl_ros.run_child, [sys.executable, "-c", "raise SystemExit(3)"], None).result(timeout=60)
    assert code == 3  # before: ValueError, signal only works in the main thread, and every shard failed


@pytest.mark.e2e
def test_unet_reaches_every_simulators_launch(monkeypatch, tmp_path: Path) -> None:
    """--unet (make eval-rl / train-rl ENV=ros UNET=) goes to rl_ros_env.launch as unet:=, a file as an absolute
    path (the control node starts in its ROS_HOME); --lockstep-pipeline (PIPELINE=1) as lockstep_pipeline:=true."""
    seen = []
    monkeypatch.setattr(rl_ros, "run_module", lambda module, args, log, launch_args=(), ros_home=None:
                        seen.append(list(launch_args)) or 0)
    monkeypatch.setattr(rl_ros, "run_with_simulators", lambda module, args, workers, launch_args=():
                        seen.append(list(launch_args)) or 0)
    monkeypatch.chdir(tmp_path)
    assert rl_ros.main(["rl.evaluate", "--env", "ros", "--unet", "thesis64"]) == 0
    assert rl_ros.main(["rl.train", "--env", "ros", "--workers", "2", "--unet", "mine/u.pt"]) == 0
    assert rl_ros.main(["rl.evaluate", "--env", "ros"]) == 0
    assert rl_ros.main(["rl.train", "--env", "ros", "--workers", "2", "--lockstep-pipeline"]) == 0
    assert rl_ros.main(["rl.evaluate", "--env", "ros", "--lockstep-pipeline", "--unet", "small"]) == 0
    assert seen == [["unet:=thesis64"], [f"unet:={tmp_path / 'mine' / 'u.pt'}"], [], ["lockstep_pipeline:=true"],
                    ["unet:=small", "lockstep_pipeline:=true"]], seen
    launch_file = ROOT / "catkin_ws" / "src" / "drone_ml_main" / "launch" / "rl_ros_env.launch"
    for value in ("false", "true"):
        dump = launch_params(launch_file, f"lockstep_pipeline:={value}")
        assert f"/uav_sim_bridge/lockstep_pipeline: {value}" in dump, dump[-2000:]
