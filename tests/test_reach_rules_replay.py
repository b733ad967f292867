"""agri_uav/reach_rules_replay.py: the frames of a recorded mission where the reach rules act, from a bag written
here (no simulator)."""
from __future__ import annotations

import math
from pathlib import Path

import rosbag
import rospy

from drone_ml_main import protocol
from drone_ml_main.msg import ControlDebug, EpisodeStatus
from drone_ml_main.names import resolve

from agri_uav import reach_rules_replay as replay_tool


LOC = [(5.0, -4.0), (8.0, 0.0), (11.0, 4.0)]
SEEN, UNSEEN = [1.6, 0.0, 2.8], [math.nan] * 3


def debug(t: float, phase: str, target: int, pid_state, loc=LOC, seen=()) -> ControlDebug:
    rows = list(loc) + [(0.0, 0.0)] * (protocol.N_TARGETS - len(loc))
    return ControlDebug(t=t, phase=phase, target=target, targ_LOC=[c for xy in rows for c in xy], pid_state=pid_state,
                        seen_xy=[c for xy in seen for c in xy])


def status(t: float, result: str, target: int = -1, target_xy=(math.nan, math.nan)) -> EpisodeStatus:
    return EpisodeStatus(t=t, result=result, target=target, target_xy=list(target_xy))


def write_bag(path: Path) -> None:
    moved = [(8.2, 0.1), (0.0, 0.0), LOC[2]]  # row 0's estimate drifted onto the cube reached as row 1
    stream = [
        (1.0, status(1.0, protocol.RESULT_RESET_DONE)),
        (1.5, debug(1.5, "hover", -1, UNSEEN, seen=[LOC[0], (23.5, 0.9)])),  # x beyond x_max = 22 m
        (2.0, debug(2.0, "chase", 1, SEEN, seen=[LOC[1]])), (2.1, debug(2.1, "chase", 1, UNSEEN)),
        (2.2, debug(2.2, "chase", 1, SEEN)),
        (2.3, status(2.3, protocol.RESULT_REACHED, 1, LOC[1])), (2.3, debug(2.3, "hover", 1, SEEN)),  # 3 sightings
        (3.0, status(3.0, protocol.RESULT_REACHED, 2, LOC[2])), (3.0, debug(3.0, "hover", 2, SEEN)),  # 1 sighting
        (4.0, debug(4.0, "chase", 0, UNSEEN, moved)),
        # a new episode forgets the reached cubes; five unseen calls end visual guidance and its count
        (5.0, status(5.0, protocol.RESULT_RESET_DONE)), (6.0, debug(6.0, "chase", 1, SEEN)),
        *[(t, debug(t, "chase", 1, UNSEEN)) for t in (6.1, 6.2, 6.3, 6.4, 6.5)],
        (6.6, debug(6.6, "chase", 1, SEEN)),
        (6.7, status(6.7, protocol.RESULT_REACHED, 1, LOC[1])), (6.7, debug(6.7, "hover", 1, SEEN)),
    ]
    with rosbag.Bag(str(path), "w") as bag:
        for t, msg in stream:
            topic = protocol.STATUS_TOPIC if isinstance(msg, EpisodeStatus) else protocol.DEBUG_TOPIC
            bag.write(resolve(topic), msg, rospy.Time.from_sec(t))


def test_replay_finds_a_phantom_a_reach_seen_once_and_a_followed_row_holding_a_reached_target(tmp_path: Path) -> None:
    bag = tmp_path / "mission.bag"
    write_bag(bag)
    outside = ("detection_outside_workspace", 1.5, -1)
    assert replay_tool.replay(bag, confirm=3) == [outside, ("reach_seen_1", 3.0, 2), ("followed_row_reached", 4.0, 0),
                                                  ("reach_seen_2", 6.7, 1)]
    assert replay_tool.replay(bag, confirm=1) == [outside, ("followed_row_reached", 4.0, 0)]  # the thesis's reach
