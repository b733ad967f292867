"""A recorded mission bag read into arrays (:func:`load_bag`): the control node's debug frames, the episode
statuses, the FCU and true UAV poses and the true cube positions, all in the vehicle's ``map`` frame (the
simulator's ground truth and model states are in ``world``: the bag's /tf_static world -> map moves them, REP-105);
the topics of a mission flown in a namespace (:func:`mission_topics`). The figures (results/figures.py) and the
analysis (results/analysis.py) start from its :class:`MissionData`.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from drone_ml_main.names import VehicleNames, mission_namespace, resolve_in
from drone_ml_main.protocol import DEBUG_TOPIC, GROUND_TRUTH_TOPIC, N_TARGETS, RESULT_RESET_DONE, STATUS_TOPIC
from drone_ml_main.protocol_messages import debug_record, status_record


def mission_topics(ns: str = "") -> Dict[str, str]:
    """kind (debug, models, status, pose, odom, tf_static) -> the topic a bag of a mission flown in namespace ``ns``
    holds it under (agri_uav/mission.py, mission.launch ns; "" the root); Gazebo's model states and tf stay global."""
    return {"debug": resolve_in(DEBUG_TOPIC, ns), "models": "/gazebo/model_states", "tf_static": "/tf_static",
            "status": resolve_in(STATUS_TOPIC, ns), "odom": resolve_in(GROUND_TRUTH_TOPIC, ns),
            "pose": resolve_in(VehicleNames().mavros("local_position/pose"), ns)}


@dataclass
class MissionData:
    """What the figures need from one bag, as arrays (time: simulated s)."""

    bag: Path
    debug: List[Dict[str, Any]]
    pose_t: np.ndarray                 # (P,)
    pose_xyz: np.ndarray               # (P, 3) FCU estimate, map ENU, m
    truth_t: np.ndarray                # (Q,)
    truth_xyz: np.ndarray              # (Q, 3) true pose, map ENU, m
    targets_t: np.ndarray              # (M,) times of true cube positions (model_states, reset_done)
    targets_xy: np.ndarray             # (M, 5, 2) true cube positions, nan where unknown
    status: List[Dict[str, Any]]
    summary: Optional[Dict[str, Any]] = None

    @property
    def debug_t(self) -> np.ndarray:
        return np.array([float(d["t"]) for d in self.debug], dtype=float)


def _target_index(name: str) -> int:
    if name.startswith("target_"):
        try:
            return int(name[len("target_"):])
        except ValueError:
            return -1
    return -1


def load_bag(path: Any, summary_path: Optional[Any] = None) -> MissionData:
    """Read a mission bag. FileNotFoundError: no such bag; ValueError: not a bag, or no control-node debug data."""
    bag_path = Path(path)
    if not bag_path.is_file():
        raise FileNotFoundError(f"no mission bag at {bag_path}")
    if bag_path.stat().st_size == 0:
        raise ValueError(f"mission bag {bag_path} is empty (0 bytes)")
    import rosbag  # Debian's rosbag; imported here so `--help` works without ROS

    try:
        bag = rosbag.Bag(str(bag_path))
    except Exception as exc:  # rosbag.ROSBagException, ROSBagUnindexedException, ...
        raise ValueError(f"cannot read {bag_path} as a rosbag: {exc}") from exc
    with bag:
        try:  # the mission's namespace: where its control node's debug stream is
            topics = mission_topics(mission_namespace(bag.get_type_and_topic_info().topics))
        except ValueError as exc:
            raise ValueError(f"mission bag {bag_path}: {exc}: nothing to plot (was the control node running while "
                             f"it recorded?)") from exc
        streams = _Streams()
        for topic, msg, stamp in bag.read_messages(topics=list(topics.values())):
            streams.add(topics, topic, msg, stamp)
    if not streams.debug:
        raise ValueError(f"mission bag {bag_path} has no {topics['debug']} messages: nothing to plot "
                         f"(was the control node running while it recorded?)")
    return streams.mission_data(bag_path, _read_summary(bag_path, summary_path))


