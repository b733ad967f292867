"""The control node's typed messages carry its records unchanged: a record sent as ControlDebug / EpisodeStatus and
read back (serialised and deserialised, as a subscriber or rosbag gets it) is the same record, to the JSON text."""
import io
import json
import math

import numpy as np
import pytest
import rospy

from drone_ml_main import protocol, thesis_mode
from drone_ml_main.msg import ControlDebug, EpisodeStatus
from drone_ml_main.protocol_messages import control_debug, debug_record, episode_status, status_record


def over_the_wire(msg):
    """The message as a subscriber receives it (arrays come back as tuples)."""
    buf = io.BytesIO()
    msg.serialize(buf)
    out = type(msg)()
    out.deserialize(buf.getvalue())
    return out


def chase_record():
    """A frame while chasing row 1, as actuate_RL_choice._publish_debug makes it (rounded numpy values)."""
    targ_LOC = np.zeros((5, 2))
    targ_LOC[:3] = [[4.12345678, -5.87654321], [7.65, -1.93], [11.2, 2.06]]
    pixel_coord = np.full((5, 2), -1.0)
    pixel_coord[0] = (84.5, 31.25)
    seen_xy = np.array([[7.6512, -1.9288]])
    return {"t": round(12.30000001, 4), "phase": "chase", "target": 1, "mode": "visual_far",
            "targ_LOC": np.round(targ_LOC, 4).tolist(), "pixel_coord": pixel_coord.tolist(), "seen": 1,
            "seen_xy": np.round(seen_xy, 4).tolist(), "cmd": [round(np.float64(1.23456), 4), -0.0, round(0.1, 4)],
            "vz_cmd": round(-0.03125, 4), "h_avg": 3.4821, "uav": [1.0, -2.5, 3.4999], "yaw": round(-0.7853981, 4),
            "noise": [0.0123, -0.0456], "pid_state": np.round(np.array([1.5, -0.25, 6.0001]), 4).tolist()}


def test_a_debug_record_comes_back_to_the_json_text():
    record = chase_record()
    msg = over_the_wire(control_debug(record, rospy.Time(12, 300000000), protocol.MAP_FRAME))
    assert isinstance(msg, ControlDebug)
    assert msg.header.stamp == rospy.Time(12, 300000000) and msg.header.frame_id == "map"
    assert json.dumps(debug_record(msg)) == json.dumps(record)
    # the plotted fields are plain numbers
    assert (msg.h_avg, msg.vx_cmd, msg.uav.z, msg.targ_LOC[2]) == (3.4821, 1.2346, 3.4999, 7.65)


def test_what_a_frame_lacks_is_nan_on_the_wire_and_none_in_the_record():
    record = dict(chase_record(), phase="scan", target=-1, mode=None, seen=0, seen_xy=[], h_avg=None,
                  pid_state=None)
    msg = over_the_wire(control_debug(record, rospy.Time(1), "map"))
    assert math.isnan(msg.h_avg) and all(math.isnan(v) for v in msg.pid_state) and msg.mode == ""
    back = debug_record(msg)
    assert json.dumps(back) == json.dumps(record)
    assert back["h_avg"] is None and back["pid_state"] is None and back["mode"] is None and back["seen_xy"] == []


def test_a_debug_record_of_the_wrong_shape_is_refused():
    with pytest.raises(Exception, match="expected 10 items"):  # genpy's SerializationError
        over_the_wire(control_debug(dict(chase_record(), targ_LOC=[[1.0, 2.0]]), rospy.Time(1), "map"))


def status_base(**extra):
    state_cam = np.zeros((6, 2))
    state_cam[0] = (100.0, 100.0)
    state_cam[5] = (3.21, -0.5)
    body = {"seq": 3, "action": 0, "result": protocol.RESULT_REACHED, "t": 20.1, "t_episode": 7.0,
            "targets_reached": 1, "episode": 1, "done_reason": None, "state_cam": np.round(state_cam, 4).tolist(),
            "fallbacks": {"pose_wait": 2, "action_wait": 0, "callback_error": 1, "param_server": 3}}
    body.update(extra)
    return body


