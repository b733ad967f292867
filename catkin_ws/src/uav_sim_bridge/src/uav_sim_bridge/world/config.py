"""The world's parameters (:class:`WorldConfig`) and the random streams derived from its seed.
"""
from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from typing import Optional

from uav_common.frames import Vec3
from uav_common.scenarios import XY, TargetLimits, check_seed

from .appearance import Appearance, appearance


# Independent random streams derived from one seed, so that e.g. changing the tree count leaves the terrain alone.
STREAM_HEIGHTMAP = 1
STREAM_TREES = 2
STREAM_TEXTURE = 3
STREAM_MATERIALS = 4
STREAM_CAMERA = 5

# What draws the camera frames (World.render): pybullet's TinyRenderer, or uav_sim_bridge.fast_render's compiled copy
# of it (bit-identical pictures, ~4x faster; docs/fast_renderer.md), which falls back to pybullet when it cannot load.
RENDERERS = ("pybullet", "fast")


@dataclass
class WorldConfig:
    """Everything that defines the world; all lengths in m, map frame.

    terrain_size_m: side of the square terrain, centred near terrain_center_xy (snapped so that a grid vertex lies
    on the map origin); the default 60 m covers the thesis workspace x [-2, 22], y [-10, 15] with 15+ m margins.
    heightfield_cells: grid cells per side, for collision and visual alike (render cost grows with it).
    max_slope_height_m: height range of the hills (thesis heightmap "size z"), 1-2 m.
    num_trees / pine_fraction: trees placed from the seed outside the area the UAV flies through between the
    spawn point and the targets. shadows: bake tree shadows into the terrain and drape shadows under the targets.
    appearance: name of the light / season / camera preset (:mod:`.appearance`); it never changes the geometry.
    light_direction: unit vector towards the sun (default: the appearance's); pass the same to cameras.render.
    shadows=False turns cast shadows off whatever the appearance; an appearance without them turns them off too.
    texture_size_px: side of the terrain texture (60 m / 1024 px = 6 cm per texel, about the frontal camera's
    ground resolution below the UAV).
    cache_dir: where generated textures are kept (default: <tmp>/uav_sim_bridge_cache), keyed by seed and
    parameters. scenario: initial target layout (see scenario_positions), with limits from table 5.4.
    spawn_pad_radius_m: the ground is level within this radius of the spawn point (blending back to the hills at
    twice the radius). tree_clearance_m: gap between a crown and the hull of spawn point + target area.
    renderer: what draws the camera frames, one of RENDERERS (see World.use_renderer); the same pictures either way.
    """

    seed: int = 0
    terrain_size_m: float = 60.0
    terrain_center_xy: XY = (10.0, 2.5)
    heightfield_cells: int = 30
    max_slope_height_m: float = 1.5
    num_trees: int = 12
    pine_fraction: float = 0.4
    shadows: bool = True
    appearance: str = "default"
    light_direction: Optional[Vec3] = None
    texture_size_px: int = 1024
    cache_dir: Optional[str] = None
    scenario: str = "scattered"
    limits: TargetLimits = field(default_factory=TargetLimits)
    spawn_pad_radius_m: float = 2.5
    tree_clearance_m: float = 1.5
    renderer: str = "fast"

    def __post_init__(self) -> None:
        check_seed(self.seed)
        if self.heightfield_cells < 2:
            raise ValueError(f"heightfield_cells must be >= 2, got {self.heightfield_cells}")
        if self.terrain_size_m <= 0.0:
            raise ValueError(f"terrain_size_m must be > 0, got {self.terrain_size_m}")
        if self.max_slope_height_m < 0.0:
            raise ValueError(f"max_slope_height_m must be >= 0, got {self.max_slope_height_m}")
        if self.num_trees < 0:
            raise ValueError(f"num_trees must be >= 0, got {self.num_trees}")
        if self.renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {', '.join(RENDERERS)}, got {self.renderer!r}")
        look = self.look  # ValueError for an unknown preset
        if self.light_direction is None:
            self.light_direction = look.light_direction
        self.shadows = self.shadows and look.cast_shadows
        norm = math.sqrt(sum(c * c for c in self.light_direction))
        if not norm > 0.0 or self.light_direction[2] <= 0.05 * norm:
            raise ValueError(f"light_direction must point above the horizon, got {self.light_direction}")
        self.light_direction = tuple(c / norm for c in self.light_direction)  # type: ignore[assignment]

    @property
    def look(self) -> Appearance:
        """The :class:`~.appearance.Appearance` preset named by ``appearance``."""
        return appearance(self.appearance)


def default_cache_dir() -> str:
    """Directory of generated textures shared by all runs: <tmp>/uav_sim_bridge_cache."""
    return os.path.join(tempfile.gettempdir(), "uav_sim_bridge_cache")
