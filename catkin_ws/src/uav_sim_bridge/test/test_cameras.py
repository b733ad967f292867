"""Depth cameras: thesis table 2.1 specs, pinhole model vs the renderer, metric depth, point clouds, target mask."""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np
import pybullet as p
import pytest

from uav_common import frames
from uav_sim_bridge.cameras import (DOWNWARD, FRONTAL, CameraSpec, camera_pose_in_world, intrinsics, metric_depth,
                                    organised_point_cloud, render, target_mask)
from uav_sim_bridge.world import World


SCENE_SEED = 1  # the `scene` fixture of conftest.py builds this world once per module


def points_in_map(frame_depth: np.ndarray, spec: CameraSpec, position, orientation) -> np.ndarray:
    """(H, W, 3) map points of a depth image, via the organised cloud and the optical-frame pose."""
    t, q = camera_pose_in_world(spec, position, orientation)
    cloud = organised_point_cloud(frame_depth, spec).reshape(-1, 3).astype(np.float64)
    rot = np.array([frames.rotate(q, axis) for axis in np.eye(3)]).T  # columns: optical axes in map
    return (cloud @ rot.T + np.array(t)).reshape(spec.height, spec.width, 3)


# --- specs ----------------------------------------------------------------------------------------------------

def test_specs_are_thesis_table_2_1() -> None:
    assert (FRONTAL.name, FRONTAL.width, FRONTAL.height, FRONTAL.hfov_deg, FRONTAL.rate_hz) == \
        ("depth_camera_frontal", 112, 168, 90.0, 10.0)
    assert FRONTAL.mount_xyz == (0.1, 0.0, 0.0) and FRONTAL.mount_pitch_down_deg == 55.0
    assert (DOWNWARD.name, DOWNWARD.width, DOWNWARD.height, DOWNWARD.hfov_deg, DOWNWARD.rate_hz) == \
        ("depth_camera_downward", 10, 10, 97.0, 3.0)
    assert DOWNWARD.mount_xyz == (0.0, 0.0, -0.04) and DOWNWARD.mount_pitch_down_deg == 90.0
    assert FRONTAL.vfov_deg == pytest.approx(math.degrees(2.0 * math.atan(84.0 / 56.0)))  # portrait
    with pytest.raises(ValueError):
        CameraSpec("bad", 10, 10, 90.0, 1.0, (0.0, 0.0, 0.0), 0.0, near_m=1.0, far_m=0.5)


def test_intrinsics_square_pixels_from_hfov() -> None:
    assert intrinsics(FRONTAL) == pytest.approx((56.0, 56.0, 56.0, 83.0))
    fx, fy, cx, cy = intrinsics(DOWNWARD)
    assert fx == fy == pytest.approx(5.0 / math.tan(math.radians(48.5)))
    assert (cx, cy) == (5.0, 4.0)


def test_camera_pose_in_world() -> None:
    t, q = camera_pose_in_world(FRONTAL, (1.0, 2.0, 3.0), frames.IDENTITY_QUAT)
    assert t == pytest.approx((1.1, 2.0, 3.0))
    s55, c55 = math.sin(math.radians(55.0)), math.cos(math.radians(55.0))
    assert frames.rotate(q, (0.0, 0.0, 1.0)) == pytest.approx((c55, 0.0, -s55))  # view: forward, 55 deg down
    assert frames.rotate(q, (1.0, 0.0, 0.0)) == pytest.approx((0.0, -1.0, 0.0))  # image right: body right
    t, q = camera_pose_in_world(DOWNWARD, (0.0, 0.0, 2.0), frames.quat_from_euler(0.0, 0.0, math.pi / 2))
    assert t == pytest.approx((0.0, 0.0, 1.96))
    assert frames.rotate(q, (0.0, 0.0, 1.0)) == pytest.approx((0.0, 0.0, -1.0), abs=1e-12)
    assert frames.rotate(q, (0.0, -1.0, 0.0)) == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)  # image up: heading


# --- rendering geometry -------------------------------------------------------------------------------------

