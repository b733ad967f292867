"""Appearance presets (world.appearance): light, season and camera change what the cameras see, never the field."""
from __future__ import annotations

from pathlib import Path
from typing import Dict

import numpy as np
import pybullet as p
import pytest

from uav_common import frames
from uav_sim_bridge.cameras import DEFAULT_LIGHT_DIRECTION, FRONTAL, CameraFrame, render
from uav_sim_bridge.world import World, WorldConfig
from uav_sim_bridge.world.appearance import APPEARANCES, DEFAULT, appearance


POSE = ((0.0, 0.0, 3.5), frames.quat_from_euler(0.0, 0.0, 0.2))


def _frames(world_cfg: WorldConfig, count: int = 1) -> list:
    """``count`` frames from POSE; each with ``targets`` and ``shadows``: its masks of target and shadow pixels."""
    client = p.connect(p.DIRECT)
    try:
        world = World(client, world_cfg)
        shots = [world.render(FRONTAL, *POSE) for _ in range(count)]
        for shot in shots:
            shot.targets = np.isin(shot.segmentation, world.target_body_ids)
            shot.shadows = np.isin(shot.segmentation, world.shadow_body_ids)
        return shots
    finally:
        p.disconnect(client)


@pytest.fixture(scope="module")
def seen(tmp_path_factory: pytest.TempPathFactory) -> Dict[str, CameraFrame]:
    cache = str(tmp_path_factory.mktemp("cache"))
    return {name: _frames(WorldConfig(seed=10004, scenario="scattered", appearance=name, cache_dir=cache))[0]
            for name in APPEARANCES}


def test_the_default_preset_is_the_scene_as_it_always_was(tmp_path: Path) -> None:
    """Default light (sun 50 deg from the north-west, the renderer's white light): byte-identical frames."""
    assert DEFAULT.light_direction == pytest.approx(DEFAULT_LIGHT_DIRECTION, abs=1e-15)
    cfg = WorldConfig(seed=10004, scenario="scattered", cache_dir=str(tmp_path))
    client = p.connect(p.DIRECT)
    try:
        world = World(client, cfg)
        plain = render(client, FRONTAL, *POSE, light_direction=world.light_direction)
        assert np.array_equal(world.render(FRONTAL, *POSE).bgr, plain.bgr)
    finally:
        p.disconnect(client)


def test_every_preset_changes_the_image_but_not_the_geometry(seen: Dict[str, CameraFrame]) -> None:
    base = seen["default"]
    assert base.targets.sum() > 50
    for name, frame in seen.items():
        # the target shadows (visual polygons on the ground) follow the sun; everything else is where it was
        solid = ~(frame.shadows | base.shadows)
        assert np.allclose(frame.depth_m[solid], base.depth_m[solid], atol=1e-6, equal_nan=True), name
        assert np.array_equal(frame.targets[solid], base.targets[solid]), name
        if name != "default":
            diff = np.abs(frame.bgr.astype(int) - base.bgr.astype(int)).mean()
            assert diff > 3.0, (name, diff)
    # what each preset is about, in numbers: low sun darker, overcast flatter, drought less green
    ground = base.segmentation != -1
    lum = {n: f.bgr[ground].astype(float).mean() for n, f in seen.items()}
    assert lum["low_sun"] < lum["default"] - 10, lum
    green = {n: (f.bgr[..., 1].astype(float) - f.bgr[..., 2])[ground].mean() for n, f in seen.items()}
    assert green["dry_season"] < green["default"] - 15, green


def test_camera_effects_are_seeded_and_vary_frame_to_frame(tmp_path: Path) -> None:
    cfg = dict(seed=10004, scenario="scattered", appearance="camera", cache_dir=str(tmp_path))
    a, b = _frames(WorldConfig(**cfg), 2), _frames(WorldConfig(**cfg), 2)
    assert np.array_equal(a[0].bgr, b[0].bgr) and np.array_equal(a[1].bgr, b[1].bgr)
    assert not np.array_equal(a[0].bgr, a[1].bgr)  # new sensor noise every frame


def test_overcast_has_no_cast_shadows_and_unknown_presets_are_refused() -> None:
    assert WorldConfig(appearance="overcast").shadows is False
    assert WorldConfig(appearance="low_sun").light_direction[2] == pytest.approx(np.sin(np.radians(15.0)))
    with pytest.raises(ValueError, match="unknown appearance 'noon'.*default, low_sun"):
        WorldConfig(appearance="noon")
    with pytest.raises(ValueError):
        appearance("")
