"""Bounds on every input and the loop's fault policy, without ROS: uav_sim_bridge.fcu.bounds, pacing's parameter
checks and LoopFaults, log_limit.KindLimiter. The running bridge is fed the same inputs by hardening.test."""
import math

import pytest

from uav_sim_bridge import pacing
from uav_sim_bridge.fcu import bounds
from uav_sim_bridge.fcu.controller import FlightController
from uav_sim_bridge.log_limit import KindLimiter


@pytest.mark.parametrize("xyz, fine", [((0.0, 0.0, 0.0), True), ((9999.0, 0.0, 0.0), True),
                                       ((10001.0, 0.0, 0.0), False), ((5e4, 0.0, 0.0), False),
                                       ((0.0, 0.0, 1e305), False), ((math.nan, 0.0, 0.0), False),
                                       ((0.0, math.inf, 0.0), False)])
def test_position_bound(xyz, fine):
    problem = bounds.position_problem("home", xyz)
    assert (problem is None) == fine, problem
    if not fine:
        assert problem.startswith("home"), problem


def test_teleport_bounds_name_the_part_and_do_not_overflow():
    assert bounds.teleport_problem((1.0, 2.0, 3.0), (99.0, 0.0, 0.0), (0.0, 0.0, 49.0)) is None
    huge = bounds.teleport_problem((0.0, 0.0, 0.0), (1e307, 1e307, 0.0), (0.0, 0.0, 0.0))
    assert huge is not None and "linear twist of 1.41421e+307 m/s" in huge and "100 m/s" in huge, huge
    spin = bounds.teleport_problem((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 51.0))
    assert spin is not None and "angular twist" in spin and "50 rad/s" in spin, spin
    far = bounds.teleport_problem((5e4, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert far is not None and "50000 m from the origin" in far, far


def test_home_beyond_the_bound_is_refused_and_kept():
    fc = FlightController()
    ok, reason = fc.set_home((1e305, 0.0, 0.0))
    assert not ok and "10000 m" in reason, reason
    assert fc.home is None or all(math.isfinite(c) and abs(c) < 1e4 for c in fc.home), fc.home
    ok, reason = fc.set_home((10.0, -5.0, 2.0))
    assert ok and fc.home == (10.0, -5.0, 2.0), (ok, reason, fc.home)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 0.0, -0.5, "soon", None])
def test_positive_finite_refuses(value):
    with pytest.raises(ValueError, match="~lockstep_timeout"):
        pacing.positive_finite("~lockstep_timeout", value)


def test_positive_finite_and_rtf_accept():
    assert pacing.positive_finite("~lockstep_timeout", "0.25") == 0.25
    assert pacing.check_rtf(0) == 0.0 and pacing.check_rtf(5) == 5.0
    for bad in (math.nan, -1.0, "fast"):
        with pytest.raises(ValueError, match="~rtf"):
            pacing.check_rtf(bad)


def test_loop_faults_survive_until_a_run_of_them():
    faults = pacing.LoopFaults(limit=3)
    assert faults.failed("t=1", RuntimeError("a")) is None
    assert faults.failed("t=1", RuntimeError("b")) is None  # the same step: one step that failed
    faults.end_step()
    faults.end_step()  # a good step ends the run
    assert faults.in_a_row == 0 and faults.total == 2
    for k in range(2):
        assert faults.failed(f"t={k}", KeyError("x")) is None
        faults.end_step()
    reason = faults.failed("t=9", ValueError("nan state"))
    assert reason is not None and "3 steps in a row" in reason and "ValueError: nan state" in reason, reason


def test_kind_limiter_counts_what_it_holds_back():
    lines, now = [], [0.0]
    limiter = KindLimiter(lines.append, burst=2, window_s=10.0, clock=lambda: now[0])
    for k in range(50):
        limiter.log("command", f"command {k}")
    limiter.log("arm", "arm ok")  # another kind has its own budget
    assert lines == ["command 0", "command 1", "arm ok"], lines
    assert limiter.suppressed("command") == 48 and limiter.suppressed_total == 48
    now[0] = 10.5
    limiter.log("command", "command 50")
    assert lines[-1] == "command 50 (48 similar lines suppressed)", lines[-1]
    assert limiter.suppressed("command") == 0


def test_kind_limiter_refuses_a_bad_budget():
    with pytest.raises(ValueError):
        KindLimiter(print, burst=0)
    with pytest.raises(ValueError):
        KindLimiter(print, window_s=math.nan)
