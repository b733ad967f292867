"""World: heightmap, terrain/collision agreement, targets, trees, textures, shadows, Iris body."""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Tuple

import cv2
import numpy as np
import pybullet as p
import pytest

from uav_common import frames
from uav_common.scenarios import TargetLimits, layout_violations, scenario_positions
from uav_sim_bridge import cameras
from uav_sim_bridge.world import (IRIS_INERTIA_DIAG, IRIS_MASS_KG, World, WorldConfig, create_iris, default_cache_dir,
                                  generate_heightmap, material_tile_paths)


SCENE_SEED = 3  # the `scene` fixture of conftest.py builds this world once per module


# --- heightmap ----------------------------------------------------------------------------------------------

def test_heightmap_is_deterministic_per_seed_and_differs_across_seeds() -> None:
    a = generate_heightmap(7, 64, 1.5)
    assert a.shape == (65, 65)
    np.testing.assert_array_equal(a, generate_heightmap(7, 64, 1.5))
    assert np.abs(a - generate_heightmap(8, 64, 1.5)).max() > 0.3


def test_heightmap_spans_the_range_and_is_continuous() -> None:
    for seed in range(5):
        h = generate_heightmap(seed, 64, 2.0)
        assert h.min() == pytest.approx(0.0, abs=1e-12)
        assert h.max() == pytest.approx(2.0, abs=1e-12)
        # smooth hills: neighbouring samples differ by a small fraction of the range, and most by far less
        steps = np.concatenate((np.abs(np.diff(h, axis=0)).ravel(), np.abs(np.diff(h, axis=1)).ravel()))
        assert steps.max() < 0.15 * 2.0
        assert np.median(steps) < 0.03 * 2.0
    np.testing.assert_array_equal(generate_heightmap(1, 16, 0.0), np.zeros((17, 17)))


def test_heightmap_rejects_bad_arguments() -> None:
    with pytest.raises(ValueError):
        generate_heightmap(0, 1, 1.5)
    with pytest.raises(ValueError):
        generate_heightmap(0, 16, -1.0)
    with pytest.raises(ValueError):
        generate_heightmap(-1, 16, 1.5)


# --- terrain ------------------------------------------------------------------------------------------------

def test_spawn_point_is_at_terrain_height_zero_and_level(scene: Tuple[int, World]) -> None:
    client, world = scene
    assert world.terrain_height(0.0, 0.0) == 0.0
    hit = p.rayTest([0.0, 0.0, 5.0], [0.0, 0.0, -5.0], physicsClientId=client)[0]
    assert hit[0] == world.terrain_body_id
    assert hit[3][2] == pytest.approx(0.0, abs=1e-5)
    a = np.linspace(0.0, 2.0 * math.pi, 12)
    assert np.abs(world.terrain_heights(0.4 * np.cos(a), 0.4 * np.sin(a))).max() < 0.03


def test_terrain_height_matches_heightfield_collision(scene: Tuple[int, World]) -> None:
    client, world = scene
    x0, x1, y0, y1 = world.terrain_bounds
    rng = np.random.default_rng(0)
    xs, ys = rng.uniform(x0 + 0.1, x1 - 0.1, 300), rng.uniform(y0 + 0.1, y1 - 0.1, 300)
    rays = p.rayTestBatch([[x, y, 20.0] for x, y in zip(xs, ys)], [[x, y, -20.0] for x, y in zip(xs, ys)],
                          physicsClientId=client)
    errors = [abs(hit[3][2] - world.terrain_height(x, y)) for hit, x, y in zip(rays, xs, ys)
              if hit[0] == world.terrain_body_id]
    assert len(errors) > 250  # the rest hit trees or targets
    assert max(errors) < 0.005