def test_frame_shapes_and_types(scene: Tuple[int, World]) -> None:
    client, world = scene
    for spec, shape in ((FRONTAL, (168, 112)), (DOWNWARD, (10, 10))):
        frame = render(client, spec, (0.0, 0.0, 2.5), frames.IDENTITY_QUAT, light_direction=world.light_direction)
        assert frame.bgr.shape == shape + (3,) and frame.bgr.dtype == np.uint8
        assert frame.depth_m.shape == shape and frame.depth_m.dtype == np.float32
        assert frame.segmentation.shape == shape and frame.segmentation.dtype == np.int32
        assert organised_point_cloud(frame.depth_m, spec).shape == shape + (3,)
    with_pass = render(client, FRONTAL, (0.0, 0.0, 2.5), frames.IDENTITY_QUAT, shadows=True)
    assert with_pass.bgr.shape == (168, 112, 3)


def test_pinhole_model_matches_the_renderer_exactly(client: int) -> None:
    # a large tilted plane: every pixel's reconstructed point must lie on it
    q_plane = frames.quat_from_euler(0.25, -0.3, 0.2)
    box = p.createVisualShape(p.GEOM_BOX, halfExtents=[40.0, 40.0, 0.05], physicsClientId=client)
    p.createMultiBody(0.0, -1, box, basePosition=[5.0, 0.0, -0.05], baseOrientation=q_plane, physicsClientId=client)
    normal = np.array(frames.rotate(q_plane, (0.0, 0.0, 1.0)))
    on_plane = np.array([5.0, 0.0, -0.05]) + 0.05 * normal
    for spec in (FRONTAL, DOWNWARD):
        position, q = (0.0, 0.0, 3.0), frames.quat_from_euler(0.1, 0.05, 0.3)
        frame = render(client, spec, position, q)
        assert np.isfinite(frame.depth_m).mean() > 0.9
        pts = points_in_map(frame.depth_m, spec, position, q).reshape(-1, 3)
        residual = np.abs((pts - on_plane) @ normal)
        assert np.nanmax(residual) < 0.01, spec.name


def test_depth_matches_raytest(scene: Tuple[int, World]) -> None:
    client, world = scene
    position, q = (3.0, 1.0, 2.5), frames.quat_from_euler(0.05, -0.05, 0.4)
    frame = render(client, FRONTAL, position, q)
    t, q_cam = camera_pose_in_world(FRONTAL, position, q)
    fx, fy, cx, cy = intrinsics(FRONTAL)
    rng = np.random.default_rng(0)
    checked = 0
    for v, u in zip(rng.integers(0, FRONTAL.height, 200), rng.integers(0, FRONTAL.width, 200)):
        if frame.segmentation[v, u] < 0 or frame.segmentation[v, u] in world.shadow_body_ids:
            continue  # sky, or a visual-only shadow that rays do not hit
        ray = np.array(frames.rotate(q_cam, ((u - cx) / fx, (v - cy) / fy, 1.0)))  # z-component 1 in optical
        hit = p.rayTest(t, (np.array(t) + 50.0 * ray).tolist(), physicsClientId=client)[0]
        assert hit[0] == frame.segmentation[v, u]
        assert hit[2] * 50.0 == pytest.approx(float(frame.depth_m[v, u]), abs=0.02)
        checked += 1
    assert checked > 150


def test_nothing_beyond_far_is_nan(scene: Tuple[int, World]) -> None:
    client, _ = scene
    looking_up = frames.quat_from_euler(0.0, -math.radians(80.0), 0.0)  # nose up: the frontal camera sees sky
    frame = render(client, FRONTAL, (0.0, 0.0, 2.5), looking_up)
    sky = frame.segmentation < 0
    assert sky.mean() > 0.3
    assert np.isnan(frame.depth_m[sky]).all() and np.isfinite(frame.depth_m[~sky]).all()
    assert (frame.depth_m[~sky] < FRONTAL.far_m).all()
    assert np.isnan(organised_point_cloud(frame.depth_m, FRONTAL)[sky]).all()


