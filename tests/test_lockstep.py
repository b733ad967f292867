"""Lockstep integration: the same seed gives the same flight on an idle and on a loaded machine.

Runs uav_sim_bridge/launch/lockstep_pilot.launch twice (each with its own master): once as is, once with two
busy-loop processes competing for both cores. The scripted pilot answers every frontal frame; with lockstep the
simulator waits for it, so the recorded trajectories must agree to float noise. So they must pipelined
(~lockstep_pipeline: each answer applied at the next frame), where the pilot's service calls run at the next frame.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drone_ml_main.launcher import RosLaunch

pytestmark = pytest.mark.e2e  # flies lockstep_pilot.launch


FRAME = 0.1  # s sim: the frontal camera's period


def fly(out: Path, pipeline: bool) -> dict:
    with RosLaunch(["uav_sim_bridge", "lockstep_pilot.launch", f"out:={out}", "duration:=12.0",
                    f"lockstep_pipeline:={str(pipeline).lower()}"], log_path=out.with_suffix(".log")) as launch:
        launch.process.wait(timeout=400)
    assert out.exists(), f"the pilot wrote no trajectory; see {out.with_suffix('.log')}"
    return json.loads(out.read_text())


@pytest.mark.parametrize("pipeline", [False, True], ids=["lockstep", "pipelined"])
def test_lockstep_same_trajectory_idle_and_loaded(tmp_path: Path, pipeline: bool) -> None:
    idle = fly(tmp_path / "idle.json", pipeline)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = fly(tmp_path / "loaded.json", pipeline)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert idle["engaged"] and loaded["engaged"], "the pilot could not switch to OFFBOARD and arm"
    a, b = np.array(idle["trajectory"]), np.array(loaded["trajectory"])
    assert a.shape == b.shape and len(a) > 100, f"different lengths: {a.shape} vs {b.shape}"
    np.testing.assert_array_equal(a[:, 0], b[:, 0])  # the same frame stamps
    # the flight really moved: climbed, flew in the body frame and turned
    assert a[:, 3].max() > 2.0 and np.ptp(a[:, 1]) > 2.0
    diff = float(np.abs(a[:, 1:] - b[:, 1:]).max())
    assert diff < 1e-6, f"trajectories differ by {diff:.3g} (position/quaternion)"
    # the pilot's get_model_state ran at its frame's gate, or pipelined at the next frame's
    lag = np.round(a[:, -1] - a[:, 0], 6)
    assert set(lag) == {FRAME if pipeline else 0.0}, f"model states answered {sorted(set(lag))} s after the frame"