def test_terrain_is_uneven_and_covers_the_workspace(scene: Tuple[int, World]) -> None:
    _, world = scene
    x0, x1, y0, y1 = world.terrain_bounds
    limits = TargetLimits()
    assert x0 < limits.x_min - 10.0 and x1 > limits.x_max + 10.0
    assert y0 < limits.y_min - 10.0 and y1 > limits.y_max + 10.0
    xs, ys = np.meshgrid(np.linspace(limits.x_min, limits.x_max, 60), np.linspace(limits.y_min, limits.y_max, 60))
    heights = world.terrain_heights(xs.ravel(), ys.ravel())
    assert heights.max() - heights.min() > 0.4 * world.config.max_slope_height_m
    assert world.grid.heights.max() - world.grid.heights.min() <= world.config.max_slope_height_m + 1e-9


def test_max_slope_height_and_grid_are_parameters(client: int) -> None:
    world = World(client, WorldConfig(seed=3, max_slope_height_m=2.0, heightfield_cells=36, num_trees=0,
                                      shadows=False, texture_size_px=256))
    assert world.grid.heights.max() - world.grid.heights.min() == pytest.approx(2.0, abs=0.05)
    assert world.grid.spacing == pytest.approx(60.0 / 36)
    assert world.terrain_height(0.0, 0.0) == 0.0  # also when the cell size is not a round number
    hit = p.rayTest([0.3, -0.7, 5.0], [0.3, -0.7, -5.0], physicsClientId=client)[0]
    assert hit[3][2] == pytest.approx(world.terrain_height(0.3, -0.7), abs=1e-5)


# --- targets ------------------------------------------------------------------------------------------------

def _assert_resting(client: int, world: World, i: int) -> None:
    body = world.target_body_ids[i]
    (x, y, z), q = p.getBasePositionAndOrientation(body, physicsClientId=client)
    assert world.target_positions()[i] == pytest.approx((x, y, z), abs=1e-9)
    yaw = frames.yaw_of(q)
    corners = [(x + sx * math.cos(yaw) - sy * math.sin(yaw), y + sx * math.sin(yaw) + sy * math.cos(yaw))
               for sx in (-0.5, 0.5) for sy in (-0.5, 0.5)]
    ground = [world.terrain_height(cx, cy) for cx, cy in corners]
    assert z - 0.5 >= max(ground) - 1e-9  # does not sink anywhere
    contacts = p.getClosestPoints(body, world.terrain_body_id, 0.2, physicsClientId=client)
    assert contacts and min(c[8] for c in contacts) == pytest.approx(0.0, abs=0.01)  # and touches the ground


def test_targets_are_five_named_red_unit_cubes_resting_on_the_terrain(scene: Tuple[int, World]) -> None:
    client, world = scene
    assert world.models() == {f"target_{i}": world.target_body_ids[i] for i in range(5)}
    for i, body in enumerate(world.target_body_ids):
        lo, hi = p.getAABB(body, physicsClientId=client)
        assert np.array(hi) - np.array(lo) == pytest.approx([1.0, 1.0, 1.0], abs=0.01)
        rgba = p.getVisualShapeData(body, physicsClientId=client)[0][7]
        assert rgba[0] > 0.7 and rgba[1] < 0.2 and rgba[2] < 0.2
        assert p.getDynamicsInfo(body, -1, physicsClientId=client)[0] == 0.0  # static
        _assert_resting(client, world, i)
    assert layout_violations([t[:2] for t in world.target_positions()]) == []


def test_move_target_and_move_targets(scene: Tuple[int, World]) -> None:
    client, world = scene
    x, y, z = world.move_target(2, 10.3, -3.7, yaw=0.7)
    assert (x, y) == (10.3, -3.7)
    assert frames.yaw_of(p.getBasePositionAndOrientation(world.target_body_ids[2], physicsClientId=client)[1]) \
        == pytest.approx(0.7)
    _assert_resting(client, world, 2)
    row = scenario_positions("vineyard_row", 0)
    world.move_targets(row)
    assert [t[:2] for t in world.target_positions()] == pytest.approx(row)
    for i in range(5):
        _assert_resting(client, world, i)
    assert world.move_model("target_4", 12.0, 5.0)[:2] == (12.0, 5.0)
    with pytest.raises(IndexError):
        world.move_target(5, 0.0, 0.0)
    with pytest.raises(ValueError):
        world.move_target(0, 500.0, 0.0)
    with pytest.raises(ValueError):
        world.move_targets(row[:3])
    with pytest.raises(KeyError):
        world.move_model("iris", 0.0, 0.0)


