"""The typed messages of the control node's two outputs, and the records they carry.

The control node (nodes/actuate_RL_choice.py) makes one record (a dict) per frontal frame and one per status; it
publishes them as ``drone_ml_main/ControlDebug`` on ``~debug`` (:data:`drone_ml_main.protocol.DEBUG_TOPIC`) and
``drone_ml_main/EpisodeStatus`` on :data:`drone_ml_main.protocol.STATUS_TOPIC`, whose fields rqt_plot, PlotJuggler
and ``rostopic echo -p`` read. The readers (the policy node, the markers, the plots, the golden missions) turn a
message back into the same record with :func:`debug_record` / :func:`status_record`, so what they compute from it
does not change. Pure: no ROS master; the message classes are imported where used.

In a message a value the record does not have is NaN (a position, h_avg, pid_state), -1 (target), "" (mode,
done_reason) or empty; :func:`debug_record` and :func:`status_record` give it back as None or an absent key, as
the node's record had it. Switch values travel as text (:func:`drone_ml_main.thesis_mode.value_text`).
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from drone_ml_main import protocol, thesis_mode


FALLBACKS = ("pose_wait", "action_wait", "callback_error", "param_server")
"""The control node's fallbacks counted in a status (EpisodeStatus fallback_<name>): bounded waits that ran out,
frames answered with a hold after an error, parameter reads the parameter server did not answer."""


def _flat(rows: Any) -> List[float]:
    """Rows [[x, y], ...] as one list of floats, row after row."""
    return [float(v) for v in np.asarray(rows, dtype=float).ravel()]


def _rows(values: Sequence[float], width: int = 2) -> List[List[float]]:
    """A flat field back as rows of ``width``."""
    values = list(values)
    return [values[i:i + width] for i in range(0, len(values), width)]


def _nan_if_none(values: Optional[Sequence[float]], n: int) -> List[float]:
    return [math.nan] * n if values is None else [float(v) for v in values]


def _none_if_nan(values: Sequence[float]) -> Optional[List[float]]:
    values = list(values)
    return None if all(math.isnan(v) for v in values) else values


def control_debug(record: Mapping[str, Any], stamp: Any, frame_id: str):
    """The ControlDebug message of one frontal frame's record (the keys of :func:`debug_record`).

    :param stamp: the frame's stamp (rospy.Time, sim time). :param frame_id: the map frame of the positions.
    """
    from drone_ml_main.msg import ControlDebug

    msg = ControlDebug()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.t, msg.phase, msg.target = record["t"], record["phase"], record["target"]
    msg.mode = record["mode"] or ""
    msg.targ_LOC, msg.pixel_coord = _flat(record["targ_LOC"]), _flat(record["pixel_coord"])
    msg.seen, msg.seen_xy = record["seen"], _flat(record["seen_xy"])
    msg.vx_cmd, msg.vy_cmd, msg.yaw_rate_cmd = record["cmd"]
    msg.vz_cmd = record["vz_cmd"]
    msg.h_avg = math.nan if record["h_avg"] is None else record["h_avg"]
    msg.uav.x, msg.uav.y, msg.uav.z = record["uav"]
    msg.yaw, msg.noise = record["yaw"], list(record["noise"])
    msg.pid_state = _nan_if_none(record["pid_state"], 3)
    return msg


def debug_record(msg: Any) -> Dict[str, Any]:
    """The record a ControlDebug message carries, as the control node made it (same keys, order and values):
    t (s), phase, target (-1 none), mode (None outside chase), targ_LOC (5 x [x, y] m), pixel_coord (5 x [u, v]
    px), seen, seen_xy (k x [x, y] m), cmd ([vx, vy] m/s, yaw rate rad/s), vz_cmd (m/s), h_avg (m or None), uav
    ([x, y, z] m), yaw (rad), noise ([dx, dy] m), pid_state ([y_cam, x_cam, distance] m or None)."""
    return {"t": msg.t, "phase": msg.phase, "target": msg.target, "mode": msg.mode or None,
            "targ_LOC": _rows(msg.targ_LOC), "pixel_coord": _rows(msg.pixel_coord),
            "seen": msg.seen, "seen_xy": _rows(msg.seen_xy),
            "cmd": [msg.vx_cmd, msg.vy_cmd, msg.yaw_rate_cmd], "vz_cmd": msg.vz_cmd,
            "h_avg": None if math.isnan(msg.h_avg) else msg.h_avg,
            "uav": [msg.uav.x, msg.uav.y, msg.uav.z], "yaw": msg.yaw, "noise": list(msg.noise),
            "pid_state": _none_if_nan(msg.pid_state)}


def episode_status(body: Mapping[str, Any], stamp: Any, frame_id: str):
    """The EpisodeStatus message of one status record (the keys of :func:`status_record`).

    :param stamp: the stamp of the frame whose handling produced it (rospy.Time, sim time).
    :param frame_id: the map frame of the positions.
    """
    from diagnostic_msgs.msg import KeyValue

    from drone_ml_main.msg import EpisodeStatus

    msg = EpisodeStatus()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.seq, msg.action, msg.result = body["seq"], body["action"], body["result"]
    msg.t, msg.t_episode = body["t"], body["t_episode"]
    msg.targets_reached, msg.episode = body["targets_reached"], body["episode"]
    msg.target, msg.lost = body.get("target", -1), bool(body.get("lost", False))
    msg.done_reason = body.get("done_reason") or ""
    msg.uav_xy, msg.uav_true_xy, msg.target_xy = (_nan_if_none(body.get(key), 2)
                                                  for key in ("uav_xy", "uav_true_xy", "target_xy"))
    msg.true_targets = _flat(body.get("true_targets", []))
    msg.state_cam = _flat(body["state_cam"])
    fallbacks = body.get("fallbacks", {})
    for name in FALLBACKS:
        setattr(msg, f"fallback_{name}", int(fallbacks.get(name, 0)))
    msg.thesis_mode = bool(body.get("thesis_mode", False))
    msg.switches = [KeyValue(key=name, value=thesis_mode.value_text(value))
                    for name, value in body.get("switches", {}).items()]
    return msg


def status_record(msg: Any) -> Dict[str, Any]:
    """The record an EpisodeStatus message carries, as the control node made it: seq, action, result, t (s),
    t_episode (s), targets_reached, episode, done_reason (None while the episode goes on), state_cam (6 x [x, y])
    and fallbacks always; target, lost, uav_xy, uav_true_xy, target_xy, true_targets where the status has them;
    thesis_mode and switches (typed values) on reset_done. ValueError for an unknown switch or value."""
    body: Dict[str, Any] = {"seq": msg.seq, "action": msg.action, "result": msg.result, "t": msg.t,
                            "t_episode": msg.t_episode, "targets_reached": msg.targets_reached,
                            "episode": msg.episode, "done_reason": msg.done_reason or None}
    if msg.target >= 0:
        body["target"] = msg.target
    if msg.lost:
        body["lost"] = True
    for key in ("uav_xy", "uav_true_xy", "target_xy"):
        xy = _none_if_nan(getattr(msg, key))
        if xy is not None:
            body[key] = xy
    if msg.true_targets:
        body["true_targets"] = _rows(msg.true_targets)
    body["state_cam"] = _rows(msg.state_cam)
    # a bag recorded before a counter existed reads it as 0 (rosbag builds the class from the bag's definition)
    body["fallbacks"] = {name: getattr(msg, f"fallback_{name}", 0) for name in FALLBACKS}
    if msg.result == protocol.RESULT_RESET_DONE:
        body["thesis_mode"] = msg.thesis_mode
        body["switches"] = {kv.key: thesis_mode.parse_value(kv.key, kv.value) for kv in msg.switches}
    return body
