"""The compiled TinyRenderer prototype (uav_sim_bridge.fast_render) against pybullet's TinyRenderer.

Level asserted: bit-identical RGB, depth buffer and segmentation for the frontal camera over poses along a flight
line, under the default and the low-sun appearance (light colour), with a target moved and turned between frames
(its shadow body re-created), for the downward camera, for random poses (near-plane clipping) under the overcast
appearance, and with another vehicle posed by the physics in view; World.render's frames equal with either
renderer; the fallbacks to pybullet (no library, a body made outside the scene, pybullet drew first). Skips only
what needs the C library when it is not built.
"""
from __future__ import annotations

import math
from typing import List, Sequence, Tuple

import numpy as np
import pybullet as p
import pytest

from uav_common.frames import quat_from_euler, rotate
from uav_sim_bridge import cameras, fast_render
from uav_sim_bridge.world import World, WorldConfig

_LIB = fast_render.find_library()
needs_lib = pytest.mark.skipif(_LIB is None, reason="fast_render library not built (gcc command in "
                                                    "docs/fast_renderer.md, or set $UAV_FAST_RENDER_LIB)")


def _poses(count: int) -> List[Tuple[Tuple[float, float, float], Sequence[float]]]:
    """From the spawn point towards the targets, tilted and yawing a little, as in the render benchmark."""
    poses = []
    for k in range(count):
        s = k / max(1, count - 1)
        yaw = math.atan2(10.0, 18.0) + math.radians(50.0) * math.sin(2.0 * math.pi * s)
        orientation = quat_from_euler(math.radians(4.0) * math.sin(5.0 * s), math.radians(5.0), yaw)
        poses.append(((18.0 * s, 10.0 * s, 2.5 + 0.4 * math.sin(3.0 * s)), orientation))
    return poses


def _compare(appearance: str, spec: cameras.CameraSpec, move_targets: bool) -> List[dict]:
    return [d for d, _, _ in fast_render.compare_poses(_poses(5), seed=0, spec=spec, appearance=appearance,
                                                       move_targets=move_targets)]


@needs_lib
@pytest.mark.parametrize("appearance,move_targets", [("default", False), ("low_sun", True)])
def test_frontal_frames_are_bit_identical(appearance: str, move_targets: bool) -> None:
    for diff in _compare(appearance, cameras.FRONTAL, move_targets):
        assert diff["rgb_max"] == 0, diff
        assert diff["depth_max"] == 0, diff
        assert diff["seg_agree"] == 1.0, diff


@needs_lib
def test_downward_frames_are_bit_identical() -> None:
    for diff in _compare("default", cameras.DOWNWARD, True):
        assert diff == {"rgb_max": 0.0, "rgb_mean": 0.0, "rgb_px_differ": 0.0, "depth_max": 0.0,
                        "depth_px_differ": 0.0, "seg_agree": 1.0}


@needs_lib
def test_random_poses_with_near_clipping_are_bit_identical() -> None:
    """Arbitrary orientations, some lenses at or under the ground: near-plane clipping, culling, other seed."""
    rng = np.random.default_rng(7)
    poses = [((float(rng.uniform(-15, 30)), float(rng.uniform(-15, 20)),
               float(rng.uniform(0.05, 6.0) if k % 3 else rng.uniform(-0.5, 0.3))),
              quat_from_euler(*(float(a) for a in rng.uniform((-1.5, -1.5, -3.1), (1.5, 1.5, 3.1)))))
             for k in range(12)]
    for spec in (cameras.FRONTAL, cameras.DOWNWARD):
        for diff, _, _ in fast_render.compare_poses(poses, seed=2, spec=spec, appearance="overcast",
                                                    move_targets=True):
            assert (diff["rgb_max"], diff["depth_max"], diff["seg_agree"]) == (0.0, 0.0, 1.0), (spec.name, diff)


@needs_lib
def test_frames_show_the_scene() -> None:
    """The comparison is not vacuous: terrain, trees or targets, texture and shading are in the frames."""
    client = p.connect(p.DIRECT)
    try:
        world, _, renderer = fast_render.build_recorded_world(0, client)
        position, orientation = _poses(5)[2]
        view = cameras.view_matrix(client, cameras.FRONTAL, position, orientation)
        proj = cameras.projection_matrix(cameras.FRONTAL)
        look = world.config.look
        frame = renderer.render(cameras.FRONTAL.width, cameras.FRONTAL.height, view, proj, world.light_direction,
                                look.light_rgb, look.ambient, look.diffuse, cameras.LIGHT_SPECULAR)
        assert world.terrain_body_id in np.unique(frame.seg)
        assert len(np.unique(frame.seg)) >= 3
        assert len(np.unique(frame.rgba[..., :3].reshape(-1, 3), axis=0)) > 100  # textured, not flat
        assert 0.0 < float(frame.depth.min()) < 1.0
    finally:
        p.disconnect(client)


