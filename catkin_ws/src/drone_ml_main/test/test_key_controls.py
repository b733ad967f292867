"""Key controls of thesis tables 2.2 / 2.3: parsing, press semantics, point follow completion."""
import math

import pytest

from drone_ml_main.control.key_controls import (MAX_GOTO_DISTANCE, ZERO_VELOCITY, Axis, CommanderAction, KeyCommand,
                                                KeyCommandError, KeyControlState, VelocityCommand, check_goto_point,
                                                parse_key_command, point_reached)


LIN, ANG = 0.7, math.radians(30.0)
LIN_FAST, ANG_FAST = 3.0, math.radians(90.0)


@pytest.fixture
def keys():
    return KeyControlState.from_params()


def press(keys, *texts):
    result = None
    for text in texts:
        result = keys.apply(parse_key_command(text))
    return result


# --- parsing --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("key", ["e", "r", "o", "h", "k", "x", "q", "w", "s", "a", "d",
                                 "Up", "Down", "Left", "Right"])
def test_single_keys(key):
    assert parse_key_command(key) == KeyCommand(key)
    assert parse_key_command(f"  {key}\n") == KeyCommand(key)


def test_goto_parsed():
    assert parse_key_command("g 1 2 3") == KeyCommand("g", (1.0, 2.0, 3.0))
    assert parse_key_command("g -5 -2.5 4e0") == KeyCommand("g", (-5.0, -2.5, 4.0))
    assert parse_key_command("g 1 2 3").to_text() == "g 1.0 2.0 3.0"
    assert parse_key_command(parse_key_command("g -5 0.125 4").to_text()).point == (-5.0, 0.125, 4.0)


@pytest.mark.parametrize("text,reason", [
    ("g 1 two", "expected 'g x y z'"),
    ("g 1 two 3", "'two' is not a number"),
    ("g 1 2", "three numbers"),
    ("g 1 2 3 4", "three numbers"),
    ("g", "three numbers"),
    ("g nan 0 0", "not a finite number"),
    ("zz", "unknown key 'zz'"),
    ("W", "unknown key 'W'"),
    ("up", "unknown key 'up'"),
    ("", "empty"),
    ("   ", "empty"),
    ("w 1", "takes no arguments"),
])
def test_malformed_rejected(text, reason):
    with pytest.raises(KeyCommandError, match=reason):
        parse_key_command(text)


def test_key_command_error_is_value_error():
    assert issubclass(KeyCommandError, ValueError)


# --- press semantics ------------------------------------------------------------------------------------

def test_first_press_moves(keys):
    result = press(keys, "w")
    assert result.velocity == VelocityCommand(LIN, 0.0, 0.0, 0.0)
    assert result.actions == (CommanderAction.OFFBOARD,)


def test_same_key_twice_keeps_moving(keys):
    assert press(keys, "w", "w").velocity == VelocityCommand(LIN, 0.0, 0.0, 0.0)


def test_opposite_key_stops(keys):
    assert press(keys, "w", "s").velocity == ZERO_VELOCITY
    assert keys.direction(Axis.X) == 0


def test_opposite_key_again_reverses(keys):
    assert press(keys, "w", "s", "s").velocity == VelocityCommand(-LIN, 0.0, 0.0, 0.0)


def test_strafe_right_is_negative_flu_y(keys):
    assert press(keys, "d").velocity == VelocityCommand(0.0, -LIN, 0.0, 0.0)
    assert press(keys, "a").velocity == ZERO_VELOCITY
    assert press(keys, "a").velocity == VelocityCommand(0.0, LIN, 0.0, 0.0)


def test_arrows(keys):
    assert press(keys, "Up").velocity == VelocityCommand(0.0, 0.0, LIN, 0.0)
    assert press(keys, "Down", "Down").velocity == VelocityCommand(0.0, 0.0, -LIN, 0.0)
    keys.stop()
    assert press(keys, "Left").velocity == VelocityCommand(0.0, 0.0, 0.0, pytest.approx(ANG))
    keys.stop()
    assert press(keys, "Right").velocity.yaw_rate == pytest.approx(-ANG)


def test_axes_are_independent(keys):
    result = press(keys, "w", "d", "Up", "Left")
    assert result.velocity == (LIN, -LIN, LIN, pytest.approx(ANG))
    assert press(keys, "s").velocity == (0.0, -LIN, LIN, pytest.approx(ANG))


def test_x_toggles_speed_and_keeps_directions(keys):
    press(keys, "w", "Right")
    assert not keys.fast
    result = press(keys, "x")
    assert keys.fast
    assert result.velocity == (LIN_FAST, 0.0, 0.0, pytest.approx(-ANG_FAST))
    assert result.actions == (CommanderAction.OFFBOARD,)
    result = press(keys, "x")
    assert not keys.fast
    assert result.velocity == (LIN, 0.0, 0.0, pytest.approx(-ANG))


