"""rviz markers of a mission: the remembered targets (targ_LOC) beside the true cubes, and the flown path.

Node ``mission_markers`` (scripts/mission_markers.py, or ``python -m drone_ml_main.mission_markers``).

Subscribed:
    /actuate_RL_choice/debug            std_msgs/String, the control node's per-frame JSON: targ_LOC (5 x 2, map ENU,
                                        [0, 0] = empty row), target (the chosen row, -1 none), uav [x, y, z] (the
                                        position the control node used: FCU pose + the thesis 6.2.1 noise)
    /gazebo/model_states                gazebo_msgs/ModelStates: true cube poses target_0..4
    /uav_sim_bridge/ground_truth/odom   nav_msgs/Odometry: the true UAV pose (the flown path)
Published:
    /mission_markers   visualization_msgs/MarkerArray, frame ``map``:
                           ns "targ_LOC"       one SPHERE per filled targ_LOC row (id = row), coloured as the true
                                               target it is matched to (nearest, one to one; row colour before any
                                               truth is known); the chosen row is drawn larger
                           ns "targ_LOC_text"  one TEXT_VIEW_FACING per filled row: "row r: T<n> (x, y)"
                           ns "true_targets"   one CUBE (1 m, translucent) per true target (id = cube index)
                           ns "uav_used"       one SPHERE at the position the control node used (shows the noise)
                       each array starts with a DELETEALL marker, so emptied rows disappear.
    /mission_path      nav_msgs/Path, frame ``map``: the true trajectory, decimated (a pose every ~min_dist m or
                       max_dt s, at most max_poses poses).
Colours (thesis 6.1.2, the same as drone_ml_main.plots): target 1 red, 2 blue, 3 green, 4 magenta, 5 black.

Private ROS params: ~rate (2.0 Hz, most marker arrays per second of ROS time), ~path_min_dist (0.1 m),
~path_max_dt (1.0 s), ~path_max_poses (5000), ~frame_id (map).

The marker building is in pure functions (:func:`build_markers`, :func:`build_path`, :class:`PathDecimator`,
:func:`true_targets_from_model_states`, :func:`match_rows_to_targets`), testable without a master.
"""
from __future__ import annotations

import itertools
import json
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

N_TARGETS = 5
TARGET_RGB: Tuple[Tuple[float, float, float], ...] = (
    (1.0, 0.0, 0.0),   # 1 red
    (0.0, 0.0, 1.0),   # 2 blue
    (0.0, 0.6, 0.0),   # 3 green
    (1.0, 0.0, 1.0),   # 4 magenta
    (0.0, 0.0, 0.0),   # 5 black
)
UNMATCHED_RGB = (0.6, 0.6, 0.6)
CUBE_EDGE_M = 1.0
SPHERE_M = 0.6
CHOSEN_SPHERE_M = 0.9
TEXT_M = 0.8
TEXT_Z_OFFSET_M = 1.4

NS_ROWS = "targ_LOC"
NS_TEXT = "targ_LOC_text"
NS_TRUE = "true_targets"
NS_UAV = "uav_used"


def target_colour(k: int, alpha: float = 1.0) -> Tuple[float, float, float, float]:
    """(r, g, b, a) of target index k (0-based); grey for k outside 0..4."""
    rgb = TARGET_RGB[k] if 0 <= k < len(TARGET_RGB) else UNMATCHED_RGB
    return (rgb[0], rgb[1], rgb[2], float(alpha))


