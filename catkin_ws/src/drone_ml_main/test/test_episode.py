"""The control node's episode without ROS (thesis 5.1.3, tables 5.1 / 5.3): phases, reset and its patience, the
scan, target choice, lost rows, reaching, done reasons, setpoints."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import pytest

from drone_ml_main import protocol
from drone_ml_main.control.episode import RESET_PATIENCE_S, Episode, EpisodeConfig, FrameInput, Phase, SetpointKind
from drone_ml_main.control.guidance import GuidanceCommand, GuidanceMode
from drone_ml_main.memory.allocation import TargetAllocator
from drone_ml_main.memory.target_memory import TargetMemory
from drone_ml_main.rl.rewards import EpisodeRules


START = (0.0, 0.0, 2.5)
LAYOUT = [(5.0, -4.0), (8.0, 0.0), (11.0, 4.0), (14.0, 8.0), (17.0, 11.0)]


class FakeWorld:
    """Records what the episode asks of the world."""

    def __init__(self) -> None:
        self.placed: List[int] = []
        self.legs: List[Dict[str, Any]] = []
        self.logs: List[Tuple[str, str]] = []

    def place_targets(self, episode: int) -> List[Tuple[float, float]]:
        self.placed.append(episode)
        return list(LAYOUT)

    def true_uav_xy(self) -> Optional[List[float]]:
        return [1.25, -2.5]

    def log_leg(self, leg: Dict[str, Any]) -> None:
        self.legs.append(leg)

    def log(self, level: str, message: str) -> None:
        self.logs.append((level, message))


class ScriptedGuidance:
    """Stands in for TargetGuidance: the next command's mode and reached flag are set by the test."""

    def __init__(self) -> None:
        self.mode = GuidanceMode.VISUAL_NEAR
        self.reached = False
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def command(self, target: int, targ_LOC: Any, uav_xy: Any, yaw: float, pid_state: Any,
                velocity: Any) -> GuidanceCommand:
        return GuidanceCommand(vx=0.8, vy=-0.1, yaw_rate=0.05, mode=self.mode, reached=self.reached)


def frame(t: float, position=START, velocity=(0.0, 0.0, 0.0), yaw: float = 0.0, armed: bool = True,
          offboard: bool = True, on_ground: bool = False, noise=(0.0, 0.0), roll: float = 0.0) -> FrameInput:
    return FrameInput(t=t, position=tuple(position), noise_xy=noise, roll=roll, pitch=0.0, yaw=yaw,
                      velocity=tuple(velocity), armed=armed, offboard=offboard, on_ground=on_ground,
                      seen_xy=np.zeros((0, 2)), pid_state=np.zeros((0, 3)))


def make_episode(preinit: bool = True, lost_after: int = 3, drop_reached_row: bool = True,
                 workspace_detections: bool = True) -> Tuple[Episode, FakeWorld, ScriptedGuidance]:
    world, guidance = FakeWorld(), ScriptedGuidance()
    config = EpisodeConfig(start_point=START, start_yaw=0.0, yaw_rate_search=math.radians(30.0),
                           scan_amplitude=math.radians(60.0), pos_toll_RL=0.5, lost_after=lost_after,
                           drop_reached_row=drop_reached_row, workspace_detections=workspace_detections,
                           rules=EpisodeRules(time_limit_s=100.0))
    ep = Episode(config, TargetAllocator(), TargetMemory(), guidance, world, preinit_targets=preinit)
    return ep, world, guidance


def results(out) -> List[str]:
    return [body["result"] for body, _ in out.statuses]


def reset_and_scan(ep: Episode, t0: float = 0.0) -> float:
    """Reset at the start point (done in the frame that starts it), then a full scan; returns the scan's end."""
    assert results(ep.on_frame(frame(t0), protocol.ACTION_RESET)) == [protocol.RESULT_RESET_DONE]
    ep.on_frame(frame(t0 + 0.2), protocol.ACTION_SCAN)
    t_end = ep.scan_plan[-1][0]
    assert results(ep.on_frame(frame(t_end))) == [protocol.RESULT_SCAN_DONE]
    return t_end