def test_q_stops_everything(keys):
    press(keys, "w", "a", "Down", "Left")
    result = press(keys, "q")
    assert result.velocity == ZERO_VELOCITY
    assert result.actions == ()
    assert all(keys.direction(axis) == 0 for axis in Axis)
    # after a stop, a press starts moving again
    assert press(keys, "s").velocity == (-LIN, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("key,action,stops", [
    ("e", CommanderAction.ARM, False),
    ("r", CommanderAction.AUTO_RTL, True),
    ("o", CommanderAction.OFFBOARD, False),
    ("h", CommanderAction.HOLD, True),
    ("k", CommanderAction.RESET_POSE, True),
])
def test_mode_keys(keys, key, action, stops):
    press(keys, "w")
    result = press(keys, key)
    assert result.actions == (action,)
    if stops:
        assert result.velocity == ZERO_VELOCITY
        assert keys.direction(Axis.X) == 0
    else:
        assert result.velocity is None
        assert keys.direction(Axis.X) == 1


def test_commander_action_names():
    assert CommanderAction.ARM.value == "setArm"
    assert CommanderAction.AUTO_RTL.value == "setAutoRTLMode"
    assert CommanderAction.OFFBOARD.value == "setOffboardMode"
    assert CommanderAction.HOLD.value == "setHoldMode"
    assert CommanderAction.RESET_POSE.value == "setModelStateDrone"
    assert CommanderAction.GOTO.value == "setControlPosMode"


def test_goto_sets_target_and_directional_key_cancels_it(keys):
    press(keys, "w")
    result = press(keys, "g 0 0 2")
    assert result.actions == (CommanderAction.GOTO,)
    assert result.goto == (0.0, 0.0, 2.0)
    assert result.velocity is None
    assert keys.goto_target == (0.0, 0.0, 2.0)
    assert keys.direction(Axis.X) == 0
    keys.finish_goto()
    assert keys.goto_target is None
    press(keys, "g -5 -2 4")
    assert press(keys, "Up").velocity == (0.0, 0.0, LIN, 0.0)
    assert keys.goto_target is None


@pytest.mark.parametrize("text", ["g 1e9 0 0", "g 0 -1e9 3", "g 0 0 10000.5", "g 8000 7000 2", "g 1e308 1e308 0"])
def test_goto_far_outside_the_workspace_refused(keys, text):
    press(keys, "w")
    with pytest.raises(KeyCommandError, match=r"point follow target \(.*\) is .* m from the local origin, beyond "
                                              r"the 10000 m any setpoint may be"):
        press(keys, text)
    assert keys.goto_target is None and keys.direction(Axis.X) == 1  # refused before anything changed


def test_goto_limit_is_the_bridges_setpoint_limit():
    # the simulated PX4 refuses position setpoints beyond this norm (uav_sim_bridge.fcu.setpoints)
    assert MAX_GOTO_DISTANCE == 10000.0
    assert parse_key_command("g 10000 0 0").point == (10000.0, 0.0, 0.0)  # on the limit: still a target
    assert parse_key_command("g -6000 -7000 3").point == (-6000.0, -7000.0, 3.0)


def test_goto_point_built_by_hand_is_checked_too(keys):
    with pytest.raises(KeyCommandError, match="beyond the 10000 m"):
        keys.apply(KeyCommand("g", (0.0, 2e4, 1.0)))
    with pytest.raises(KeyCommandError, match="not finite"):
        keys.apply(KeyCommand("g", (0.0, float("inf"), 1.0)))
    with pytest.raises(KeyCommandError, match="x, y and z in m"):
        check_goto_point((1.0, 2.0))
    assert keys.goto_target is None
    assert check_goto_point([1, 2, 3]) == (1.0, 2.0, 3.0)


def test_refusal_of_a_huge_message_stays_short():
    with pytest.raises(KeyCommandError) as info:
        parse_key_command("g 1 2 " + "x" * 100000)
    assert len(str(info.value)) < 200 and "..." in str(info.value)
    with pytest.raises(KeyCommandError) as info:
        parse_key_command("z" * 100000)
    assert len(str(info.value)) < 300


def test_speeds_must_be_positive():
    with pytest.raises(ValueError, match="linvel"):
        KeyControlState(0.0, 1.0, 1.0, 1.0)


# --- point follow completion ----------------------------------------------------------------------------

def test_point_reached_inside_box_and_slow():
    assert point_reached((0.05, -0.06, 2.07), (0.01, 0.02, 0.0), (0.0, 0.0, 2.0), 0.07, 0.04)


@pytest.mark.parametrize("position", [(0.08, 0.0, 2.0), (0.0, -0.08, 2.0), (0.0, 0.0, 1.92)])
def test_point_not_reached_outside_box_on_any_axis(position):
    assert not point_reached(position, (0.0, 0.0, 0.0), (0.0, 0.0, 2.0), 0.07, 0.04)


def test_point_not_reached_while_too_fast():
    # each component below vel_toll but the speed above it
    assert not point_reached((0.0, 0.0, 2.0), (0.03, 0.03, 0.0), (0.0, 0.0, 2.0), 0.07, 0.04)
    assert point_reached((0.0, 0.0, 2.0), (0.02, 0.02, 0.0), (0.0, 0.0, 2.0), 0.07, 0.04)


def test_point_reached_is_a_box_not_a_sphere():
    # 0.06 on each axis: outside a 0.07 sphere, inside the box
    assert point_reached((0.06, 0.06, 2.06), (0.0, 0.0, 0.0), (0.0, 0.0, 2.0), 0.07, 0.04)


def test_point_reached_checks_dimensions():
    with pytest.raises(ValueError):
        point_reached((0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.07, 0.04)