# --- trees --------------------------------------------------------------------------------------------------

def test_trees_stand_clear_of_targets_flight_area_and_spawn(scene: Tuple[int, World]) -> None:
    client, world = scene
    cfg = world.config
    assert len(world.tree_body_ids) == len(world.tree_positions) == cfg.num_trees == 12
    x_lo, x_hi, y_lo, y_hi = cfg.limits.target_box
    reach = 0.5 * math.sqrt(2.0)  # a cube's half diagonal: no cube placed in the target area can touch a tree
    crown_widths = {"oak": [], "pine": []}
    for body, (x, y, z), kind in zip(world.tree_body_ids, world.tree_positions, world.tree_kinds):
        assert z <= world.terrain_height(x, y) + 1e-9
        for link in (-1, 0):  # trunk and crown
            lo, hi = p.getAABB(body, link, physicsClientId=client)
            overlaps = (lo[0] < x_hi + reach and hi[0] > x_lo - reach and lo[1] < y_hi + reach and hi[1] > y_lo - reach)
            assert not overlaps
            spawn_distance = math.hypot(max(lo[0], 0.0, -hi[0]), max(lo[1], 0.0, -hi[1]))
            assert spawn_distance > 3.0
            assert p.getVisualShapeData(body, physicsClientId=client)[0][2] == p.GEOM_MESH
        crown_lo, crown_hi = p.getAABB(body, 0, physicsClientId=client)
        crown_widths[kind].append(crown_hi[0] - crown_lo[0])
        assert crown_hi[2] - z > 3.0  # trees, not bushes
    assert crown_widths["oak"] and crown_widths["pine"]
    assert np.mean(crown_widths["oak"]) > np.mean(crown_widths["pine"])  # wide oak crowns, narrow pine cones


def test_tree_layout_follows_the_seed(client: int) -> None:
    a = World(client, WorldConfig(seed=3, shadows=False)).tree_positions
    b = World(client, WorldConfig(seed=4, shadows=False)).tree_positions
    assert a != b


# --- textures and shadows -------------------------------------------------------------------------------------

def test_material_textures_are_seeded_cached_pngs(tmp_path: Path) -> None:
    paths = material_tile_paths(5, str(tmp_path))
    assert set(paths) == {"grass", "dirt", "fungus"}
    mtimes = {k: os.stat(v).st_mtime_ns for k, v in paths.items()}
    assert material_tile_paths(5, str(tmp_path)) == paths
    assert {k: os.stat(v).st_mtime_ns for k, v in paths.items()} == mtimes  # reused, not rewritten
    other = material_tile_paths(6, str(tmp_path))
    assert not np.array_equal(cv2.imread(paths["grass"]), cv2.imread(other["grass"]))
    mean_bgr = {k: cv2.imread(v).reshape(-1, 3).mean(axis=0) for k, v in paths.items()}
    b, g, r = mean_bgr["grass"]
    assert g > r > b  # green
    b, g, r = mean_bgr["dirt"]
    assert r > g > b  # brown
    b, g, r = mean_bgr["fungus"]
    assert min(r, g) > 1.4 * b  # yellow
    tile = cv2.imread(paths["grass"]).astype(float)
    assert np.abs(tile[0] - tile[-1]).mean() < 2.0 * np.abs(tile[0] - tile[1]).mean() + 20.0  # wraps


