"""x / y / yaw guidance of thesis 5.1.2, PID_buffer of 6.2.1 and the 5.3 nearest-target choice."""
import math

import numpy as np
import pytest

from drone_ml_main import params
from drone_ml_main.control.guidance import GuidanceMode, GuidanceParams, TargetGuidance, nearest_target


TARG_LOC = np.array([[-5.0, 5.0], [10.0, 0.5], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
STILL = (0.0, 0.0)


def test_params_from_yaml_match_table_5_2():
    p = GuidanceParams.from_params(params.load_params())
    assert (p.cct, p.camera_x_targ, p.pos_toll_outer, p.vel_toll_outer) == (7.0, 1.6, 0.07, 0.07)
    assert (p.p_tx, p.p_ty_far, p.p_ty_near) == (2.2, 35.0, 0.5)
    assert p.yaw_lim == pytest.approx(math.radians(15.0))
    assert p == GuidanceParams()


# --- memory guidance ---------------------------------------------------------------------------------------------

def test_memory_yaw_toward_a_target_behind_left_turns_ccw_without_moving():
    cmd = TargetGuidance().command(0, TARG_LOC, (0.0, 0.0), 0.0, None, STILL)
    assert cmd.mode is GuidanceMode.MEMORY_YAW
    assert cmd.yaw_rate > 0.0
    assert cmd.vx == 0.0 and cmd.vy == 0.0 and not cmd.reached


def test_memory_yaw_behind_right_turns_cw_and_wraps():
    targ = TARG_LOC.copy()
    targ[0] = (-5.0, -5.0)
    cmd = TargetGuidance().command(0, targ, (0.0, 0.0), math.radians(170.0), None, STILL)
    # yaw_des = -135 deg; from 170 deg the short way is +55 deg (CCW), through 180.
    assert cmd.yaw_rate == pytest.approx(math.radians(55.0))


def test_memory_forward_only_within_yaw_lim():
    g = TargetGuidance()
    yaw_des = math.atan2(0.5, 10.0)
    inside = g.command(1, TARG_LOC, (0.0, 0.0), yaw_des - math.radians(14.0), None, STILL)
    assert inside.mode is GuidanceMode.MEMORY_FORWARD
    assert inside.vx == pytest.approx(2.0) and inside.vy == 0.0
    assert inside.yaw_rate == pytest.approx(math.radians(14.0))  # p_yaw_memory = 1 1/s keeps turning
    outside = g.command(1, TARG_LOC, (0.0, 0.0), yaw_des - math.radians(16.0), None, STILL)
    assert outside.mode is GuidanceMode.MEMORY_YAW and outside.vx == 0.0


def test_memory_yaw_rate_is_limited():
    g = TargetGuidance(GuidanceParams(p_yaw_memory=10.0))
    cmd = g.command(0, TARG_LOC, (0.0, 0.0), 0.0, None, STILL)
    assert cmd.yaw_rate == pytest.approx(math.radians(90.0))


def test_empty_targ_LOC_row_not_seen_hovers():
    cmd = TargetGuidance().command(2, TARG_LOC, (0.0, 0.0), 0.0, None, STILL)
    assert (cmd.vx, cmd.vy, cmd.yaw_rate, cmd.mode) == (0.0, 0.0, 0.0, GuidanceMode.MEMORY_YAW)
    with pytest.raises(IndexError):
        TargetGuidance().command(5, TARG_LOC, (0.0, 0.0), 0.0, None, STILL)


# --- visual guidance ---------------------------------------------------------------------------------------------

def test_visual_x_command_brings_the_target_under_the_uav():
    g = TargetGuidance()
    ahead = g.command(1, TARG_LOC, (0.0, 0.0), 0.0, [0.6, 0.0, 4.0], STILL)   # y_cam < 1.6: target ahead
    assert ahead.vx == pytest.approx(2.2 * (1.6 - 0.6) / 4.0)
    behind = g.command(1, TARG_LOC, (0.0, 0.0), 0.0, [2.0, 0.0, 3.0], STILL)  # y_cam > 1.6: passed it
    assert behind.vx < 0.0


def test_visual_near_strafes_toward_the_target():
    cmd = TargetGuidance().command(1, TARG_LOC, (0.0, 0.0), 0.0, [1.0, 0.8, 4.0], STILL)  # right in the image
    assert cmd.mode is GuidanceMode.VISUAL_NEAR
    assert cmd.vy == pytest.approx(-0.5 * 0.8)  # body y is left: negative = move right
    assert cmd.yaw_rate == 0.0


def test_visual_far_yaws_toward_the_target():
    cmd = TargetGuidance().command(1, TARG_LOC, (0.0, 0.0), 0.0, [-2.0, 3.0, 12.0], STILL)
    assert cmd.mode is GuidanceMode.VISUAL_FAR
    assert cmd.vy == 0.0
    assert cmd.yaw_rate == pytest.approx(-math.radians(35.0) * math.asin(3.0 / 12.0))  # CW: turn right
    assert cmd.vx > 0.0
    left = TargetGuidance().command(1, TARG_LOC, (0.0, 0.0), 0.0, [-2.0, -3.0, 12.0], STILL)
    assert left.yaw_rate > 0.0


def test_cct_switches_near_and_far():
    g = TargetGuidance()
    assert g.command(1, TARG_LOC, (0, 0), 0.0, [0.0, 1.0, 6.99], STILL).mode is GuidanceMode.VISUAL_NEAR
    assert g.command(1, TARG_LOC, (0, 0), 0.0, [0.0, 1.0, 7.0], STILL).mode is GuidanceMode.VISUAL_FAR


def test_visual_commands_are_limited():
    g = TargetGuidance(GuidanceParams(vxy_limit=0.5))
    cmd = g.command(1, TARG_LOC, (0, 0), 0.0, [-3.0, 5.0, 6.0], STILL)
    assert cmd.vx == 0.5 and cmd.vy == -0.5
    with pytest.raises(ValueError):
        g.command(1, TARG_LOC, (0, 0), 0.0, [1.0, 0.0, 0.0], STILL)


def test_reached_needs_position_and_speed_inside_the_tolerances():
    g = TargetGuidance()
    on_top = [1.6 + 0.05, -0.06, 2.8]
    slow_map = (0.03, -0.04)
    reached = g.command(1, TARG_LOC, (10.0, 0.5), 0.3, on_top, slow_map)
    assert reached.reached and (reached.vx, reached.vy, reached.yaw_rate) == (0.0, 0.0, 0.0)
    assert not g.command(1, TARG_LOC, (10.0, 0.5), 0.3, [1.6 + 0.08, 0.0, 2.8], STILL).reached
    assert not g.command(1, TARG_LOC, (10.0, 0.5), 0.3, [1.6, 0.08, 2.8], STILL).reached
    # Speed measured in the map, checked in the command frame: 0.1 m/s north at yaw 90 deg is 0.1 m/s forward.
    assert not g.command(1, TARG_LOC, (10.0, 0.5), math.radians(90.0), on_top, (0.0, 0.1)).reached
    # 0.06 m/s along both map axes is 0.085 m/s forward at yaw 45 deg: too fast.
    assert g.command(1, TARG_LOC, (10.0, 0.5), 0.0, on_top, (0.06, 0.06)).reached
    assert not g.command(1, TARG_LOC, (10.0, 0.5), math.radians(45.0), on_top, (0.06, 0.06)).reached


# --- PID_buffer --------------------------------------------------------------------------------------------------

def test_pid_buffer_delays_the_visual_to_memory_switch_by_five_requests():
    g = TargetGuidance()
    visual = g.command(0, TARG_LOC, (0.0, 0.0), 0.0, [1.0, 0.8, 4.0], STILL)
    assert visual.mode is GuidanceMode.VISUAL_NEAR
    for n in range(1, 5):
        held = g.command(0, TARG_LOC, (0.0, 0.0), 0.0, None, STILL)
        assert held == visual, f"request {n} must not switch"
        assert g.PID_buffer == n
    switched = g.command(0, TARG_LOC, (0.0, 0.0), 0.0, None, STILL)
    assert switched.mode is GuidanceMode.MEMORY_YAW
    assert g.PID_buffer == 0 and not g.in_visual_mode


def test_pid_buffer_counts_consecutive_requests_only():
    g = TargetGuidance()
    seen = [1.0, 0.8, 4.0]
    g.command(0, TARG_LOC, (0, 0), 0.0, seen, STILL)
    for _ in range(4):
        g.command(0, TARG_LOC, (0, 0), 0.0, None, STILL)
    assert g.command(0, TARG_LOC, (0, 0), 0.0, seen, STILL).mode is GuidanceMode.VISUAL_NEAR  # seen again
    assert g.PID_buffer == 0
    for _ in range(4):
        assert g.command(0, TARG_LOC, (0, 0), 0.0, None, STILL).mode.is_visual


def test_memory_to_visual_is_immediate_and_new_target_resets():
    g = TargetGuidance()
    assert g.command(0, TARG_LOC, (0, 0), 0.0, None, STILL).mode is GuidanceMode.MEMORY_YAW
    assert g.command(0, TARG_LOC, (0, 0), 0.0, [1.0, 0.8, 4.0], STILL).mode is GuidanceMode.VISUAL_NEAR
    # Another target selected: no held visual command from the previous one.
    assert g.command(1, TARG_LOC, (0, 0), 0.0, None, STILL).mode is GuidanceMode.MEMORY_FORWARD


def test_held_command_never_reports_reached():
    g = TargetGuidance()
    assert g.command(1, TARG_LOC, (10.0, 0.5), 0.0, [1.6, 0.0, 2.8], STILL).reached
    held = g.command(1, TARG_LOC, (10.0, 0.5), 0.0, None, STILL)
    assert not held.reached and held.mode.is_visual


def test_a_reach_needs_the_target_seen_on_reach_confirm_frames_calls():
    g = TargetGuidance(GuidanceParams(reach_confirm_frames=3))
    on_top = [1.6, 0.0, 2.8]
    first = g.command(1, TARG_LOC, (10.0, 0.5), 0.0, on_top, STILL)
    assert not first.reached and first.mode.is_visual and (first.vx, first.vy) == (0.0, 0.0)  # hovers, waits
    assert not g.command(1, TARG_LOC, (10.0, 0.5), 0.0, on_top, STILL).reached
    assert g.command(1, TARG_LOC, (10.0, 0.5), 0.0, on_top, STILL).reached
    # two sightings, then nothing: back to memory guidance at the 5th unseen call, and the count starts over
    for _ in range(2):
        g.command(2, TARG_LOC, (10.0, 0.5), 0.0, on_top, STILL)
    for _ in range(5):
        g.command(2, TARG_LOC, (10.0, 0.5), 0.0, None, STILL)
    assert not g.in_visual_mode
    assert not g.command(2, TARG_LOC, (10.0, 0.5), 0.0, on_top, STILL).reached
    # sightings held over by PID_buffer (fewer than 5 unseen calls) keep counting
    for _ in range(4):
        g.command(2, TARG_LOC, (10.0, 0.5), 0.0, None, STILL)
    assert g.command(2, TARG_LOC, (10.0, 0.5), 0.0, on_top, STILL).reached is False  # the 2nd sighting
    assert g.command(2, TARG_LOC, (10.0, 0.5), 0.0, on_top, STILL).reached
    with pytest.raises(ValueError):
        GuidanceParams(reach_confirm_frames=0)


# --- closed loop sanity ------------------------------------------------------------------------------------------

def fly(target_xy, yaw0: float, steps: int = 600):
    """Kinematic UAV at 10 Hz following the commands, 55 deg camera (90 deg HFOV, 112 x 168) seeing a fixed target.

    The camera height above the target is the one for which camera_x_targ = 1.6 m means "on top". Returns the
    final map position and the modes used, stopping at the first reached command.
    """
    pitch = math.radians(55.0)
    h = 1.6 / math.cos(pitch)
    f = 56.0  # px, (112 / 2) / tan(45 deg)
    targ_LOC = np.zeros((5, 2))
    targ_LOC[0] = target_xy
    pos, vel, yaw = np.zeros(2), np.zeros(2), yaw0
    g, modes = TargetGuidance(), []
    for _ in range(steps):
        c, s = math.cos(yaw), math.sin(yaw)
        rel = np.asarray(target_xy) - pos
        fwd, left = c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]
        p_opt = np.array([-left, -fwd * math.sin(pitch) + h * math.cos(pitch),
                          fwd * math.cos(pitch) + h * math.sin(pitch)])
        in_view = p_opt[2] > 0.1 and abs(f * p_opt[0] / p_opt[2]) < 56 and abs(f * p_opt[1] / p_opt[2]) < 84
        pid = [p_opt[1], p_opt[0], float(np.linalg.norm(p_opt))] if in_view else None
        cmd = g.command(0, targ_LOC, pos, yaw, pid, vel)
        modes.append(cmd.mode)
        if cmd.reached:
            return pos, modes
        vel = np.array([c * cmd.vx - s * cmd.vy, s * cmd.vx + c * cmd.vy])
        pos, yaw = pos + 0.1 * vel, yaw + 0.1 * cmd.yaw_rate
    return None, modes


@pytest.mark.parametrize("target, modes_needed", [
    ((-8.0, 6.0), {GuidanceMode.MEMORY_YAW, GuidanceMode.VISUAL_FAR, GuidanceMode.VISUAL_NEAR}),  # behind-left
    ((20.0, -5.0), {GuidanceMode.VISUAL_FAR, GuidanceMode.VISUAL_NEAR}),
], ids=["behind_left", "far_right"])
def test_closed_loop_reaches_the_target(target, modes_needed):
    pos, modes = fly(target, 0.0)
    assert pos is not None, "target not reached in 60 s"
    np.testing.assert_allclose(pos, target, atol=0.15)
    assert modes_needed <= set(modes)


# --- nearest_target ----------------------------------------------------------------------------------------------

def test_nearest_target_skips_reached_and_empty_rows():
    state_cam = np.array([[100.0, 100.0], [10.0, 0.5], [4.0, -3.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    assert nearest_target(state_cam, (1.0, 1.0)) == 2
    state_cam[2] = 100.0
    assert nearest_target(state_cam, (1.0, 1.0)) == 1
    state_cam[1] = 100.0
    assert nearest_target(state_cam, (1.0, 1.0)) == -1


def test_nearest_target_y_zero_is_a_real_target():
    state_cam = np.array([[8.0, 0.0], [12.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert nearest_target(state_cam, (11.0, 0.0)) == 1