def test_idle_holds_where_it_is_and_the_ground_when_disarmed() -> None:
    ep, _, _ = make_episode()
    ep.on_frame(frame(0.0, position=(3.0, 4.0, 1.0)))
    assert ep.phase is Phase.IDLE and ep.hold_xy == (3.0, 4.0)
    ep.on_frame(frame(0.1, position=(3.0, 4.0, 1.0), armed=False))
    sp = ep.setpoint(0.1, yaw=0.3)
    assert sp.kind is SetpointKind.POSITION_YAW and sp.position == (0.0, 0.0, 2.5) and sp.yaw == 0.0


def test_reset_flies_to_the_start_point_then_moves_the_cubes() -> None:
    ep, world, _ = make_episode()
    out = ep.on_frame(frame(1.0, position=(4.0, 0.0, 2.5), armed=False, offboard=False), protocol.ACTION_RESET)
    assert ep.phase is Phase.RESET and out.statuses == [] and not out.engage
    assert ep.setpoint(1.0, 0.0).position == START
    assert ep.on_frame(frame(1.3, position=(4.0, 0.0, 2.5), armed=False)).engage  # OFFBOARD + arm 0.3 s later
    ep.engaged()
    assert not ep.on_frame(frame(1.4, position=(2.0, 0.0, 2.5))).engage
    out = ep.on_frame(frame(2.0, position=(0.05, -0.05, 2.45), velocity=(0.05, 0.0, 0.0)))
    assert results(out) == [protocol.RESULT_RESET_DONE]
    body, state = out.statuses[0]
    assert body["true_targets"] == [list(xy) for xy in LAYOUT] and body["episode"] == 1 and body["seq"] == 1
    assert world.placed == [1] and ep.phase is Phase.HOVER and ep.hold_xy == (0.0, 0.0)
    np.testing.assert_allclose(ep.allocator.targ_LOC, LAYOUT)  # preinitialised (thesis 6.3.1)
    assert body["state_cam"] == np.round(state, 4).tolist()


def test_reset_uses_the_fcu_estimate_not_the_added_noise() -> None:
    ep, _, _ = make_episode()
    ep.on_frame(frame(0.0, position=(3.0, 0.0, 2.5)), protocol.ACTION_RESET)
    noisy = frame(0.1, position=(0.7, -0.6, 2.5), noise=(0.7, -0.6))  # believed 0.7 m off, FCU at the point
    assert results(ep.on_frame(noisy)) == [protocol.RESULT_RESET_DONE]


def test_reset_patience_relaxes_the_box_after_30_s() -> None:
    ep, _, _ = make_episode()
    ep.on_frame(frame(0.0, position=(3.0, 0.0, 2.5)), protocol.ACTION_RESET)
    wobbling = dict(position=(0.3, 0.2, 2.5), velocity=(0.3, 0.0, 0.0))  # outside 0.1 m / 0.1 m/s, inside 0.5
    assert ep.on_frame(frame(RESET_PATIENCE_S - 0.1, **wobbling)).statuses == []
    assert results(ep.on_frame(frame(RESET_PATIENCE_S, **wobbling))) == [protocol.RESULT_RESET_DONE]
    ep.on_frame(frame(40.0, position=(3.0, 0.0, 2.5)), protocol.ACTION_RESET)
    far = ep.on_frame(frame(40.0 + RESET_PATIENCE_S + 5.0, position=(0.8, 0.0, 2.5)))
    assert far.statuses == [] and ep.phase is Phase.RESET  # beyond pos_toll_RL: still flying back


def test_scan_turns_right_left_and_back_and_starts_the_clock_once() -> None:
    ep, _, _ = make_episode()
    t_end = reset_and_scan(ep)
    (t1, y1), (t2, y2), (t3, y3) = ep.scan_plan
    assert (y1, y2, y3) == pytest.approx((-math.radians(60), math.radians(60), 0.0))
    assert t1 - 0.2 == pytest.approx(2.0) and t2 - t1 == pytest.approx(4.0) and t3 - t2 == pytest.approx(2.0)
    assert ep.scan_yaw(0.2 + 1.0) == pytest.approx(-math.radians(30))
    assert ep.t_scan_end == t_end and ep.phase is Phase.HOVER
    ep.on_frame(frame(t_end + 1.0), protocol.ACTION_SCAN)  # a rescan does not restart the episode clock
    ep.on_frame(frame(ep.scan_plan[-1][0]))
    assert ep.t_scan_end == t_end


