"""The scene for rviz: terrain and tree meshes (world.scene_mesh) against the simulated world, and their markers
(rviz_markers). No ROS master."""
from __future__ import annotations

from types import SimpleNamespace
from typing import Tuple

import numpy as np
import pybullet as p
import pytest
from visualization_msgs.msg import Marker

from uav_common.scenarios import TARGET_EDGE_M
from uav_sim_bridge import rviz_markers as rmk
from uav_sim_bridge.world import TARGET_COLOR_RGBA, World, WorldConfig
from uav_sim_bridge.world.scene_mesh import (MAX_TERRAIN_TRIANGLES, cell_colours, mesh_cells, scene_meshes,
                                             terrain_mesh, tree_mesh)
from uav_sim_bridge.world.terrain import make_terrain_grid
from uav_sim_bridge.world.trees import place_trees


SCENE_SEED = 3  # the `scene` fixture of conftest.py builds this world once per module


def assert_on_collision_surface(client: int, world: World, points: np.ndarray) -> None:
    """The (N, 3) points are where vertical rays hit the terrain's heightfield collision (points under a tree or a
    target, whose rays hit those first, are left out: at most 10 %)."""
    hits = p.rayTestBatch([[x, y, 20.0] for x, y, _ in points], [[x, y, -20.0] for x, y, _ in points],
                          physicsClientId=client)
    on_terrain = np.array([h[0] == world.terrain_body_id for h in hits])
    assert on_terrain.mean() > 0.9
    hit_z = np.array([h[3][2] for h in hits])
    np.testing.assert_allclose(hit_z[on_terrain], points[on_terrain, 2], atol=2e-3)


def test_native_mesh_is_the_heightfield_triangle_for_triangle(scene: Tuple[int, World]) -> None:
    client, world = scene
    grid = world.grid
    mesh = terrain_mesh(grid)
    assert len(mesh.triangles) == 2 * grid.cells ** 2 == 1800
    vertices = mesh.triangles.reshape(-1, 3)
    np.testing.assert_array_equal(vertices[:, 2], grid.heights_at(vertices[:, 0], vertices[:, 1]))
    # the heights at the grid's own vertices, exactly
    ix = np.rint((vertices[:, 0] - grid.x0) / grid.spacing).astype(int)
    iy = np.rint((vertices[:, 1] - grid.y0) / grid.spacing).astype(int)
    np.testing.assert_allclose(vertices[:, 2], grid.heights[ix, iy], atol=1e-12)
    assert (vertices[:, 0].min(), vertices[:, 0].max(), vertices[:, 1].min(), vertices[:, 1].max()) == \
        pytest.approx(grid.bounds)
    # every triangle lies in the collision surface: its centroid is where a ray hits the heightfield
    assert_on_collision_surface(client, world, mesh.triangles.mean(axis=1))


def test_finer_mesh_stays_on_the_surface_and_coarser_keeps_its_vertices_on_it(scene: Tuple[int, World]) -> None:
    client, world = scene
    grid = world.grid
    fine = terrain_mesh(grid, 1.0)  # half the heightfield's 2 m: every triangle inside one of Bullet's
    assert len(fine.triangles) == 2 * 60 ** 2
    assert_on_collision_surface(client, world, fine.triangles.mean(axis=1))
    coarse = terrain_mesh(grid, 6.0)
    assert len(coarse.triangles) == 2 * 10 ** 2
    v = coarse.triangles.reshape(-1, 3)
    x0, x1, y0, y1 = grid.bounds
    inside = (v[:, 0] > x0) & (v[:, 0] < x1) & (v[:, 1] > y0) & (v[:, 1] < y1)  # a ray on the far edge misses
    np.testing.assert_array_equal(v[:, 2], grid.heights_at(v[:, 0], v[:, 1]))
    assert_on_collision_surface(client, world, v[inside])
    # counter-clockwise from above (normals up), like the simulator's visual mesh
    for mesh in (fine, coarse):
        t = mesh.triangles
        assert (np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])[:, 2] > 0.0).all()