def test_world_textures_go_to_the_cache_and_are_reused(client: int, tmp_path: Path) -> None:
    World(client, WorldConfig(seed=3, cache_dir=str(tmp_path)))
    files = sorted(os.listdir(tmp_path))
    assert any(f.startswith("terrain_seed3_") for f in files) and any(f.startswith("grass_seed3") for f in files)
    mtimes = {f: os.stat(tmp_path / f).st_mtime_ns for f in files}
    World(client, WorldConfig(seed=3, cache_dir=str(tmp_path)))
    assert sorted(os.listdir(tmp_path)) == files
    assert {f: os.stat(tmp_path / f).st_mtime_ns for f in files} == mtimes


def test_targets_cast_a_shadow_on_the_ground(scene: Tuple[int, World]) -> None:
    client, world = scene
    world.move_target(0, 8.0, 0.0)
    x, y, z = world.target_positions()[0]
    # look straight down from 8 m above the cube, image top = north
    top = cameras.CameraSpec("top", 96, 96, 50.0, 1.0, (0.0, 0.0, 0.0), 90.0)
    frame = cameras.render(client, top, (x, y, z + 8.0), frames.quat_from_euler(0.0, 0.0, math.pi / 2),
                           light_direction=world.light_direction)
    shadow = frame.segmentation == world.shadow_body_ids[0]
    ground = frame.segmentation == world.terrain_body_id
    assert shadow.sum() > 30
    brightness = frame.bgr.astype(float).sum(axis=-1)
    assert brightness[shadow].mean() < 0.7 * brightness[ground].mean()
    # the shadow falls away from the sun: its centroid is displaced along -light_direction (east = +col)
    rows, cols = np.nonzero(shadow)
    away = -np.array(world.light_direction[:2])
    assert np.dot([cols.mean() - 47.5, -(rows.mean() - 46.5)], away) > 0.0


def test_moving_targets_reuses_their_shadow_bodies(scene: Tuple[int, World]) -> None:
    # pybullet never frees a visual shape: re-creating shadows per episode would leak memory
    client, world = scene
    world.move_targets(scenario_positions("scattered", 11))
    before = list(world.shadow_body_ids)
    for seed in range(12, 20):
        world.move_targets(scenario_positions("scattered", seed))
    assert world.shadow_body_ids == before
    for i, (x, y, z) in enumerate(world.target_positions()):
        (sx, sy, sz), q = p.getBasePositionAndOrientation(world.shadow_body_ids[i], physicsClientId=client)
        assert (sx, sy) == pytest.approx((x, y))
        assert 0.0 < sz - world.terrain_height(x, y) < 0.15  # lying on the ground, under the cube's base
        assert frames.rotate(q, (0.0, 0.0, 1.0))[2] > 0.95  # tilted with the gentle slope only


def test_tree_shadows_are_baked_into_the_terrain_texture(scene: Tuple[int, World]) -> None:
    _, world = scene
    cache = world.config.cache_dir or default_cache_dir()
    assert os.path.dirname(world.terrain_texture_path) == os.path.dirname(world.ground_texture_path) == cache
    lit = cv2.imread(world.terrain_texture_path).astype(int).sum(-1)
    base = cv2.imread(world.ground_texture_path).astype(int).sum(-1)
    assert lit.shape == base.shape == (world.config.texture_size_px,) * 2
    darker = lit < 0.75 * base
    assert 0.005 < darker.mean() < 0.1  # tree shadows: a few percent of the terrain
    assert (lit <= base + 1).all()