def test_target_choice_unknown_already_reached_and_chase() -> None:
    ep, _, guidance = make_episode(preinit=False)
    t = reset_and_scan(ep)
    assert results(ep.on_frame(frame(t + 0.1), 2)) == [protocol.RESULT_UNKNOWN_TARGET]
    ep.allocator.preinitialise(np.array(LAYOUT))
    ep.on_frame(frame(t + 0.2), 2)
    assert ep.phase is Phase.CHASE and ep.target == 2 and guidance.resets >= 1
    sp = ep.setpoint(t + 0.2, 0.0)
    assert sp.kind is SetpointKind.BODY_VELOCITY and sp.velocity[:2] == (0.8, -0.1) and sp.yaw_rate == 0.05
    guidance.reached = True
    assert results(ep.on_frame(frame(t + 0.3, position=(11.0, 3.0, 2.5)))) == [protocol.RESULT_REACHED]
    guidance.reached = False
    assert results(ep.on_frame(frame(t + 0.4), 2)) == [protocol.RESULT_ALREADY_REACHED]


def test_reaching_reports_truth_target_and_leg() -> None:
    ep, world, guidance = make_episode()
    t = reset_and_scan(ep)
    ep.on_frame(frame(t + 0.1, position=(1.0, 0.0, 2.5), yaw=0.5), 1)
    guidance.reached = True
    body, _ = ep.on_frame(frame(t + 6.1, position=(7.2, 0.1, 2.5))).statuses[0]
    assert body["result"] == protocol.RESULT_REACHED and body["target"] == 1
    assert body["uav_xy"] == [7.2, 0.1] and body["uav_true_xy"] == [1.25, -2.5] and body["target_xy"] == [8.0, 0.0]
    assert body["targets_reached"] == 1 and body["done_reason"] is None
    assert body["t_episode"] == pytest.approx(6.1)
    assert world.legs == [{"from_xy": [1.0, 0.0], "from_yaw": 0.5, "to_xy": [8.0, 0.0], "travel_time_s": 6.0}]
    assert ep.phase is Phase.HOVER and ep.hold_xy == (7.2, 0.1)
    sp = ep.setpoint(t + 6.2, yaw=0.4)
    assert sp.kind is SetpointKind.HOLD_XY_VZ and sp.position[:2] == (7.2, 0.1) and sp.yaw == 0.4


def test_the_fifth_target_ends_the_episode_all_target_reached() -> None:
    ep, _, guidance = make_episode()
    t = reset_and_scan(ep)
    for row in range(protocol.N_TARGETS):
        guidance.reached = False
        ep.on_frame(frame(t + row + 0.1), row)
        guidance.reached = True
        body, _ = ep.on_frame(frame(t + row + 0.5)).statuses[0]
    assert body["done_reason"] == protocol.ALL_TARGET_REACHED and ep.phase is Phase.DONE


def test_a_row_not_found_at_its_stored_position_is_forgotten() -> None:
    ep, world, guidance = make_episode(lost_after=3)
    t = reset_and_scan(ep)
    ep.on_frame(frame(t + 0.1), 0)
    guidance.mode = GuidanceMode.MEMORY_YAW  # memory guidance: the target is not in view
    over_it = dict(position=(5.5, -4.0, 2.5))
    ep.on_frame(frame(t + 0.2, **over_it))
    ep.on_frame(frame(t + 0.3, position=(9.0, -4.0, 2.5)))  # far from it: the count starts over
    assert ep.on_frame(frame(t + 0.4, **over_it)).statuses == []
    assert ep.on_frame(frame(t + 0.5, **over_it)).statuses == []
    body, _ = ep.on_frame(frame(t + 0.6, **over_it)).statuses[0]
    assert body["result"] == protocol.RESULT_UNKNOWN_TARGET and body["lost"] is True and body["target"] == 0
    assert not ep.allocator.targ_LOC_filled()[0] and ep.phase is Phase.HOVER
    assert world.logs and world.logs[-1][0] == "warn"


