"""rviz markers of a mission: the remembered targets (targ_LOC) beside the true cubes, and the flown path.

Pure functions (ROS message classes imported where used), testable without a master; the node that publishes them
is :mod:`drone_ml_main.nodes.mission_markers`. Namespaces of :func:`build_markers`, frame ``map``:
    "targ_LOC"       one SPHERE per filled targ_LOC row (id = row), coloured as the true target it is matched to
                     (:mod:`drone_ml_main.results.matching`; row colour before any truth is known); the chosen
                     row is drawn larger
    "targ_LOC_text"  one TEXT_VIEW_FACING per filled row: "row r: T<n> (x, y)"
    "true_targets"   one CUBE (1 m, translucent) per true target (id = cube index)
    "uav_used"       one SPHERE at the position the control node used (shows the noise)
each array starting with a DELETEALL marker, so emptied rows disappear. Colours (thesis 6.1.2, as the plots):
target 1 red, 2 blue, 3 green, 4 magenta, 5 black.
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

from drone_ml_main.results.matching import position_rows, rows_to_cubes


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
    rows = [list(r)[:2] if len(r) >= 2 else [0.0, 0.0] for r in (targ_LOC or [])]  # a malformed row: empty
    match = rows_to_cubes(rows, {k: v[:2] for k, v in truth.items()}) if rows else {}
    holds = position_rows(rows) if rows else []
    for r, xy in enumerate(rows):
        if not holds[r]:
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