def test_resolution_is_checked() -> None:
    grid = make_terrain_grid(WorldConfig(seed=SCENE_SEED))
    assert mesh_cells(grid, None) == grid.cells
    assert mesh_cells(grid, 2.4) == 25  # rounded to whole cells over the 60 m
    assert mesh_cells(grid, 500.0) == 1
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="resolution"):
            mesh_cells(grid, bad)
    with pytest.raises(ValueError, match=str(MAX_TERRAIN_TRIANGLES)):
        mesh_cells(grid, 0.05)


def test_terrain_colours_come_from_the_texture_cell_by_cell() -> None:
    grid = make_terrain_grid(WorldConfig(seed=SCENE_SEED))
    # texture rows run north to south (textures.TextureMapper): paint the north-east quarter red
    tex = np.zeros((64, 64, 3), dtype=np.uint8)
    tex[:32, 32:] = (255, 0, 0)
    rgb = cell_colours(tex, 2)
    np.testing.assert_allclose(rgb[1, 1], (1.0, 0.0, 0.0))  # [ix = east, iy = north]
    for ix, iy in ((0, 0), (0, 1), (1, 0)):
        np.testing.assert_allclose(rgb[ix, iy], (0.0, 0.0, 0.0))
    mesh = terrain_mesh(grid, 30.0, tex)  # 2 x 2 cells
    centroids = mesh.triangles.mean(axis=1)
    north_east = (centroids[:, 0] > grid.x0 + 30.0) & (centroids[:, 1] > grid.y0 + 30.0)
    np.testing.assert_allclose(mesh.colours[north_east], [[1.0, 0.0, 0.0, 1.0]] * 2)
    np.testing.assert_allclose(mesh.colours[~north_east], [[0.0, 0.0, 0.0, 1.0]] * 6)
    # without a texture: by height, the highest cell lightest
    by_height = terrain_mesh(grid)
    z = by_height.triangles[:, :, 2].mean(axis=1)
    assert by_height.colours[np.argmax(z), 0] > by_height.colours[np.argmin(z), 0]


def test_scene_meshes_are_the_worlds_terrain_texture_and_trees(scene: Tuple[int, World]) -> None:
    _, world = scene
    meshes = scene_meshes(world.config)
    np.testing.assert_array_equal(meshes.grid.heights, world.grid.heights)
    # the texture's colours: mostly green grass, each triangle a plausible ground colour
    r, g, b = meshes.terrain.colours[:, :3].mean(axis=0)
    assert g > r > b and g > 0.25
    trees = meshes.trees
    placed = place_trees(world.config, world.grid)
    assert len(trees.triangles) == sum(len(t.shape.trunk) + len(t.shape.crown) for t in placed)
    # trunks stand on the trees' bases in the world (World.tree_positions), crowns are green
    for (x, y, z) in world.tree_positions:
        near = np.linalg.norm(trees.triangles.reshape(-1, 3)[:, :2] - (x, y), axis=1) < 0.3
        assert near.any() and trees.triangles.reshape(-1, 3)[near, 2].min() == pytest.approx(z - 0.3)
    green = trees.colours[:, 1] > trees.colours[:, 0]
    assert 0 < green.sum() < len(trees.colours)  # crowns green, trunks brown


def test_tree_mesh_of_no_trees_is_empty() -> None:
    config = WorldConfig(seed=SCENE_SEED, num_trees=0)
    assert place_trees(config, make_terrain_grid(config)) == []
    assert tree_mesh([]).triangles.shape == (0, 3, 3)


# --- markers ------------------------------------------------------------------------------------------------

def pose(x: float, y: float, z: float, qz: float = 0.0, qw: float = 1.0) -> SimpleNamespace:
    return SimpleNamespace(position=SimpleNamespace(x=x, y=y, z=z),
                           orientation=SimpleNamespace(x=0.0, y=0.0, z=qz, w=qw))