@pytest.mark.parametrize("drop", [True, False])
def test_a_followed_row_that_turns_into_a_reached_target_is_not_reached_twice(drop: bool) -> None:
    ep, world, guidance = make_episode(drop_reached_row=drop)
    t = reset_and_scan(ep)
    ep.on_frame(frame(t + 0.1), 1)
    guidance.reached = True
    assert results(ep.on_frame(frame(t + 1.0, position=(8.0, 0.0, 2.5)))) == [protocol.RESULT_REACHED]
    guidance.reached = False
    ep.on_frame(frame(t + 1.1), 2)
    assert ep.phase is Phase.CHASE and ep.target == 2
    # the allocation moves row 2's estimate onto the reached target (row 1 emptied): a merge under noise
    ep.allocator.preinitialise(np.array([LAYOUT[0], LAYOUT[1], (8.3, 0.2), LAYOUT[3], LAYOUT[4]]))
    ep.allocator.forget(1)
    guidance.reached = True  # the guidance would descend on the cube reached before
    body, _ = ep.on_frame(frame(t + 1.2, position=(8.0, 0.0, 2.5))).statuses[0]
    if not drop:  # the thesis: that cube counts a second time
        assert body["result"] == protocol.RESULT_REACHED and body["targets_reached"] == 1
        return
    assert body["result"] == protocol.RESULT_UNKNOWN_TARGET and body["lost"] is True and body["target"] == 2
    assert body["targets_reached"] == 1 and ep.phase is Phase.HOVER
    assert world.logs[-1][0] == "warn"


@pytest.mark.parametrize("inside_only", [True, False])
def test_detections_outside_the_workspace_stay_out_of_memory(inside_only: bool) -> None:
    ep, _, _ = make_episode(preinit=False, workspace_detections=inside_only)
    t = reset_and_scan(ep)
    seen = np.array([[5.0, -4.0], [23.5, 0.9]])  # the second beyond x_max = 22 m (a phantom)
    for k in range(40):
        ep.on_frame(dataclasses.replace(frame(t + 0.1 * (k + 1)), seen_xy=seen))
    filled = ep.allocator.targ_LOC[ep.allocator.targ_LOC_filled()]
    assert np.allclose(sorted(filled.tolist()), [[5.0, -4.0]] if inside_only else [[5.0, -4.0], [23.5, 0.9]])


@pytest.mark.parametrize("kwargs, reason", [
    (dict(position=(30.0, 0.0, 2.5)), protocol.IS_OUT_OF_BONDS),
    (dict(roll=math.radians(100.0)), protocol.IS_UPSIDE_DOWN),
    (dict(armed=False, on_ground=True), protocol.IS_DISARMED),
])
def test_table_5_3_checks_end_the_episode(kwargs: Dict[str, Any], reason: str) -> None:
    ep, _, _ = make_episode()
    t = reset_and_scan(ep)
    body, _ = ep.on_frame(frame(t + 1.0, **kwargs)).statuses[0]
    assert body["result"] == protocol.RESULT_EPISODE_DONE and body["done_reason"] == reason
    assert body["action"] == -1 and ep.phase is Phase.DONE


def test_time_is_up_counts_from_the_end_of_the_scan() -> None:
    ep, _, _ = make_episode()
    t = reset_and_scan(ep)
    assert ep.on_frame(frame(t + 99.9)).statuses == []
    body, _ = ep.on_frame(frame(t + 100.0)).statuses[0]
    assert body["done_reason"] == protocol.TIME_IS_UP and body["t_episode"] == pytest.approx(100.0)


def test_no_checks_before_the_first_scan() -> None:
    ep, _, _ = make_episode()
    ep.on_frame(frame(0.0), protocol.ACTION_RESET)
    assert ep.phase is Phase.HOVER and ep.t_scan_end is None
    assert ep.on_frame(frame(200.0, position=(0.0, 0.0, 2.5), armed=False, on_ground=True)).statuses == []


def test_unknown_actions_are_refused() -> None:
    ep, _, _ = make_episode()
    with pytest.raises(ValueError, match="unknown action 7"):
        ep.on_frame(frame(0.0), 7)


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="yaw_rate_search"):
        EpisodeConfig(yaw_rate_search=0.0)
    with pytest.raises(ValueError, match="lost_after"):
        EpisodeConfig(lost_after=-1)  # 0 is "never" (thesis mode)
