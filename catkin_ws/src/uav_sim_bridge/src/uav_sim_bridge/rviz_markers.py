"""rviz markers of the simulated scene: terrain and trees (TRIANGLE_LIST) and the target cubes (CUBE).

Pure functions of meshes and poses, testable without a master; the node that publishes them is
:mod:`uav_sim_bridge.nodes.scene_markers`. Namespaces, frame ``frame_id``:
    "terrain"   one TRIANGLE_LIST (id 0): world.scene_mesh.terrain_mesh, per-vertex colours
    "trees"     one TRIANGLE_LIST (id 0): trunks and crowns of every tree (absent without trees)
    "targets"   one CUBE per target model (id = i of ``target_<i>``), TARGET_EDGE_M, the simulator's target red
Every array starts with a DELETEALL marker, so a target that is gone disappears.

Coordinates: the meshes and Gazebo's model poses are in the world frame; ``origin`` is the FCU's local origin in it
(sim_core: on the ground below the spawn point), subtracted so the markers sit right in ``map`` whatever the spawn.
Under the default spawn it is (0, 0, 0) and ``map`` is the world.
"""
from __future__ import annotations

from typing import Any, Dict, List, Sequence, Tuple

from geometry_msgs.msg import Point, Pose, Quaternion
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from uav_common import frames
from uav_common.frames import Quat, Vec3
from uav_common.scenarios import TARGET_EDGE_M
from uav_sim_bridge.world.scene_mesh import Mesh
from uav_sim_bridge.world.terrain import TerrainGrid
from uav_sim_bridge.world.world import TARGET_COLOR_RGBA, TARGET_MODEL_PREFIX


NS_TERRAIN = "terrain"
NS_TREES = "trees"
NS_TARGETS = "targets"

TargetPoses = Dict[int, Tuple[Vec3, Quat]]


def local_origin(grid: TerrainGrid, x: float, y: float) -> Vec3:
    """The FCU's local origin in the world for a spawn at world (x, y) (m), as sim_core's Simulator.origin: on the
    ground below the spawn point, its height relative to the ground at the world origin."""
    heights = grid.heights_at([x, 0.0], [y, 0.0])
    return frames.local_origin(x, y, float(heights[0]), float(heights[1]))


def _base(ns: str, mid: int, mtype: int, frame_id: str) -> Marker:
    m = Marker()
    m.header.frame_id = frame_id  # stamp 0: rviz uses the latest transform, the marker never goes stale
    m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
    m.pose.orientation.w = 1.0
    m.frame_locked = False
    return m


def mesh_marker(mesh: Mesh, ns: str, frame_id: str, origin: Vec3 = (0.0, 0.0, 0.0)) -> Marker:
    """One TRIANGLE_LIST of a mesh: three points per triangle, each with its triangle's colour.

    :param origin: the FCU's local origin in the world (m): the marker's pose is its negative.
    """
    m = _base(ns, 0, Marker.TRIANGLE_LIST, frame_id)
    m.pose.position = Point(-origin[0], -origin[1], -origin[2])
    m.scale.x = m.scale.y = m.scale.z = 1.0
    m.color = ColorRGBA(1.0, 1.0, 1.0, 1.0)
    m.points = [Point(*p) for p in mesh.triangles.reshape(-1, 3).tolist()]
    m.colors = [ColorRGBA(*c) for c in mesh.colours.repeat(3, axis=0).tolist()]
    return m


def target_poses(names: Sequence[str], poses: Sequence[Any]) -> TargetPoses:
    """{i: (position, orientation)} of the ``target_<i>`` models in a gazebo_msgs/ModelStates' name and pose
    lists (world frame, m); other models (the vehicles) are left out."""
    out: TargetPoses = {}
    for name, pose in zip(names, poses):
        suffix = name[len(TARGET_MODEL_PREFIX):]
        if not name.startswith(TARGET_MODEL_PREFIX) or not suffix.isdigit():
            continue
        p, q = pose.position, pose.orientation
        out[int(suffix)] = ((float(p.x), float(p.y), float(p.z)), (float(q.x), float(q.y), float(q.z), float(q.w)))
    return out


def poses_moved(old: TargetPoses, new: TargetPoses, tolerance_m: float = 1e-3) -> bool:
    """True when a target appeared, vanished, or moved by more than tolerance_m (or turned by ~that much)."""
    if old.keys() != new.keys():
        return True
    return any(max(abs(a - b) for a, b in zip(old[i][0] + old[i][1], new[i][0] + new[i][1])) > tolerance_m
               for i in new)


def cube_markers(targets: TargetPoses, frame_id: str, origin: Vec3 = (0.0, 0.0, 0.0)) -> List[Marker]:
    """One CUBE per target at its model pose, less the local origin."""
    out = []
    for i in sorted(targets):
        (x, y, z), q = targets[i]
        m = _base(NS_TARGETS, i, Marker.CUBE, frame_id)
        m.pose = Pose(position=Point(x - origin[0], y - origin[1], z - origin[2]), orientation=Quaternion(*q))
        m.scale.x = m.scale.y = m.scale.z = TARGET_EDGE_M
        m.color = ColorRGBA(*TARGET_COLOR_RGBA)
        out.append(m)
    return out


def scene_array(meshes: Sequence[Marker], targets: TargetPoses, frame_id: str,
                origin: Vec3 = (0.0, 0.0, 0.0)) -> MarkerArray:
    """DELETEALL, the mesh markers (made once by :func:`mesh_marker`), then the cubes."""
    clear = _base("", 0, Marker.CUBE, frame_id)
    clear.action = Marker.DELETEALL
    return MarkerArray(markers=[clear] + list(meshes) + cube_markers(targets, frame_id, origin))