def row_filled(xy: Sequence[float]) -> bool:
    """A targ_LOC row holds a position: not [0, 0] (empty) and not the [100, 100] reached flag, finite."""
    if xy is None or len(xy) < 2:
        return False
    x, y = float(xy[0]), float(xy[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        return False
    if abs(x) < 1e-9 and abs(y) < 1e-9:
        return False
    return not (abs(x) >= 99.0 and abs(y) >= 99.0)


def match_rows_to_targets(targ_LOC: Sequence[Sequence[float]],
                          true_xy: Dict[int, Sequence[float]]) -> Dict[int, int]:
    """{row: target index}: filled rows matched one to one to the true cubes, minimum total distance (exhaustive).

    Rows are not targets (the allocation may move a target to another row, thesis 6.1.4), so the colour of a row
    is the colour of the cube it is nearest to in this one-to-one sense. Rows left over stay unmatched.
    """
    rows = [r for r, xy in enumerate(targ_LOC) if row_filled(xy)]
    cubes = sorted(k for k, xy in true_xy.items() if xy is not None)
    if not rows or not cubes:
        return {}

    def d(r: int, k: int) -> float:
        return math.hypot(float(targ_LOC[r][0]) - float(true_xy[k][0]), float(targ_LOC[r][1]) - float(true_xy[k][1]))

    best: List[Tuple[int, int]] = []
    best_cost = math.inf
    if len(rows) <= len(cubes):
        for perm in itertools.permutations(cubes, len(rows)):
            cost = sum(d(r, k) for r, k in zip(rows, perm))
            if cost < best_cost - 1e-12:
                best, best_cost = list(zip(rows, perm)), cost
    else:
        for perm in itertools.permutations(rows, len(cubes)):
            cost = sum(d(r, k) for r, k in zip(perm, cubes))
            if cost < best_cost - 1e-12:
                best, best_cost = list(zip(perm, cubes)), cost
    return {r: k for r, k in best}


def true_targets_from_model_states(names: Sequence[str], poses: Sequence[Any]) -> Dict[int, Tuple[float, float, float]]:
    """{cube index: (x, y, z)} from a gazebo_msgs/ModelStates' name and pose lists (models ``target_<i>``)."""
    out: Dict[int, Tuple[float, float, float]] = {}
    for name, pose in zip(names, poses):
        if not name.startswith("target_"):
            continue
        try:
            i = int(name[len("target_"):])
        except ValueError:
            continue
        p = pose.position
        out[i] = (float(p.x), float(p.y), float(p.z))
    return out


def parse_debug(data: str) -> Optional[Dict[str, Any]]:
    """The control node's debug JSON as a dict, or None when it is not one."""
    try:
        d = json.loads(data)
    except (TypeError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def _marker(ns: str, mid: int, mtype: int, frame_id: str, stamp: Any, xyz: Sequence[float],
            scale: Sequence[float], rgba: Sequence[float]):
    from visualization_msgs.msg import Marker

    m = Marker()
    m.header.frame_id = frame_id
    if stamp is not None:
        m.header.stamp = stamp
    m.ns, m.id, m.type, m.action = ns, int(mid), mtype, Marker.ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(c) for c in xyz)
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = (float(c) for c in scale)
    m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in rgba)
    m.frame_locked = False
    return m


def build_markers(targ_LOC: Optional[Sequence[Sequence[float]]],
                  true_targets: Optional[Dict[int, Sequence[float]]] = None,
                  chosen: int = -1, uav: Optional[Sequence[float]] = None, frame_id: str = "map",
                  stamp: Any = None, marker_z: Optional[float] = None):
    """visualization_msgs/MarkerArray for one moment of the mission (see the module docstring for the namespaces).

    ``targ_LOC``: rows [x, y] (m, map ENU). ``true_targets``: {cube index: (x, y[, z])} (z = the cube centre; 0.5 m
    when missing). ``chosen``: the row the control node chases (-1 none). ``uav``: [x, y, z] the position the
    control node used, or None. ``marker_z``: height of the targ_LOC spheres (default: the matched cube's z, else
    0.5 m). ``stamp``: header stamp (None = time 0, i.e. "latest" for rviz).
    """
    from visualization_msgs.msg import Marker, MarkerArray

    arr = MarkerArray()
    clear = Marker()
    clear.header.frame_id = frame_id
    if stamp is not None:
        clear.header.stamp = stamp
    clear.action = Marker.DELETEALL
    arr.markers.append(clear)
    truth: Dict[int, Tuple[float, float, float]] = {}
    for k, xyz in (true_targets or {}).items():
        xyz = list(xyz)
        truth[int(k)] = (float(xyz[0]), float(xyz[1]), float(xyz[2]) if len(xyz) > 2 else 0.5 * CUBE_EDGE_M)
    for k in sorted(truth):
        arr.markers.append(_marker(NS_TRUE, k, Marker.CUBE, frame_id, stamp, truth[k],
                                   (CUBE_EDGE_M, CUBE_EDGE_M, CUBE_EDGE_M), target_colour(k, 0.35)))
    rows = [list(r) for r in (targ_LOC or [])]
    match = match_rows_to_targets(rows, {k: v[:2] for k, v in truth.items()})
    for r, xy in enumerate(rows):
        if not row_filled(xy):
            continue
        k = match.get(r, r if not truth else -1)
        z = marker_z if marker_z is not None else (truth[k][2] if k in truth else 0.5 * CUBE_EDGE_M)
        size = CHOSEN_SPHERE_M if r == chosen else SPHERE_M
        arr.markers.append(_marker(NS_ROWS, r, Marker.SPHERE, frame_id, stamp, (xy[0], xy[1], z),
                                   (size, size, size), target_colour(k, 0.9)))
        label = f"row {r}: T{k + 1}" if k >= 0 else f"row {r}"
        if r == chosen:
            label += " (chosen)"
        text = _marker(NS_TEXT, r, Marker.TEXT_VIEW_FACING, frame_id, stamp,
                       (xy[0], xy[1], z + TEXT_Z_OFFSET_M), (0.0, 0.0, TEXT_M), (1.0, 1.0, 1.0, 1.0))
        text.text = f"{label}\n({float(xy[0]):.2f}, {float(xy[1]):.2f})"
        arr.markers.append(text)
    if uav is not None and len(uav) >= 3 and all(math.isfinite(float(c)) for c in uav[:3]):
        arr.markers.append(_marker(NS_UAV, 0, Marker.SPHERE, frame_id, stamp, uav[:3], (0.3, 0.3, 0.3),
                                   (1.0, 0.55, 0.0, 0.8)))
    return arr


class PathDecimator:
    """Keeps a trajectory point when it is min_dist (m) from the last kept one or max_dt (s) later; max_poses cap."""

    def __init__(self, min_dist: float = 0.1, max_dt: float = 1.0, max_poses: int = 5000) -> None:
        if min_dist < 0 or max_dt <= 0 or max_poses < 2:
            raise ValueError(f"bad PathDecimator({min_dist}, {max_dt}, {max_poses})")
        self.min_dist, self.max_dt, self.max_poses = float(min_dist), float(max_dt), int(max_poses)
        self.points: List[Tuple[float, float, float, float]] = []  # (t, x, y, z)

    def add(self, t: float, x: float, y: float, z: float) -> bool:
        """Offer one pose; True when it was kept. Time going backwards (a sim reset) starts a new path."""
        if self.points:
            t0, x0, y0, z0 = self.points[-1]
            if t < t0 - 1e-9:
                self.points.clear()
            elif math.sqrt((x - x0) ** 2 + (y - y0) ** 2 + (z - z0) ** 2) < self.min_dist and t - t0 < self.max_dt:
                return False
        self.points.append((float(t), float(x), float(y), float(z)))
        if len(self.points) > self.max_poses:
            # thin the older half by two, so the whole flight stays visible
            half = len(self.points) // 2
            self.points = self.points[:half:2] + self.points[half:]
        return True


def build_path(points: Sequence[Sequence[float]], frame_id: str = "map", stamp: Any = None):
    """nav_msgs/Path of (t, x, y, z) points (pose stamps = t seconds)."""
    import rospy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    path = Path()
    path.header.frame_id = frame_id
    if stamp is not None:
        path.header.stamp = stamp
    for t, x, y, z in points:
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ps.header.stamp = rospy.Time.from_sec(max(0.0, float(t)))
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = float(x), float(y), float(z)
        ps.pose.orientation.w = 1.0
        path.poses.append(ps)
    return path


class MissionMarkers:
    """The node: keeps the latest debug / cube poses, publishes markers at ~rate and the path as it grows."""

    def __init__(self) -> None:
        import rospy
        from gazebo_msgs.msg import ModelStates
        from nav_msgs.msg import Odometry, Path
        from std_msgs.msg import String
        from visualization_msgs.msg import MarkerArray

        self.rospy = rospy
        self.frame_id = rospy.get_param("~frame_id", "map")
        self.period = 1.0 / max(0.1, float(rospy.get_param("~rate", 2.0)))
        self.decimator = PathDecimator(float(rospy.get_param("~path_min_dist", 0.1)),
                                       float(rospy.get_param("~path_max_dt", 1.0)),
                                       int(rospy.get_param("~path_max_poses", 5000)))
        self.debug: Optional[Dict[str, Any]] = None
        self.truth: Dict[int, Tuple[float, float, float]] = {}
        self._last_markers = -math.inf
        self._last_path = -math.inf
        self.pub_markers = rospy.Publisher("/mission_markers", MarkerArray, queue_size=2, latch=True)
        self.pub_path = rospy.Publisher("/mission_path", Path, queue_size=2, latch=True)
        rospy.Subscriber("/actuate_RL_choice/debug", String, self._on_debug, queue_size=5)
        rospy.Subscriber("/gazebo/model_states", ModelStates, self._on_models, queue_size=2)
        rospy.Subscriber("/uav_sim_bridge/ground_truth/odom", Odometry, self._on_odom, queue_size=20)

    def _now(self) -> float:
        return self.rospy.get_time()

    def _on_debug(self, msg) -> None:
        d = parse_debug(msg.data)
        if d is None:
            return
        self.debug = d
        self._maybe_publish()

    def _on_models(self, msg) -> None:
        truth = true_targets_from_model_states(msg.name, msg.pose)
        changed = truth != self.truth
        self.truth = truth
        self._maybe_publish(force=changed)

    def _on_odom(self, msg) -> None:
        p = msg.pose.pose.position
        t = msg.header.stamp.to_sec() or self._now()
        if self.decimator.add(t, p.x, p.y, p.z):
            now = self._now()
            if now - self._last_path >= self.period or now < self._last_path:
                self._last_path = now
                self.pub_path.publish(build_path(self.decimator.points, self.frame_id))

    def _maybe_publish(self, force: bool = False) -> None:
        now = self._now()
        if not force and self._last_markers <= now < self._last_markers + self.period:
            return
        self._last_markers = now
        d = self.debug or {}
        chosen = d.get("target")
        chosen = int(chosen) if isinstance(chosen, (int, float)) else -1
        self.pub_markers.publish(build_markers(d.get("targ_LOC"), self.truth, chosen, d.get("uav"), self.frame_id))


def main() -> None:
    """Entry point of scripts/mission_markers.py."""
    import rospy

    rospy.init_node("mission_markers")
    MissionMarkers()
    rospy.spin()


if __name__ == "__main__":
    main()