def test_downward_camera_measures_the_altitude_over_the_terrain(scene: Tuple[int, World]) -> None:
    client, world = scene
    for x, y, altitude in ((0.0, 0.0, 2.5), (6.5, -4.0, 3.0), (15.0, 9.0, 1.5), (-6.0, 14.0, 5.0)):
        position = (x, y, world.terrain_height(x, y) + altitude)
        frame = render(client, DOWNWARD, position, frames.IDENTITY_QUAT)
        ground = frame.segmentation == world.terrain_body_id
        assert ground.mean() > 0.8
        pts = points_in_map(frame.depth_m, DOWNWARD, position, frames.IDENTITY_QUAT)[ground]
        assert np.abs(pts[:, 2] - world.terrain_heights(pts[:, 0], pts[:, 1])).max() < 0.03
        centre = frame.depth_m[4:6, 4:6]
        assert np.median(centre) == pytest.approx(altitude - 0.04, abs=0.15)


# --- targets in view ----------------------------------------------------------------------------------------

def test_target_in_front_is_in_the_mask_red_and_located_in_map(scene: Tuple[int, World]) -> None:
    client, world = scene
    ahead = (0.0, 0.0, 2.5)
    x, y, z = world.move_target(0, 5.0, 0.3)
    frame = render(client, FRONTAL, ahead, frames.IDENTITY_QUAT, light_direction=world.light_direction)
    mask = target_mask(frame.segmentation, world.target_body_ids)
    assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255}
    own = frame.segmentation == world.target_body_ids[0]
    assert own.sum() > 100 and (mask[own] == 255).all()
    b, g, r = (frame.bgr[own].astype(float)).T
    assert np.median(r) > 100 and (r > 2.0 * g).mean() > 0.95 and (r > 2.0 * b).mean() > 0.95
    # the 3D point at the mask centroid lies on the cube; so does every target pixel's point
    pts = points_in_map(frame.depth_m, FRONTAL, ahead, frames.IDENTITY_QUAT)
    rows, cols = np.nonzero(own)
    k = np.argmin((rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2)
    centroid_point = pts[rows[k], cols[k]]
    assert abs(centroid_point[0] - x) <= 0.6 and abs(centroid_point[1] - y) <= 0.6
    assert z - 0.6 <= centroid_point[2] <= z + 0.6
    lo, hi = p.getAABB(world.target_body_ids[0], physicsClientId=client)
    on_cube = pts[own]
    assert (on_cube > np.array(lo) - 0.05).all() and (on_cube < np.array(hi) + 0.05).all()
    # the face towards the camera is at x - 0.5: the closest points are there
    assert on_cube[:, 0].min() == pytest.approx(x - 0.5, abs=0.05)


def test_target_mask_from_segmentation() -> None:
    seg = np.array([[-1, 3, 4], [7, 3, 0]], dtype=np.int32)
    np.testing.assert_array_equal(target_mask(seg, [3, 7]), [[0, 255, 0], [255, 255, 0]])
    np.testing.assert_array_equal(target_mask(seg, []), np.zeros((2, 3), np.uint8))


# --- conversions ----------------------------------------------------------------------------------------------

def test_metric_depth_inverts_the_opengl_depth_buffer() -> None:
    near, far = FRONTAL.near_m, FRONTAL.far_m
    z = np.linspace(0.1, 39.0, FRONTAL.width * FRONTAL.height).reshape(FRONTAL.height, FRONTAL.width)
    d = (1.0 / near - 1.0 / z) / (1.0 / near - 1.0 / far)  # OpenGL window depth in [0, 1]
    d[0, 0] = 1.0
    out = metric_depth(d.astype(np.float32), FRONTAL)
    assert out.dtype == np.float32 and np.isnan(out[0, 0])
    np.testing.assert_allclose(out.ravel()[1:], z.ravel()[1:], rtol=2e-4)


def test_organised_point_cloud_is_the_pinhole_back_projection() -> None:
    depth = np.full((DOWNWARD.height, DOWNWARD.width), 2.0, dtype=np.float32)
    depth[0, 0] = np.nan
    cloud = organised_point_cloud(depth, DOWNWARD)
    fx, fy, cx, cy = intrinsics(DOWNWARD)
    assert cloud.dtype == np.float32 and np.isnan(cloud[0, 0]).all()
    assert cloud[4, 5] == pytest.approx((0.0, 0.0, 2.0))  # the principal point
    assert cloud[9, 2] == pytest.approx(((2 - cx) / fx * 2.0, (9 - cy) / fy * 2.0, 2.0), rel=1e-6)
    with pytest.raises(ValueError):
        organised_point_cloud(np.ones((3, 3), np.float32), DOWNWARD)
