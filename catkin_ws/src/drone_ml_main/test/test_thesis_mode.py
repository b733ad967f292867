"""Thesis mode (drone_ml_main.thesis_mode): every switch has the thesis's value, overrides are checked, and the
pure modules do what the thesis does with them."""
import math

import numpy as np
import pytest

from drone_ml_main import thesis_mode
from drone_ml_main.control.guidance import GuidanceParams, TargetGuidance


def test_thesis_mode_turns_every_switch_to_the_thesis_and_ours_differs_in_each():
    ours, thesis = thesis_mode.effective(False), thesis_mode.effective(True)
    assert ours.keys() == thesis.keys() == thesis_mode.BY_NAME.keys()
    for switch in thesis_mode.SWITCHES:
        assert thesis[switch.name] == switch.thesis and ours[switch.name] == switch.ours
        assert switch.ours != switch.thesis and switch.section and switch.why, switch
    minus_one = thesis_mode.effective(False, {"row_max_gaps": 0})
    assert minus_one == dict(ours, row_max_gaps=0)


def test_bad_switches_are_refused_by_name_and_type():
    with pytest.raises(ValueError, match="unknown switch 'gaps'"):
        thesis_mode.effective(False, {"gaps": 0})
    with pytest.raises(ValueError, match="row_max_gaps must be a int"):
        thesis_mode.effective(False, {"row_max_gaps": "5"})
    with pytest.raises(ValueError, match="cube_centres must be a bool"):
        thesis_mode.effective(True, {"cube_centres": 1})


def test_far_yaw_on_the_bearing_or_on_the_thesis_metres():
    """Far away (dist >= cct) the thesis feeds PID_state(y) in metres to -p_ty_far: its gain grows with distance."""
    pid_state = np.array([[1.6, 3.0, 12.0]] + [[0.0, 0.0, 0.0]] * 4)  # y_cam, x_cam (3 m right), dist 12 m
    yaw = {}
    for bearing in (True, False):
        guidance = TargetGuidance(GuidanceParams(far_yaw_bearing=bearing))
        yaw[bearing] = guidance._visual(pid_state[0], 0.0, 0.0).yaw_rate
    gain = math.radians(35.0)
    assert yaw[True] == pytest.approx(-gain * math.asin(3.0 / 12.0))
    assert yaw[False] == pytest.approx(max(-gain * 3.0, -math.radians(90.0)))


@pytest.fixture
def server(param_server):
    """A parameter server of a node in the root namespace behind rospy's calls (conftest.py): (values, warnings)."""
    return param_server("/")


def test_thesis_mode_and_switches_come_from_the_missions_namespace(server):
    values, warnings = server
    assert thesis_mode.from_ros() == (False, thesis_mode.effective(False))
    values.update({"mission/thesis_mode": True, "mission/switches": {"row_max_gaps": 2}})
    assert thesis_mode.from_ros() == (True, dict(thesis_mode.effective(True), row_max_gaps=2))
    assert warnings == []


def test_the_old_thesis_mode_and_switches_names_still_work_with_a_deprecation_warning(server):
    values, warnings = server
    values.update({"thesis_mode": True, "switches": {"far_yaw": "bearing"}})
    assert thesis_mode.from_ros() == (True, dict(thesis_mode.effective(True), far_yaw="bearing"))
    thesis_mode.from_ros()
    assert [w.split(" is ")[0] for w in warnings] == ["parameter /thesis_mode", "parameter /switches"], warnings
    assert "set /mission/thesis_mode instead" in warnings[0]