@dataclass
class _Streams:
    """The messages of a bag as load_bag reads them, in bag order, per kind."""

    debug: List[Dict[str, Any]] = field(default_factory=list)
    status: List[Dict[str, Any]] = field(default_factory=list)
    pose_t: List[float] = field(default_factory=list)
    pose_xyz: List[Tuple[float, float, float]] = field(default_factory=list)
    truth_t: List[float] = field(default_factory=list)
    truth_xyz: List[Tuple[float, float, float]] = field(default_factory=list)
    # (t, x y of each cube, in world: model states; else map: the statuses'), in bag order
    targ_events: List[Tuple[float, np.ndarray, bool]] = field(default_factory=list)
    origin: Tuple[float, float, float] = (0.0, 0.0, 0.0)  # map's origin in the world (/tf_static world -> map)
    map_frame: str = VehicleNames().map_frame

    def add(self, topics: Dict[str, str], topic: str, msg: Any, stamp: Any) -> None:
        """File one message of ``topic`` (:func:`mission_topics` names the kinds); ``stamp``: its bag time."""
        if topic == topics["debug"]:
            self.debug.append(debug_record(msg))
        elif topic == topics["status"]:
            self._add_status(status_record(msg))
        elif topic == topics["models"]:
            self._add_models(msg, stamp)
        elif topic == topics["pose"]:
            p = msg.pose.position
            self.pose_t.append(msg.header.stamp.to_sec() or stamp.to_sec())
            self.pose_xyz.append((p.x, p.y, p.z))
        elif topic == topics["tf_static"]:
            for t in msg.transforms:
                if t.header.frame_id.lstrip("/") == "world" and t.child_frame_id.lstrip("/") == self.map_frame:
                    v = t.transform.translation
                    self.origin = (v.x, v.y, v.z)
        elif topic == topics["odom"]:
            p = msg.pose.pose.position
            self.truth_t.append(msg.header.stamp.to_sec() or stamp.to_sec())
            self.truth_xyz.append((p.x, p.y, p.z))

    def _add_status(self, s: Dict[str, Any]) -> None:
        """A status; a reset_done's true_targets are a true-cube event too."""
        self.status.append(s)
        if s["result"] == RESULT_RESET_DONE and s.get("true_targets"):
            xy = np.full((N_TARGETS, 2), np.nan)
            for i, p in enumerate(s["true_targets"][:N_TARGETS]):
                xy[i] = p[:2]
            self.targ_events.append((float(s["t"]), xy, False))

    def _add_models(self, msg: Any, stamp: Any) -> None:
        """Gazebo's model states: the target cubes' x, y (an event only when it names one)."""
        xy = np.full((N_TARGETS, 2), np.nan)
        for name, pose in zip(msg.name, msg.pose):
            i = _target_index(name)
            if 0 <= i < N_TARGETS:
                xy[i] = (pose.position.x, pose.position.y)
        if np.any(np.isfinite(xy)):
            self.targ_events.append((stamp.to_sec(), xy, True))

    def mission_data(self, bag_path: Path, summary: Optional[Dict[str, Any]]) -> MissionData:
        """The streams sorted by time, as arrays, the world's moved into map."""
        self.debug.sort(key=lambda d: float(d["t"]))
        self.status.sort(key=lambda s: float(s.get("t", 0.0)))
        shift = np.asarray(self.origin, dtype=float)
        events = sorted(((t, xy - shift[:2] if world else xy) for t, xy, world in self.targ_events), key=lambda e: e[0])
        truth = _rows(self.truth_xyz, 3) - shift
        return MissionData(
            bag=bag_path, debug=self.debug,
            pose_t=np.asarray(self.pose_t, dtype=float), pose_xyz=_rows(self.pose_xyz, 3),
            truth_t=np.asarray(self.truth_t, dtype=float), truth_xyz=truth,
            targets_t=np.array([e[0] for e in events], dtype=float),
            targets_xy=(np.stack([e[1] for e in events]) if events else np.zeros((0, N_TARGETS, 2))),
            status=self.status, summary=summary)


def _rows(values: List, width: int) -> np.ndarray:
    """``values`` as a (N, width) float array; (0, width) when there are none."""
    return np.asarray(values, dtype=float).reshape(-1, width) if values else np.zeros((0, width))


def _read_summary(bag_path: Path, summary_path: Optional[Any]) -> Optional[Dict[str, Any]]:
    """The mission's summary.json (``summary_path``, default next to the bag); None when absent or not JSON."""
    candidate = Path(summary_path) if summary_path is not None else bag_path.parent / "summary.json"
    if candidate.is_file():
        try:
            return json.loads(candidate.read_text())
        except ValueError:
            return None
    return None


def true_targets_at(data: MissionData, t: np.ndarray) -> np.ndarray:
    """(len(t), 5, 2) true cube positions at times t: the last known one at or before t (the first one before it)."""
    t = np.asarray(t, dtype=float)
    out = np.full((t.size, N_TARGETS, 2), np.nan)
    if data.targets_t.size == 0:
        return out
    # Hold each cube's last finite value forward in the event list.
    held = data.targets_xy.copy()
    for k in range(1, held.shape[0]):
        missing = ~np.isfinite(held[k])
        held[k][missing] = held[k - 1][missing]
    idx = np.searchsorted(data.targets_t, t, side="right") - 1
    idx = np.clip(idx, 0, held.shape[0] - 1)
    return held[idx]
