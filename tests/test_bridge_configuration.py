"""A bridge launched with a value that would hang or break its loop (a NaN, infinite, zero or negative
lockstep_timeout, a zero telemetry rate) refuses to start: a fatal "bad configuration" naming the parameter, and
roslaunch ends (the node is required) instead of a simulator that waits forever."""
from __future__ import annotations

import time
from pathlib import Path

import pytest

from drone_ml_main.launcher import RosLaunch

pytestmark = pytest.mark.e2e  # each case starts the bridge through roslaunch

END_S = 90.0  # wall s: roslaunch, the master and the node's start on a loaded 2-core machine


@pytest.mark.parametrize("arg, words", [("lockstep_timeout:=nan", "~lockstep_timeout must be finite and > 0"),
                                        ("lockstep_timeout:=-1", "~lockstep_timeout must be finite and > 0"),
                                        ("telemetry_rate:=0", "~telemetry_rate must be finite and > 0")])
def test_a_value_that_would_hang_the_loop_is_refused_at_start(tmp_path: Path, arg: str, words: str) -> None:
    log = tmp_path / "launch.log"
    with RosLaunch(["uav_sim_bridge", "mavros_posix_sitl_CUSTOM.launch", arg, "cameras:=false", "mavlink:=false",
                    "output:=screen"], log_path=log, ros_home=tmp_path / "ros") as launch:
        deadline = time.monotonic() + END_S
        while launch.alive() and time.monotonic() < deadline:
            time.sleep(0.5)
        ended = not launch.alive()
    text = log.read_text(errors="replace")
    assert ended, f"roslaunch still running {END_S:.0f} s after {arg}:\n{text[-2000:]}"
    assert "bad configuration" in text and words in text, text[-2000:]
