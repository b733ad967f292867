"""The mission summary (results.summary): reach events matched to cubes, errors, success, the summary file."""
import json
from typing import Any, Dict, List

import numpy as np

from drone_ml_main.results.summary import EpisodeRecord, episode_summary, write_summary


TRUTH = [(4.0, -6.0), (7.5, -2.0), (11.0, 2.0), (14.5, 6.0), (18.0, 10.0)]
META = {"scenario": "vineyard_row", "policy": "nearest", "seed": 0, "noise_sigma": 0.0, "gps_noise_sigma": 1.0}


def _record(reached: List[Dict[str, Any]], done_reason: str, **kw: Any) -> EpisodeRecord:
    return EpisodeRecord(reset={"true_targets": TRUTH, "t": 0.0}, reached=reached, last=reached[-1],
                         done_reason=done_reason, steps=len(reached), wall_s=10.0, **kw)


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
    s = episode_summary(META, _record(reached, "all_target_reached"), TRUTH, np.array(believed))
    assert s["success"] and s["targets_reached"] == 5, s
    assert all(abs(t["reach_error_m"] - 0.0707) < 1e-3 for t in s["per_target"]), s["per_target"]
    assert abs(s["localization_error_m"]["mean"] - float(np.hypot(*drift))) < 1e-3, s["localization_error_m"]
    assert s["mission_time_s"] == 9.0 and s["real_time_factor"] == 1.4 and s["gps_noise_sigma"] == 1.0


def test_a_target_never_reached_is_reported_as_such() -> None:
    reached = [{"result": "reached", "t": 10.0 + i, "t_episode": 5.0 + i, "target": i,
                "target_xy": list(TRUTH[i]), "uav_true_xy": list(TRUTH[i])} for i in range(4)]
    s = episode_summary(META, _record(reached, "time_is_up", rescans=1), TRUTH, np.array(TRUTH))
    assert not s["success"] and s["targets_reached"] == 4 and s["rescans"] == 1, s
    assert s["per_target"][4]["reached_at_s"] is None and s["per_target"][4]["reach_error_m"] is None


def test_a_revisit_is_no_success_and_a_cube_never_located_counts_in_the_errors() -> None:
    reached = [{"result": "reached", "t": 1.0 + i, "t_episode": 1.0 + i, "target": i, "target_xy": list(TRUTH[i]),
                "uav_true_xy": list(TRUTH[i])} for i in range(5)]
    s = episode_summary(META, _record(reached, "all_target_reached", revisits=1), TRUTH, np.array(TRUTH))
    assert not s["success"]
    loc = np.array(TRUTH)
    loc[3] = 0.0  # cube 3 never located: its row stays empty and its error is its distance from the origin
    s = episode_summary(META, _record(reached, "all_target_reached"), TRUTH, loc)
    assert s["localization_error_m"]["max"] == round(float(np.hypot(*TRUTH[3])), 3)
    assert s["per_target"][3]["estimated_xy"] == [0.0, 0.0]


def test_summary_file_one_episode_or_several(tmp_path) -> None:
    assert write_summary("", [{"success": True}]) is None
    path = write_summary(str(tmp_path / "a"), [{"success": True, "x": 1}])
    assert json.loads(path.read_text()) == {"success": True, "x": 1}
    path = write_summary(str(tmp_path / "b"), [{"success": True}, {"success": False}])
    assert json.loads(path.read_text())["success_rate"] == 0.5
