"""iris_follow_targets' mission summary (no ROS master: the node's summarise() with a fake model service)."""
from types import SimpleNamespace
from typing import List

import numpy as np

from drone_ml_main.follow_targets import FollowTargets

TRUTH = [(4.0, -6.0), (7.5, -2.0), (11.0, 2.0), (14.5, 6.0), (18.0, 10.0)]


def _node(targ_LOC: List[List[float]]) -> FollowTargets:
    node = object.__new__(FollowTargets)  # summarise() needs only these three attributes
    node.meta = {"scenario": "vineyard_row", "policy": "nearest", "seed": 0, "noise_sigma": 0.0,
                 "gps_noise_sigma": 1.0}
    node.last_debug = {"targ_LOC": targ_LOC}

    def get_model(model_name: str, relative_entity_name: str) -> SimpleNamespace:
        x, y = TRUTH[int(model_name.split("_")[1])]
        return SimpleNamespace(success=True, pose=SimpleNamespace(position=SimpleNamespace(x=x, y=y)))

    node.get_model = get_model
    return node


def test_reach_events_are_matched_by_where_the_uav_truly_was() -> None:
    """GPS noise: the FCU's frame is drifted, so targ_LOC (and each event's target_xy) is 2.2 m off the cube.

    Matching events to cubes by target_xy loses them (2.2 m > 2 m); the UAV's true position when it declared a
    target reached is what tells which cube it was over.
    """
    drift = np.array([1.8, 1.3])
    believed = [list(np.array(t) + drift) for t in TRUTH]
    reached = [{"result": "reached", "t": 10.0 + i, "t_episode": 5.0 + i, "target": i,
                "target_xy": believed[i], "uav_true_xy": [TRUTH[i][0] + 0.05, TRUTH[i][1] - 0.05]}
               for i in range(5)]
    last = dict(reached[-1], done_reason="all_target_reached")
    s = _node(believed).summarise({"true_targets": TRUTH, "t": 0.0}, reached, last, "all_target_reached",
                                  revisits=0, rescans=0, steps=5, wall=10.0, t_reset=0.0)
    assert s["success"] and s["targets_reached"] == 5, s
    assert all(abs(t["reach_error_m"] - 0.0707) < 1e-3 for t in s["per_target"]), s["per_target"]
    assert abs(s["localization_error_m"]["mean"] - float(np.hypot(*drift))) < 1e-3, s["localization_error_m"]
    assert s["mission_time_s"] == 9.0


def test_a_target_never_reached_is_reported_as_such() -> None:
    reached = [{"result": "reached", "t": 10.0 + i, "t_episode": 5.0 + i, "target": i,
                "target_xy": list(TRUTH[i]), "uav_true_xy": list(TRUTH[i])} for i in range(4)]
    s = _node([list(t) for t in TRUTH]).summarise({"true_targets": TRUTH, "t": 0.0}, reached, reached[-1],
                                                  "time_is_up", revisits=0, rescans=1, steps=4, wall=10.0,
                                                  t_reset=0.0)
    assert not s["success"] and s["targets_reached"] == 4, s
    assert s["per_target"][4]["reached_at_s"] is None and s["per_target"][4]["reach_error_m"] is None
