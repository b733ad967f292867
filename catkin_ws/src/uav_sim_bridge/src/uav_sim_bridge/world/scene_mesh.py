"""The scene as plain triangle meshes for a viewer (rviz): the terrain surface and the trees (no pybullet calls).

Built from the same :class:`~.config.WorldConfig` (seed, appearance, shadows) as the simulator's :class:`~.world.World`,
through the same functions (:func:`~.terrain.make_terrain_grid`, :func:`~.trees.place_trees`,
:func:`~.textures.terrain_textures`), so the meshes are the simulated geometry, not a look-alike. Coordinates are
Gazebo's world frame (ENU, m), which is ``map`` under the default spawn (sim_core: the FCU's local origin is on the
ground below the spawn point). The ROS markers are made of these by :mod:`uav_sim_bridge.scene_markers`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import cv2
import numpy as np

from .config import WorldConfig
from .terrain import TerrainGrid, make_terrain_grid
from .textures import terrain_textures
from .trees import TreeSpec, place_trees


MAX_TERRAIN_TRIANGLES = 200_000  # a finer ~resolution is refused: a MarkerArray of ~20 MB stalls rviz


@dataclass
class Mesh:
    """Triangles (T, 3, 3) in m, counter-clockwise seen from outside (from above for the terrain), and one RGBA
    colour (T, 4), components 0..1, per triangle."""

    triangles: np.ndarray
    colours: np.ndarray

    def __post_init__(self) -> None:
        if self.triangles.ndim != 3 or self.triangles.shape[1:] != (3, 3):
            raise ValueError(f"triangles must be (T, 3, 3), got {self.triangles.shape}")
        if self.colours.shape != (len(self.triangles), 4):
            raise ValueError(f"colours must be ({len(self.triangles)}, 4), got {self.colours.shape}")


def mesh_cells(grid: TerrainGrid, resolution_m: Optional[float]) -> int:
    """Mesh cells per side for a vertex spacing of about ``resolution_m`` (None: the heightfield's own cells).

    :raises ValueError: a spacing <= 0, or one so fine the mesh would exceed MAX_TERRAIN_TRIANGLES.
    """
    if resolution_m is None:
        return grid.cells
    if not resolution_m > 0.0 or not math.isfinite(resolution_m):
        raise ValueError(f"terrain resolution must be a finite number of m > 0, got {resolution_m}")
    size = grid.cells * grid.spacing
    n = max(1, int(round(size / resolution_m)))
    if 2 * n * n > MAX_TERRAIN_TRIANGLES:
        raise ValueError(f"terrain resolution {resolution_m} m gives {2 * n * n} triangles over {size:g} m, more "
                         f"than {MAX_TERRAIN_TRIANGLES}; use >= {size / math.sqrt(MAX_TERRAIN_TRIANGLES / 2):.2f} m")
    return n


def cell_colours(texture_rgb: np.ndarray, n: int) -> np.ndarray:
    """Mean colour (n, n, 3), 0..1, of the terrain texture over each of n x n mesh cells, indexed [ix, iy].

    :param texture_rgb: (H, W, 3) uint8 RGB; row 0 is the north edge (textures.TextureMapper), column 0 the west.
    """
    mean = cv2.resize(texture_rgb, (n, n), interpolation=cv2.INTER_AREA).astype(np.float64) / 255.0
    return mean[::-1].transpose(1, 0, 2)  # [row = north..south, col = x] -> [ix, iy]


def height_colours(grid: TerrainGrid, n: int) -> np.ndarray:
    """Colour (n, n, 3) by the mean vertex height of each cell: dark green (lowest) to light brown (highest)."""
    xs = np.linspace(grid.bounds[0], grid.bounds[1], n + 1)
    ys = np.linspace(grid.bounds[2], grid.bounds[3], n + 1)
    h = grid.heights_at(*np.meshgrid(xs, ys, indexing="ij"))
    mean = 0.25 * (h[:-1, :-1] + h[1:, :-1] + h[:-1, 1:] + h[1:, 1:])
    span = float(grid.heights.max() - grid.heights.min())
    t = (mean - grid.heights.min()) / span if span > 0.0 else np.zeros_like(mean)
    low, high = np.array([0.20, 0.36, 0.12]), np.array([0.58, 0.50, 0.32])
    return low + (high - low) * t[..., None]


def terrain_mesh(grid: TerrainGrid, resolution_m: Optional[float] = None,
                 texture_rgb: Optional[np.ndarray] = None) -> Mesh:
    """The terrain surface as 2 n^2 triangles over an (n + 1)^2 vertex grid spanning the terrain's bounds.

    Every vertex height is ``grid.heights_at`` there (Bullet's surface), and each cell is split along the same
    diagonal as Bullet's heightfield, from (ix + 1, iy) to (ix, iy + 1). At the heightfield's own spacing (None) or
    an integer fraction of it, every triangle lies on the simulated surface; a coarser spacing keeps the vertices
    on it and cuts the hills between them.

    :param resolution_m: vertex spacing, m (rounded so that whole cells span the terrain); see :func:`mesh_cells`.
    :param texture_rgb: the terrain texture, (H, W, 3) uint8 RGB: each cell gets its mean colour; None colours by
        height (:func:`height_colours`).
    """
    n = mesh_cells(grid, resolution_m)
    x0, x1, y0, y1 = grid.bounds
    X, Y = np.meshgrid(np.linspace(x0, x1, n + 1), np.linspace(y0, y1, n + 1), indexing="ij")
    vertices = np.stack((X, Y, grid.heights_at(X, Y)), axis=-1)  # [ix, iy, xyz]
    v00, v10, v01, v11 = vertices[:-1, :-1], vertices[1:, :-1], vertices[:-1, 1:], vertices[1:, 1:]
    triangles = np.stack((np.stack((v00, v10, v01), axis=2), np.stack((v10, v11, v01), axis=2)), axis=2)
    rgb = cell_colours(texture_rgb, n) if texture_rgb is not None else height_colours(grid, n)
    colours = np.concatenate((np.repeat(rgb[:, :, None, :], 2, axis=2), np.ones((n, n, 2, 1))), axis=-1)
    return Mesh(triangles.reshape(-1, 3, 3), colours.reshape(-1, 4))


def tree_mesh(trees: Sequence[TreeSpec]) -> Mesh:
    """Trunks and crowns of the trees in the world frame, each part in its own colour (world.World's bodies)."""
    triangles, colours = [], []
    for tree in trees:
        base = np.array([tree.x, tree.y, tree.z])
        for part, rgba in ((tree.shape.trunk, tree.shape.trunk_rgba), (tree.shape.crown, tree.shape.crown_rgba)):
            triangles.append(part + base)
            colours.append(np.tile(np.asarray(rgba, dtype=np.float64), (len(part), 1)))
    if not triangles:
        return Mesh(np.zeros((0, 3, 3)), np.zeros((0, 4)))
    return Mesh(np.concatenate(triangles), np.concatenate(colours))


@dataclass
class SceneMeshes:
    """What :func:`scene_meshes` builds: the terrain grid (for heights), the terrain and the trees."""

    grid: TerrainGrid
    terrain: Mesh
    trees: Mesh


def scene_meshes(config: WorldConfig, resolution_m: Optional[float] = None, textured: bool = True) -> SceneMeshes:
    """The world of ``config`` as meshes. textured: colour the terrain by its texture (generated into, or read
    from, the simulator's texture cache), else by height."""
    grid = make_terrain_grid(config)
    trees = place_trees(config, grid)
    texture = None
    if textured:
        path, _ = terrain_textures(config, grid, trees)
        bgr = cv2.imread(path, cv2.IMREAD_COLOR)
        if bgr is None:
            raise OSError(f"could not read the terrain texture {path}")
        texture = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    return SceneMeshes(grid, terrain_mesh(grid, resolution_m, texture), tree_mesh(trees))
