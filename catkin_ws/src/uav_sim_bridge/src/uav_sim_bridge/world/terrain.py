"""The terrain: fractal value-noise heightmap and the grid Bullet's heightfield uses (same triangle split).
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

from uav_common.scenarios import check_seed

from .config import STREAM_HEIGHTMAP, WorldConfig


def _smooth_value_noise(rng: np.random.Generator, lattice: int, xs: np.ndarray, ys: np.ndarray,
                        periodic: bool) -> np.ndarray:
    """Value noise on a ``lattice`` x ``lattice`` grid of random values, quintic-interpolated (C2-continuous).

    xs, ys: sample coordinates in lattice units, in [0, lattice]. Returns (len(xs), len(ys)) in [0, 1].
    periodic: the lattice wraps, so the field tiles seamlessly with period ``lattice``.
    """
    values = rng.random((lattice + 1, lattice + 1))
    if periodic:
        values[-1, :] = values[0, :]
        values[:, -1] = values[:, 0]

    def split(coords: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        i = np.clip(np.floor(coords).astype(np.int64), 0, lattice - 1)
        f = coords - i
        return i, f * f * f * (f * (f * 6.0 - 15.0) + 10.0)

    ix, sx = split(xs)
    iy, sy = split(ys)
    sx, sy = sx[:, None], sy[None, :]
    v00 = values[np.ix_(ix, iy)]
    v10 = values[np.ix_(ix + 1, iy)]
    v01 = values[np.ix_(ix, iy + 1)]
    v11 = values[np.ix_(ix + 1, iy + 1)]
    return (v00 * (1.0 - sx) + v10 * sx) * (1.0 - sy) + (v01 * (1.0 - sx) + v11 * sx) * sy


def fractal_noise(rng: np.random.Generator, nx: int, ny: int, base_lattice: int, octaves: int,
                   persistence: float, periodic: bool = False) -> np.ndarray:
    """Sum of octaves of smooth value noise ("render clouds"), normalised to [0, 1], shape (nx, ny).

    Octave k has a lattice of base_lattice * 2**k cells across the field and amplitude persistence**k; octaves
    finer than two samples per lattice cell are dropped (they would alias into noise). periodic: tiles seamlessly.
    """
    total = np.zeros((nx, ny))
    for k in range(octaves):
        lattice = base_lattice * 2 ** k
        if k > 0 and 2 * lattice > min(nx, ny) - 1:
            break
        if periodic:
            xs, ys = np.arange(nx) * (lattice / nx), np.arange(ny) * (lattice / ny)
        else:
            xs, ys = np.linspace(0.0, lattice, nx), np.linspace(0.0, lattice, ny)
        total += persistence ** k * _smooth_value_noise(rng, lattice, xs, ys, periodic)
    span = total.max() - total.min()
    return (total - total.min()) / span if span > 0 else np.zeros_like(total)


def generate_heightmap(seed: int, cells: int, max_height_m: float, octaves: int = 4, base_lattice: int = 3,
                       persistence: float = 0.5) -> np.ndarray:
    """Continuous fractal heightmap (GIMP "Render Clouds"-like), deterministic from ``seed``.

    Returns (cells + 1, cells + 1) float64 heights (m) at the grid vertices, indexed [ix, iy] (x east first),
    spanning exactly [0, max_height_m]. base_lattice: hills across the map at the coarsest octave.
    """
    if cells < 2:
        raise ValueError(f"cells must be >= 2, got {cells}")
    if max_height_m < 0.0:
        raise ValueError(f"max_height_m must be >= 0, got {max_height_m}")
    rng = np.random.default_rng([check_seed(seed), STREAM_HEIGHTMAP])
    return max_height_m * fractal_noise(rng, cells + 1, cells + 1, base_lattice, octaves, persistence)


# --------------------------------------------------------------------------------------------------------------
# Terrain grid (heights + interpolation identical to Bullet's btHeightfieldTerrainShape)
# --------------------------------------------------------------------------------------------------------------

class TerrainGrid:
    """Terrain heights in map at the vertices of a regular grid, with Bullet's triangle split.

    heights[ix, iy] is the height (m) at x = x0 + ix * spacing, y = y0 + iy * spacing. Each cell is split along the
    diagonal from (ix + 1, iy) to (ix, iy + 1), as Bullet's heightfield does (checked against rayTest).
    """

    def __init__(self, heights: np.ndarray, x0: float, y0: float, spacing: float) -> None:
        self.heights = heights
        self.x0 = x0
        self.y0 = y0
        self.spacing = spacing
        self.cells = heights.shape[0] - 1

    @property
    def bounds(self) -> Tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the terrain (m)."""
        size = self.cells * self.spacing
        return (self.x0, self.x0 + size, self.y0, self.y0 + size)

    def heights_at(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Terrain heights (m) at arrays of map points; points off the terrain get the nearest edge height."""
        u = np.clip((np.asarray(xs, dtype=np.float64) - self.x0) / self.spacing, 0.0, self.cells)
        v = np.clip((np.asarray(ys, dtype=np.float64) - self.y0) / self.spacing, 0.0, self.cells)
        # points on grid lines up to rounding: snap, so a vertex height (the spawn point's 0) comes back exactly
        u = np.where(np.abs(u - np.round(u)) < 1e-9, np.round(u), u)
        v = np.where(np.abs(v - np.round(v)) < 1e-9, np.round(v), v)
        i = np.minimum(np.floor(u).astype(np.int64), self.cells - 1)
        j = np.minimum(np.floor(v).astype(np.int64), self.cells - 1)
        fu, fv = u - i, v - j
        h = self.heights
        h00, h10, h01, h11 = h[i, j], h[i + 1, j], h[i, j + 1], h[i + 1, j + 1]
        lower = fu + fv <= 1.0  # triangle (00, 10, 01), else (10, 11, 01)
        return np.where(lower,
                        h00 + fu * (h10 - h00) + fv * (h01 - h00),
                        h11 + (1.0 - fu) * (h01 - h11) + (1.0 - fv) * (h10 - h11))

    def vertex_normals(self) -> np.ndarray:
        """(cells + 1, cells + 1, 3) unit normals at the vertices, from central differences."""
        gx, gy = np.gradient(self.heights, self.spacing)
        n = np.stack((-gx, -gy, np.ones_like(gx)), axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def make_terrain_grid(config: WorldConfig) -> TerrainGrid:
    cells = config.heightfield_cells
    spacing = config.terrain_size_m / cells
    half = 0.5 * config.terrain_size_m
    # Snap the grid so a vertex sits on the map origin: the spawn point then has exactly the shifted height 0.
    x0 = round((config.terrain_center_xy[0] - half) / spacing) * spacing
    y0 = round((config.terrain_center_xy[1] - half) / spacing) * spacing
    i0, j0 = int(round(-x0 / spacing)), int(round(-y0 / spacing))
    if not (0 <= i0 <= cells and 0 <= j0 <= cells):
        raise ValueError(f"terrain {config.terrain_size_m} m around {config.terrain_center_xy} misses the origin")
    raw = generate_heightmap(config.seed, cells, config.max_slope_height_m)
    h0 = raw[i0, j0]
    # Level pad around the spawn point (flat within the radius, blending back to the hills at twice that), so the
    # UAV stands upright there and takes off from height 0.
    xs = x0 + spacing * np.arange(cells + 1)
    ys = y0 + spacing * np.arange(cells + 1)
    r = np.hypot(xs[:, None], ys[None, :])
    t = np.clip((r - config.spawn_pad_radius_m) / (config.spawn_pad_radius_m + 1e-9), 0.0, 1.0)
    blend = t * t * (3.0 - 2.0 * t)
    heights = (h0 + (raw - h0) * blend) - h0
    heights[i0, j0] = 0.0
    return TerrainGrid(heights, x0, y0, spacing)


def vertex_field_at(grid: TerrainGrid, field_values: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a per-vertex scalar field at map points."""
    u = np.clip((xs - grid.x0) / grid.spacing, 0.0, grid.cells - 1e-9)
    v = np.clip((ys - grid.y0) / grid.spacing, 0.0, grid.cells - 1e-9)
    i, j = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - i, v - j
    f = field_values
    return ((f[i, j] * (1 - fu) + f[i + 1, j] * fu) * (1 - fv) + (f[i, j + 1] * (1 - fu) + f[i + 1, j + 1] * fu) * fv)