@needs_lib
def test_another_vehicle_moved_by_the_physics_is_drawn_bit_identically() -> None:
    """In-process rendering draws the Irises too: a second vehicle tumbling in front of the first's cameras, posed
    by the physics (read back from pybullet at every frame), against TinyRenderer."""
    from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator
    first = Simulator(SimConfig(seed=0))
    try:
        second = Simulator(SimConfig(seed=0, model_name="iris_1", spawn=(3.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
                           share_world_with=first)
        world = first.world
        assert world.renderer_used == "fast" and world.scene.complete() is None
        first.set_model("iris", ModelPose((0.0, 0.0, 2.0), (0.0, 0.0, 0.0, 1.0)))
        second.set_model("iris_1", ModelPose((1.2, 0.0, 1.5), quat_from_euler(0.3, 0.2, 0.1), (0.0, 0.0, 0.0),
                                             (2.0, 1.0, 3.0)))
        look, seen = world.config.look, 0
        for _ in range(12):
            for _ in range(3):
                p.stepSimulation(physicsClientId=first.client)  # no controllers: both fall, the second spins
            state = first.true_state()
            view = cameras.view_matrix(first.client, cameras.FRONTAL, state.position, state.orientation)
            proj = cameras.projection_matrix(cameras.FRONTAL)
            ref = fast_render.tiny_render(first.client, cameras.FRONTAL, view, proj, world)
            mine = world.fast_renderer.render(cameras.FRONTAL.width, cameras.FRONTAL.height, view, proj,
                                              world.light_direction, look.light_rgb, look.ambient, look.diffuse,
                                              cameras.LIGHT_SPECULAR)
            seen += int((ref.seg == second.iris).any())
            assert not (ref.seg == first.iris).any()  # its own Iris is never in view
            diff = fast_render.frame_differences(ref, mine)
            assert (diff["rgb_max"], diff["depth_max"], diff["seg_agree"]) == (0.0, 0.0, 1.0), diff
        assert seen >= 6
    finally:
        first.close()


@needs_lib
@pytest.mark.parametrize("appearance", ["default", "camera"])
def test_world_frames_are_the_same_with_either_renderer(appearance: str) -> None:
    """World.render end to end (metric depth with NaN, BGR, the camera preset's noise): a fast world and a
    pybullet world of the same seed give equal frames."""
    worlds = []
    for renderer in ("fast", "pybullet"):
        client = p.connect(p.DIRECT)
        worlds.append(World(client, WorldConfig(seed=3, appearance=appearance, renderer=renderer)))
    try:
        assert [w.renderer_used for w in worlds] == ["fast", "pybullet"]
        for position, orientation in _poses(4):
            for spec in (cameras.FRONTAL, cameras.DOWNWARD):
                fast, slow = (w.render(spec, position, orientation) for w in worlds)
                assert np.array_equal(fast.bgr, slow.bgr)
                assert np.array_equal(fast.segmentation, slow.segmentation)
                assert np.array_equal(fast.depth_m, slow.depth_m, equal_nan=True)
    finally:
        for w in worlds:
            p.disconnect(w.client)


def test_renderer_falls_back_when_the_library_does_not_load(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(fast_render.LIB_ENV, "/nonexistent/libuav_fast_render.so")
    client = p.connect(p.DIRECT)
    try:
        world = World(client, WorldConfig(seed=0, renderer="fast"))
        assert world.renderer_used.startswith("pybullet (fast unavailable: fast_render library not built")
        assert world.fast_renderer is None
        frame = world.render(cameras.FRONTAL, *_poses(3)[1])
        assert world.terrain_body_id in np.unique(frame.segmentation)
    finally:
        p.disconnect(client)


@needs_lib
def test_a_body_made_outside_the_scene_sends_frames_back_to_pybullet() -> None:
    """A body the recorder never saw would be missing from the fast frames: pybullet draws from then on, said
    once, and the frame shows the body."""
    client = p.connect(p.DIRECT)
    try:
        world = World(client, WorldConfig(seed=0, renderer="fast"))
        warnings: List[str] = []
        assert world.use_renderer("fast", log_warn=warnings.append) == "fast"
        position, orientation = _poses(5)[1]
        world.render(cameras.FRONTAL, position, orientation)
        eye, optical = cameras.camera_pose_in_world(cameras.FRONTAL, position, orientation)
        ahead = [e + 1.5 * f for e, f in zip(eye, rotate(optical, (0.0, 0.0, 1.0)))]  # on the optical axis
        shape = p.createVisualShape(p.GEOM_SPHERE, radius=0.3, physicsClientId=client)
        stranger = p.createMultiBody(0.0, -1, shape, basePosition=ahead, physicsClientId=client)
        for _ in range(2):
            frame = world.render(cameras.FRONTAL, position, orientation)
        assert world.fast_renderer is None
        assert world.renderer_used.startswith("pybullet (fast unavailable: the client holds")
        assert len(warnings) == 1 and world.renderer_used in warnings[0]
        assert stranger in np.unique(frame.segmentation)
    finally:
        p.disconnect(client)


@needs_lib
def test_fast_is_not_taken_up_after_pybullet_drew_frames() -> None:
    """TinyRenderer normalises the mesh normals in place at every frame: a fast renderer started later would
    start from other normals than pybullet's, so the world keeps pybullet and says why."""
    client = p.connect(p.DIRECT)
    try:
        world = World(client, WorldConfig(seed=0, renderer="pybullet"))
        world.render(cameras.DOWNWARD, *_poses(3)[0])
        assert world.use_renderer("fast") == "pybullet (fast unavailable: pybullet drew 1 frames of this world " \
                                             "already)"
        with pytest.raises(ValueError, match="renderer must be one of"):
            world.use_renderer("opengl")
    finally:
        p.disconnect(client)


def test_removal_reorders_like_bullets_hash_map() -> None:
    """Removing a body moves the last render instance into its slot (btHashMap::remove), as TinyRenderer draws."""
    client = p.connect(p.DIRECT)
    try:
        recorder = fast_render.SceneRecorder(client)
        pb = recorder.pybullet
        shape = pb.createVisualShape(p.GEOM_BOX, halfExtents=[0.1] * 3, physicsClientId=client)
        bodies = [pb.createMultiBody(0.0, -1, shape, physicsClientId=client) for _ in range(4)]
        pb.removeBody(bodies[1], physicsClientId=client)
        assert recorder.order == [(bodies[0], -1), (bodies[3], -1), (bodies[2], -1)]
        assert recorder.complete() is None
    finally:
        p.disconnect(client)


def test_unsupported_shape_is_refused() -> None:
    with pytest.raises(ValueError, match="GEOM_BOX and GEOM_MESH"):
        fast_render.mesh_from_visual_args(p.GEOM_SPHERE, {"radius": 1.0})
    client = p.connect(p.DIRECT)
    try:  # recording notes it and lets pybullet have the call
        recorder = fast_render.SceneRecorder(client)
        shape = recorder.pybullet.createVisualShape(p.GEOM_SPHERE, radius=1.0, physicsClientId=client)
        assert shape >= 0
        assert recorder.complete() == f"createVisualShape: fast_render handles GEOM_BOX and GEOM_MESH from " \
                                      f"vertices, not shape type {p.GEOM_SPHERE}"
    finally:
        p.disconnect(client)


def test_missing_library_is_named() -> None:
    with pytest.raises(OSError, match="not built"):
        fast_render.load_library("/nonexistent/libfast_render.so")


def test_the_library_is_found_in_a_catkin_prefix(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    """An install (or devel) space on $CMAKE_PREFIX_PATH is looked in first: <prefix>/lib/libuav_fast_render.so."""
    monkeypatch.delenv(fast_render.LIB_ENV, raising=False)
    (tmp_path / "lib").mkdir()
    placed = tmp_path / "lib" / fast_render.LIB_NAME
    placed.write_bytes(b"")
    monkeypatch.setenv("CMAKE_PREFIX_PATH", f"{tmp_path}:/nonexistent")
    assert fast_render.find_library() == str(placed)
    monkeypatch.setenv(fast_render.LIB_ENV, str(tmp_path / "elsewhere.so"))
    assert fast_render.find_library() is None  # an explicit path that is not there is not second-guessed
