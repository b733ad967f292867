"""Shared pybullet fixtures of the bridge's unit tests (no ROS master)."""
from __future__ import annotations

from typing import Iterator, Tuple

import pybullet as p
import pytest

from uav_sim_bridge.world import World, WorldConfig


@pytest.fixture
def client() -> Iterator[int]:
    """A fresh headless pybullet client, disconnected after the test."""
    c = p.connect(p.DIRECT)
    try:
        yield c
    finally:
        p.disconnect(c)


@pytest.fixture(scope="module")
def scene(request: pytest.FixtureRequest) -> Iterator[Tuple[int, World]]:
    """(client, World) built once per module, from the module's SCENE_SEED (default 1)."""
    c = p.connect(p.DIRECT)
    try:
        yield c, World(c, WorldConfig(seed=int(getattr(request.module, "SCENE_SEED", 1))))
    finally:
        p.disconnect(c)
