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


def test_one_reach_event_counts_for_one_cube_even_when_two_stand_close() -> None:
    """Two cubes 0.8 m apart and one reach event between them: one cube reached, not two (one-to-one matching
    within pos_toll_RL); the summary says so and is no success."""
    truth = [(4.0, -6.0), (4.8, -6.0), (11.0, 2.0), (14.5, 6.0), (18.0, 10.0)]
    events = [{"result": "reached", "t": 10.0, "t_episode": 5.0, "target": 0, "target_xy": [4.35, -6.0],
               "uav_true_xy": [4.35, -6.0]}]
    events += [{"result": "reached", "t": 11.0 + i, "t_episode": 6.0 + i, "target": i, "target_xy": list(truth[i]),
                "uav_true_xy": list(truth[i])} for i in (2, 3, 4)]
    record = EpisodeRecord(reset={"true_targets": truth, "t": 0.0}, reached=events, last=events[-1],
                           done_reason="all_target_reached", steps=4, wall_s=10.0)
    s = episode_summary(META, record, truth, np.array(truth))
    reached = [t["reached_at_s"] is not None for t in s["per_target"]]
    assert reached.count(True) == 4 and reached[0] != reached[1], s["per_target"]
    assert s["targets_reached"] == 4 and not s["success"]


def test_the_summary_carries_its_schema_the_episode_time_and_the_fallbacks() -> None:
    reached = [{"result": "reached", "t": 10.0 + i, "t_episode": 5.0 + i, "target": i,
                "target_xy": list(TRUTH[i]), "uav_true_xy": list(TRUTH[i])} for i in range(4)]
    last = {"result": "episode_done", "t": 30.0, "t_episode": 25.0, "done_reason": "time_is_up"}
    record = EpisodeRecord(reset={"true_targets": TRUTH, "t": 0.0}, reached=reached, last=last,
                           done_reason="time_is_up", steps=5, wall_s=10.0,
                           fallbacks={"pose_wait": 0, "action_wait": 2, "lockstep_gate": 0})
    s = episode_summary(META, record, TRUTH, np.array(TRUTH))
    assert s["schema_version"] == 2 and s["mission_time_s"] == 8.0 and s["episode_time_s"] == 25.0, s
    assert s["fallbacks"] == {"pose_wait": 0, "action_wait": 2, "lockstep_gate": 0}
    assert s["real_time_factor"] == 3.0  # (30 - 0) sim s over the 10 wall s of the same interval
    assert s["cpu_ms_per_sim_s"] is None  # no launch was read


def test_the_summary_carries_the_cpu_of_each_process_of_the_launch() -> None:
    # two readings (CPU s) 5 sim s apart, the real-time factor's interval: ms of CPU per simulated second
    readings = ({"uav_sim_bridge": 1.0, "actuate_RL_choice": 2.0},
                {"uav_sim_bridge": 1.602, "actuate_RL_choice": 2.6625})
    s = episode_summary(META, _record([{"result": "reached", "t": 5.0, "t_episode": 5.0}], "time_is_up",
                                      launch_cpu=readings), TRUTH, np.array(TRUTH))
    assert s["cpu_ms_per_sim_s"] == {"actuate_RL_choice": 132.5, "uav_sim_bridge": 120.4}, s


def test_lockstep_share_splits_the_interval_between_two_readings() -> None:
    from drone_ml_main.results.summary import lockstep_share

    before = {"frames": 100, "held_s": 1.0, "wall_s": 5.0}
    after = {"frames": 600, "held_s": 5.5, "wall_s": 20.0}
    share = lockstep_share(before, after)
    assert share == {"frames": 500, "controller_ms_per_frame": 9.0, "simulator_ms_per_frame": 21.0}
    assert lockstep_share(None, after) is None and lockstep_share(after, after) is None  # no lockstep / no frame