def test_mesh_marker_is_a_triangle_list_of_the_mesh() -> None:
    grid = make_terrain_grid(WorldConfig(seed=SCENE_SEED))
    mesh = terrain_mesh(grid)
    m = rmk.mesh_marker(mesh, rmk.NS_TERRAIN, "map", origin=(1.0, -2.0, 0.25))
    assert (m.type, m.ns, m.header.frame_id, m.action) == (Marker.TRIANGLE_LIST, "terrain", "map", Marker.ADD)
    assert len(m.points) == len(m.colors) == 3 * len(mesh.triangles)
    pts = np.array([(q.x, q.y, q.z) for q in m.points])
    np.testing.assert_array_equal(pts, mesh.triangles.reshape(-1, 3))
    np.testing.assert_array_equal(pts[:, 2], grid.heights_at(pts[:, 0], pts[:, 1]))
    assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == (-1.0, 2.0, -0.25)
    assert m.pose.orientation.w == 1.0 and (m.scale.x, m.scale.y, m.scale.z) == (1.0, 1.0, 1.0)
    c = m.colors[4]  # the second vertex of the second triangle
    assert (c.r, c.g, c.b, c.a) == tuple(mesh.colours[1])


def test_targets_are_the_target_models_and_their_cubes() -> None:
    names = ["iris", "target_0", "target_3", "target_x", "iris_1", "target_1"]
    poses = [pose(0, 0, 0.05), pose(1, 2, 0.5), pose(4, 5, 0.7, 0.6, 0.8), pose(9, 9, 9), pose(0, 3, 0),
             pose(-1, -2, 0.4)]
    targets = rmk.target_poses(names, poses)
    assert sorted(targets) == [0, 1, 3]
    assert targets[3] == ((4.0, 5.0, 0.7), (0.0, 0.0, 0.6, 0.8))
    cubes = rmk.cube_markers(targets, "map", origin=(1.0, 0.0, 0.5))
    assert [(c.ns, c.id, c.type) for c in cubes] == [("targets", i, Marker.CUBE) for i in (0, 1, 3)]
    c3 = cubes[2]
    assert (c3.pose.position.x, c3.pose.position.y, c3.pose.position.z) == pytest.approx((3.0, 5.0, 0.2))
    assert (c3.pose.orientation.z, c3.pose.orientation.w) == (0.6, 0.8)
    assert (c3.scale.x, c3.scale.y, c3.scale.z) == (TARGET_EDGE_M,) * 3
    assert (c3.color.r, c3.color.g, c3.color.b, c3.color.a) == pytest.approx(TARGET_COLOR_RGBA)


def test_poses_moved() -> None:
    a = rmk.target_poses(["target_0"], [pose(1, 2, 0.5)])
    assert not rmk.poses_moved(a, rmk.target_poses(["target_0"], [pose(1.0005, 2, 0.5)]))
    assert rmk.poses_moved(a, rmk.target_poses(["target_0"], [pose(1.01, 2, 0.5)]))
    assert rmk.poses_moved(a, rmk.target_poses(["target_0"], [pose(1, 2, 0.5, 0.1, 0.995)]))
    assert rmk.poses_moved(a, {})
    assert rmk.poses_moved({}, a)


def test_scene_array_clears_then_draws_meshes_and_cubes() -> None:
    grid = make_terrain_grid(WorldConfig(seed=SCENE_SEED))
    terrain = rmk.mesh_marker(terrain_mesh(grid, 10.0), rmk.NS_TERRAIN, "world")
    targets = rmk.target_poses(["target_0", "target_1"], [pose(1, 2, 0.5), pose(3, 4, 0.6)])
    arr = rmk.scene_array([terrain], targets, "world")
    assert [m.action for m in arr.markers] == [Marker.DELETEALL, Marker.ADD, Marker.ADD, Marker.ADD]
    assert [m.ns for m in arr.markers[1:]] == ["terrain", "targets", "targets"]
    assert {m.header.frame_id for m in arr.markers} == {"world"}


def test_local_origin_is_the_ground_below_the_spawn() -> None:
    grid = make_terrain_grid(WorldConfig(seed=SCENE_SEED))
    assert rmk.local_origin(grid, 0.0, 0.0) == (0.0, 0.0, 0.0)
    x, y, z = rmk.local_origin(grid, 7.5, -3.0)
    assert (x, y) == (7.5, -3.0)
    assert z == pytest.approx(float(grid.heights_at([7.5], [-3.0])[0])) and z != 0.0