def test_tree_shadows_are_where_a_tree_hides_the_sun(scene: Tuple[int, World], client: int) -> None:
    shadowed_client, world = scene
    plain = World(client, WorldConfig(seed=3, shadows=False))  # same terrain texture and trees, no shadows
    top = cameras.CameraSpec("top", 128, 128, 60.0, 1.0, (0.0, 0.0, 0.0), 90.0)
    light = np.array(world.light_direction)
    trees = set(world.tree_body_ids)
    for x, y, z in world.tree_positions[:4]:
        position, q = (x, y, z + 18.0), frames.IDENTITY_QUAT
        lit = cameras.render(shadowed_client, top, position, q, light_direction=world.light_direction)
        unlit = cameras.render(client, top, position, q, light_direction=plain.light_direction)
        # terrain in both views (targets and their shadows may stand elsewhere in the two worlds)
        ground = ((lit.segmentation == world.terrain_body_id) & (unlit.segmentation == plain.terrain_body_id)).ravel()
        ratio = lit.bgr.reshape(-1, 3).astype(float).sum(1) / np.maximum(unlit.bgr.reshape(-1, 3).sum(1), 1.0)
        assert (ratio[ground] < 1.02).all()  # shadows only darken
        t, q_cam = cameras.camera_pose_in_world(top, position, q)
        cloud = cameras.organised_point_cloud(lit.depth_m, top).reshape(-1, 3)
        for selection, expect_tree in ((ground & (ratio < 0.8), True), (ground & (ratio > 0.98), False)):
            starts = [np.array(frames.transform_point(t, q_cam, c)) + (0.0, 0.0, 0.05) for c in cloud[selection]]
            assert len(starts) > 20
            hits = p.rayTestBatch([s.tolist() for s in starts], [(s + 30.0 * light).tolist() for s in starts],
                                  physicsClientId=shadowed_client)
            towards_a_tree = np.mean([hit[0] in trees for hit in hits])
            assert towards_a_tree > 0.85 if expect_tree else towards_a_tree < 0.01


def test_no_world_shadows_when_disabled(client: int) -> None:
    world = World(client, WorldConfig(seed=3, shadows=False))
    assert world.shadow_body_ids == [-1] * 5
    assert world.terrain_texture_path == world.ground_texture_path


# --- Iris ---------------------------------------------------------------------------------------------------

def test_iris_body(client: int) -> None:
    body = create_iris(client)
    info = p.getDynamicsInfo(body, -1, physicsClientId=client)
    assert info[0] == IRIS_MASS_KG == 1.5
    assert info[2] == pytest.approx(IRIS_INERTIA_DIAG)
    assert IRIS_INERTIA_DIAG == (0.029125, 0.029125, 0.055225)
    collision = p.getCollisionShapeData(body, -1, physicsClientId=client)[0]
    assert collision[2] == p.GEOM_BOX and collision[3] == pytest.approx((0.47, 0.47, 0.11))
    assert p.getVisualShapeData(body, physicsClientId=client)[0][2] == p.GEOM_MESH
    # no damping: a push keeps its velocity without gravity
    p.resetBaseVelocity(body, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], physicsClientId=client)
    for _ in range(240):
        p.stepSimulation(physicsClientId=client)
    lin, ang = p.getBaseVelocity(body, physicsClientId=client)
    assert lin[0] == pytest.approx(1.0, abs=1e-6) and ang[2] == pytest.approx(1.0, abs=1e-6)


def test_cameras_do_not_see_the_iris(scene: Tuple[int, World]) -> None:
    client, world = scene
    body = create_iris(client)
    try:
        for roll, pitch in ((0.0, 0.0), (0.26, 0.0), (-0.26, 0.0), (0.0, 0.26), (0.0, -0.26), (0.2, -0.2)):
            position, q = (2.0, 1.0, 2.5), frames.quat_from_euler(roll, pitch, 0.4)
            p.resetBasePositionAndOrientation(body, position, q, physicsClientId=client)
            for spec in (cameras.FRONTAL, cameras.DOWNWARD):
                seg = cameras.render(client, spec, position, q).segmentation
                assert not (seg == body).any(), (spec.name, roll, pitch)
    finally:
        p.removeBody(body, physicsClientId=client)