@pytest.mark.parametrize("body", [
    status_base(target=0, uav_xy=[4.1, -5.9], uav_true_xy=[4.0, -6.0], target_xy=[4.126, -5.876]),
    status_base(result=protocol.RESULT_UNKNOWN_TARGET, target=2, lost=True),
    status_base(action=-1, result=protocol.RESULT_EPISODE_DONE, done_reason=protocol.TIME_IS_UP),
    status_base(action=protocol.ACTION_SCAN, result=protocol.RESULT_SCAN_DONE),
    status_base(action=protocol.ACTION_RESET, result=protocol.RESULT_RESET_DONE, targets_reached=0,
                true_targets=[[4.0, -6.0], [7.5, -2.0]], thesis_mode=True,
                switches=thesis_mode.effective(True, {"row_max_gaps": 2})),
], ids=["reached", "lost", "episode_done", "scan_done", "reset_done"])
def test_a_status_record_comes_back_as_it_was(body):
    msg = over_the_wire(episode_status(body, rospy.Time(20, 100000000), "map"))
    assert isinstance(msg, EpisodeStatus) and msg.header.stamp == rospy.Time(20, 100000000)
    assert status_record(msg) == body
    assert msg.fallback_pose_wait == 2 and msg.fallback_callback_error == 1 and msg.state_cam[0] == 100.0
    assert msg.fallback_param_server == 3


def test_a_reached_status_without_ground_truth_reads_as_none():
    body = status_base(target=0, uav_xy=[4.1, -5.9], uav_true_xy=None, target_xy=[4.126, -5.876])
    msg = over_the_wire(episode_status(body, rospy.Time(20), "map"))
    assert math.isnan(msg.uav_true_xy[0])
    back = status_record(msg)
    assert back.get("uav_true_xy") is None and back["uav_xy"] == [4.1, -5.9] and back["done_reason"] is None


def test_switches_travel_as_text_and_come_back_typed():
    values = thesis_mode.effective(False)
    msg = episode_status(status_base(result=protocol.RESULT_RESET_DONE, switches=values), rospy.Time(0), "map")
    texts = {kv.key: kv.value for kv in msg.switches}
    assert texts["cube_centres"] == "true" and texts["row_max_gaps"] == "5" and texts["far_yaw"] == "bearing"
    assert status_record(over_the_wire(msg))["switches"] == values
    msg.switches[0].value = "perhaps"
    with pytest.raises(ValueError, match="true or false"):
        status_record(msg)


def test_switch_values_parse_as_the_switch_type():
    assert thesis_mode.parse_value("merge_duplicates", "False") is False
    assert thesis_mode.parse_value("merge_duplicates", "1") is True
    assert thesis_mode.parse_value("lost_after_frames", "0") == 0
    assert thesis_mode.parse_value("episode_clock", "reset") == "reset"
    for value in thesis_mode.effective(True).values():
        assert thesis_mode.value_text(value) in ("false", "0", "1", "row", "pid_state", "reset")
    with pytest.raises(ValueError, match="must be a int"):
        thesis_mode.parse_value("row_max_gaps", "many")
    with pytest.raises(ValueError, match="unknown switch"):
        thesis_mode.parse_value("warp_drive", "true")


def test_a_status_from_a_bag_recorded_before_a_fallback_counter_existed_reads_it_as_0():
    """rosbag reads a message with the class of the bag's own definition: one without fallback_param_server."""
    import genpy.dynamic

    full = EpisodeStatus._full_text
    old_text = "\n".join(line for line in full.splitlines() if "fallback_param_server" not in line)
    assert old_text != full
    OldStatus = genpy.dynamic.generate_dynamic("drone_ml_main/EpisodeStatus", old_text)["drone_ml_main/EpisodeStatus"]
    new = episode_status(status_base(target=0, uav_xy=[4.1, -5.9], uav_true_xy=[4.0, -6.0], target_xy=[4.1, -5.9]),
                         rospy.Time(20), "map")
    old = OldStatus(**{name: getattr(new, name) for name in OldStatus.__slots__})
    assert status_record(over_the_wire(old))["fallbacks"] == {"pose_wait": 2, "action_wait": 0, "callback_error": 1,
                                                              "param_server": 0}
