"""The simulated physical environment of thesis 2.3 in pybullet: uneven textured terrain, trees, five red targets.

Pure Python, no ROS imports. Frame: ``map`` (ENU, z up, m), origin at the UAV spawn point, where the terrain height
is exactly 0.

Design, driven by the TinyRenderer's cost (every pixel the frontal camera draws costs ~0.3 us, every triangle in the
scene ~0.35 us whether seen or not; see benchmark/render_bench.py):
- the terrain is one heightfield for collision and one visual mesh over the *same* vertices and the same triangle
  split, so depth images, rayTest and :meth:`World.terrain_height` agree to float precision; 2 m cells keep the
  rolling 1-2 m hills of the thesis heightmap at ~1.8k triangles;
- a single procedural texture (grass / dirt / fungus tiles blended by noise) covers the whole terrain, so the grass
  detail costs no triangles;
- shadows are part of the scene, not of the renderer: tree shadows are baked into the terrain texture, and every
  target has a shadow polygon lying on the ground (a visual-only body whose normals face away from the light, so
  only the ambient term lights it, tinted with the local ground colour). The TinyRenderer's own shadow pass would
  add ~3 ms per frame for a 20 % darkening with self-shadowing stripes on the terrain. Shadow shapes are made once
  per yaw step and then only moved and re-tinted: pybullet never frees a visual shape, so re-creating them per
  episode would leak memory.
- trees and targets are created before the terrain so that, drawn first, they hide the terrain pixels behind them
  from the (expensive) fragment shader through the depth test.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import pybullet as p

from uav_sim_bridge.cameras import DEFAULT_LIGHT_DIRECTION, LIGHT_AMBIENT, LIGHT_DIFFUSE
from uav_sim_bridge.frames import IDENTITY_QUAT, Quat, Vec3, quat_from_euler

XY = Tuple[float, float]

# Independent random streams derived from one seed, so that e.g. changing the tree count leaves the terrain alone.
_STREAM_HEIGHTMAP = 1
_STREAM_TREES = 2
_STREAM_TEXTURE = 3
_STREAM_MATERIALS = 4
_STREAM_SCENARIO = 5

_CACHE_VERSION = 1  # bump when the texture generator changes, so stale cached PNGs are not reused
_TILE_PX = 256  # material tile size (texels); tiles wrap seamlessly
TARGET_EDGE_M = 1.0
TARGET_COLOR_RGBA = (0.85, 0.04, 0.04, 1.0)
_DECAL_CLEARANCE_M = 0.02  # target shadows float this far above the highest ground under them: no depth fighting
_DECAL_YAW_BINS = 6  # target shadow shapes are built for yaw in steps of 15 deg (a cube repeats every 90 deg)
_GRAIN_TILE_M = 4.0  # the shadows' grain texture spans 4 m (64 texels: ~6 cm, like the terrain texture)


# --------------------------------------------------------------------------------------------------------------
# Scenarios (thesis table 5.4 and 6.1.2), pure functions
# --------------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TargetLimits:
    """Workspace and target-placement limits of thesis table 5.4 (m, map frame).

    Targets are placed inside the workspace shrunk by the *_lim margins, i.e. x in [x_min + x_min_lim,
    x_max - x_max_lim] and y in [y_min + y_min_lim, y_max - y_max_lim], and any two targets differ by more than
    cubes_toll in x *and* in y (the thesis checks both coordinates).
    """

    x_min: float = -2.0
    x_max: float = 22.0
    y_min: float = -10.0
    y_max: float = 15.0
    x_min_lim: float = 5.0
    x_max_lim: float = 3.0
    y_min_lim: float = 3.0
    y_max_lim: float = 3.0
    cubes_toll: float = 2.5

    @property
    def target_box(self) -> Tuple[float, float, float, float]:
        """(x_lo, x_hi, y_lo, y_hi) of the area targets are placed in (m)."""
        return (self.x_min + self.x_min_lim, self.x_max - self.x_max_lim,
                self.y_min + self.y_min_lim, self.y_max - self.y_max_lim)


SCENARIOS: Tuple[str, ...] = ("scattered", "vineyard_row")
VINEYARD_ROW_START: XY = (4.0, -6.0)
VINEYARD_ROW_END: XY = (18.0, 10.0)


def scenario_positions(name: str, seed: int, limits: Optional[TargetLimits] = None, count: int = 5,
                       max_draws: int = 20000) -> List[XY]:
    """Target (x, y) positions in map (m) for a named scenario.

    ``scattered``: uniform in ``limits.target_box``, every pair more than ``cubes_toll`` apart in x and in y;
    reproducible from ``seed`` (rejection sampling, restarting when a partial layout leaves no room; raises
    RuntimeError after ``max_draws`` draws). ``vineyard_row``: ``count`` targets evenly spaced on the diagonal from
    (4, -6) to (18, 10) (thesis 6.1.2); the seed does not matter.
    """
    limits = limits if limits is not None else TargetLimits()
    if name == "scattered":
        return _scattered_positions(seed, limits, count, max_draws)
    if name == "vineyard_row":
        xs = np.linspace(VINEYARD_ROW_START[0], VINEYARD_ROW_END[0], count)
        ys = np.linspace(VINEYARD_ROW_START[1], VINEYARD_ROW_END[1], count)
        return [(float(x), float(y)) for x, y in zip(xs, ys)]
    raise ValueError(f"unknown scenario {name!r}; valid scenarios: {', '.join(SCENARIOS)}")


def _scattered_positions(seed: int, limits: TargetLimits, count: int, max_draws: int) -> List[XY]:
    x_lo, x_hi, y_lo, y_hi = limits.target_box
    if x_hi < x_lo or y_hi < y_lo:
        raise ValueError(f"empty target area {limits.target_box} from {limits}")
    rng = np.random.default_rng([_check_seed(seed), _STREAM_SCENARIO])
    toll = limits.cubes_toll
    placed: List[XY] = []
    fails_in_a_row = 0
    for _ in range(max_draws):
        if len(placed) == count:
            break
        x, y = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(y_lo, y_hi))
        if all(abs(x - px) > toll and abs(y - py) > toll for px, py in placed):
            placed.append((x, y))
            fails_in_a_row = 0
        else:
            fails_in_a_row += 1
            if fails_in_a_row > 200:  # the partial layout blocks the rest: start over
                placed.clear()
                fails_in_a_row = 0
    if len(placed) < count:
        raise RuntimeError(f"could not place {count} targets more than cubes_toll={toll} m apart in x and y inside "
                           f"{limits.target_box} within {max_draws} draws; relax the limits or the tolerance")
    return placed


def _check_seed(seed: int) -> int:
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


# --------------------------------------------------------------------------------------------------------------
# Noise and heightmap
# --------------------------------------------------------------------------------------------------------------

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


def _fractal_noise(rng: np.random.Generator, nx: int, ny: int, base_lattice: int, octaves: int,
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
    rng = np.random.default_rng([_check_seed(seed), _STREAM_HEIGHTMAP])
    return max_height_m * _fractal_noise(rng, cells + 1, cells + 1, base_lattice, octaves, persistence)


# --------------------------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------------------------

@dataclass
class WorldConfig:
    """Everything that defines the world; all lengths in m, map frame.

    terrain_size_m: side of the square terrain, centred near terrain_center_xy (snapped so that a grid vertex lies
    on the map origin); the default 60 m covers the thesis workspace x [-2, 22], y [-10, 15] with 15+ m margins.
    heightfield_cells: grid cells per side, for collision and visual alike (render cost grows with it).
    max_slope_height_m: height range of the hills (thesis heightmap "size z"), 1-2 m.
    num_trees / pine_fraction: trees placed from the seed outside the area the UAV flies through between the
    spawn point and the targets. shadows: bake tree shadows into the terrain and drape shadows under the targets.
    light_direction: unit vector towards the sun; pass the same to cameras.render. texture_size_px: side of the
    terrain texture (60 m / 1024 px = 6 cm per texel, about the frontal camera's ground resolution below the UAV).
    cache_dir: where generated textures are kept (default: <tmp>/uav_sim_bridge_cache), keyed by seed and
    parameters. scenario: initial target layout (see scenario_positions), with limits from table 5.4.
    spawn_pad_radius_m: the ground is level within this radius of the spawn point (blending back to the hills at
    twice the radius). tree_clearance_m: gap between a crown and the hull of spawn point + target area.
    """

    seed: int = 0
    terrain_size_m: float = 60.0
    terrain_center_xy: XY = (10.0, 2.5)
    heightfield_cells: int = 30
    max_slope_height_m: float = 1.5
    num_trees: int = 12
    pine_fraction: float = 0.4
    shadows: bool = True
    light_direction: Vec3 = DEFAULT_LIGHT_DIRECTION
    texture_size_px: int = 1024
    cache_dir: Optional[str] = None
    scenario: str = "scattered"
    limits: TargetLimits = field(default_factory=TargetLimits)
    spawn_pad_radius_m: float = 2.5
    tree_clearance_m: float = 1.5

    def __post_init__(self) -> None:
        _check_seed(self.seed)
        if self.heightfield_cells < 2:
            raise ValueError(f"heightfield_cells must be >= 2, got {self.heightfield_cells}")
        if self.terrain_size_m <= 0.0:
            raise ValueError(f"terrain_size_m must be > 0, got {self.terrain_size_m}")
        if self.max_slope_height_m < 0.0:
            raise ValueError(f"max_slope_height_m must be >= 0, got {self.max_slope_height_m}")
        if self.num_trees < 0:
            raise ValueError(f"num_trees must be >= 0, got {self.num_trees}")
        norm = math.sqrt(sum(c * c for c in self.light_direction))
        if not norm > 0.0 or self.light_direction[2] <= 0.05 * norm:
            raise ValueError(f"light_direction must point above the horizon, got {self.light_direction}")
        self.light_direction = tuple(c / norm for c in self.light_direction)  # type: ignore[assignment]


def default_cache_dir() -> str:
    """Directory of generated textures shared by all runs: <tmp>/uav_sim_bridge_cache."""
    return os.path.join(tempfile.gettempdir(), "uav_sim_bridge_cache")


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


def _make_terrain_grid(config: WorldConfig) -> TerrainGrid:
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


# --------------------------------------------------------------------------------------------------------------
# Low-poly meshes (flat-shaded: one vertex per face corner so each face gets its own normal)
# --------------------------------------------------------------------------------------------------------------

def _flat_mesh(triangles: np.ndarray) -> Tuple[List[List[float]], List[int], List[List[float]]]:
    """(T, 3, 3) counter-clockwise (seen from outside) triangles -> pybullet vertices, indices, normals."""
    tris = np.asarray(triangles, dtype=np.float64)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    vertices = tris.reshape(-1, 3)
    normals = np.repeat(n, 3, axis=0)
    return vertices.tolist(), list(range(len(vertices))), normals.tolist()


def _prism(radius: float, z0: float, z1: float, sides: int, rng: Optional[np.random.Generator] = None) -> np.ndarray:
    """Side faces of a vertical regular prism (trunk), (2 * sides, 3, 3); ends hidden in the ground / canopy."""
    phase = float(rng.uniform(0.0, 2.0 * math.pi)) if rng is not None else 0.0
    a = phase + np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    ring0 = np.stack((radius * np.cos(a), radius * np.sin(a), np.full(sides, z0)), axis=-1)
    ring1 = ring0.copy()
    ring1[:, 2] = z1
    tris = []
    for k in range(sides):
        m = (k + 1) % sides
        tris.append((ring0[k], ring0[m], ring1[m]))
        tris.append((ring0[k], ring1[m], ring1[k]))
    return np.array(tris)


def _blob(center: Sequence[float], radii: Sequence[float], segments: int, rings: int,
          rng: np.random.Generator, jitter: float) -> np.ndarray:
    """Low-poly ellipsoid (oak canopy) with radially jittered vertices, (2 * segments * (rings - 1), 3, 3)."""
    cx, cy, cz = center
    rx, ry, rz = radii
    lat = np.linspace(0.0, math.pi, rings + 1)[1:-1]  # interior rings, poles added separately
    lon = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False) + rng.uniform(0.0, math.pi)
    grid = np.empty((len(lat), segments, 3))
    for r_i, th in enumerate(lat):
        k = 1.0 + rng.uniform(-jitter, jitter, segments)
        grid[r_i, :, 0] = cx + rx * k * math.sin(th) * np.cos(lon)
        grid[r_i, :, 1] = cy + ry * k * math.sin(th) * np.sin(lon)
        grid[r_i, :, 2] = cz + rz * math.cos(th) * (1.0 + rng.uniform(-jitter, jitter, segments) * 0.5)
    top = np.array([cx, cy, cz + rz])
    bottom = np.array([cx, cy, cz - rz * 0.8])  # flatter underside, like a real crown
    tris = []
    for k in range(segments):
        m = (k + 1) % segments
        tris.append((top, grid[0, k], grid[0, m]))
        for r_i in range(len(lat) - 1):
            a, b, c, d = grid[r_i, k], grid[r_i, m], grid[r_i + 1, k], grid[r_i + 1, m]
            tris.append((a, c, d))
            tris.append((a, d, b))
        tris.append((bottom, grid[-1, m], grid[-1, k]))
    return np.array(tris)


def _cone(base_z: float, height: float, radius: float, sides: int, phase: float, closed: bool = True) -> np.ndarray:
    """Vertical cone (pine layer), (sides or 2 * sides, 3, 3); closed adds the base, seen only from below."""
    a = phase + np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    ring = np.stack((radius * np.cos(a), radius * np.sin(a), np.full(sides, base_z)), axis=-1)
    apex = np.array([0.0, 0.0, base_z + height])
    centre = np.array([0.0, 0.0, base_z])
    tris = []
    for k in range(sides):
        m = (k + 1) % sides
        tris.append((ring[k], ring[m], apex))
        if closed:
            tris.append((centre, ring[m], ring[k]))
    return np.array(tris)


def _box_triangles(half: Sequence[float], center: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Axis-aligned box, (12, 3, 3), outward counter-clockwise faces."""
    hx, hy, hz = half
    c = np.asarray(center, dtype=np.float64)
    v = np.array([[sx * hx, sy * hy, sz * hz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)]) + c
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    tris = []
    for a, b, cc, d in quads:
        tris.append((v[a], v[b], v[cc]))
        tris.append((v[a], v[cc], v[d]))
    return np.array(tris)


# --------------------------------------------------------------------------------------------------------------
# Trees
# --------------------------------------------------------------------------------------------------------------

@dataclass
class TreeShape:
    """Low-poly geometry of one tree in its own frame (origin at the trunk base on the ground, z up, m)."""

    kind: str  # 'oak' or 'pine'
    trunk: np.ndarray  # (T, 3, 3) counter-clockwise triangles
    crown: np.ndarray
    trunk_radius_m: float
    trunk_top_m: float  # height of the trunk's collision cylinder
    crown_radius_m: float  # horizontal reach of the crown from the trunk axis
    trunk_rgba: Tuple[float, float, float, float]
    crown_rgba: Tuple[float, float, float, float]


@dataclass
class TreeSpec:
    """A tree placed in map: trunk base (x, y, z) in m, on the lowest ground around the trunk."""

    shape: TreeShape
    x: float
    y: float
    z: float


def _make_tree_shape(kind: str, rng: np.random.Generator) -> TreeShape:
    """Oak: trunk and a wide, low crown of two jittered blobs. Pine: thin trunk and three stacked cones."""
    trunk_rgba = (rng.uniform(0.30, 0.40), rng.uniform(0.20, 0.27), rng.uniform(0.11, 0.16), 1.0)
    if kind == "oak":
        trunk_r = rng.uniform(0.15, 0.24)
        trunk_h = rng.uniform(1.6, 2.4)
        rx = rng.uniform(1.8, 2.6)
        rz = rng.uniform(1.1, 1.5)
        cz = trunk_h + 0.75 * rz
        main = _blob((0.0, 0.0, cz), (rx, rx * rng.uniform(0.85, 1.0), rz), 6, 3, rng, 0.15)
        off = rng.uniform(0.0, 2.0 * math.pi)
        side = _blob((0.55 * rx * math.cos(off), 0.55 * rx * math.sin(off), cz + 0.35 * rz),
                     (0.6 * rx, 0.6 * rx, 0.7 * rz), 5, 2, rng, 0.1)
        crown_rgba = (rng.uniform(0.20, 0.32), rng.uniform(0.40, 0.52), rng.uniform(0.10, 0.18), 1.0)
        return TreeShape(kind, _prism(trunk_r, -0.3, cz, 5, rng), np.concatenate((main, side)), float(trunk_r),
                         float(trunk_h), float(1.1 * rx), trunk_rgba, crown_rgba)
    if kind == "pine":
        trunk_r = rng.uniform(0.12, 0.18)
        base = rng.uniform(0.7, 1.2)
        r0 = rng.uniform(1.3, 1.8)
        layers = []
        z, r, hgt = base, r0, rng.uniform(2.0, 2.5)
        for _ in range(3):
            # open cones: their undersides face the ground, away from every camera above them
            layers.append(_cone(z, hgt, r, 6, float(rng.uniform(0.0, math.pi)), closed=False))
            z += 0.55 * hgt
            r *= 0.72
            hgt *= 0.85
        crown_rgba = (rng.uniform(0.08, 0.15), rng.uniform(0.27, 0.36), rng.uniform(0.11, 0.17), 1.0)
        return TreeShape(kind, _prism(trunk_r, -0.3, base + 1.0, 5, rng), np.concatenate(layers), float(trunk_r),
                         float(base), float(r0), trunk_rgba, crown_rgba)
    raise ValueError(f"unknown tree kind {kind!r}")


def _place_trees(config: WorldConfig, grid: TerrainGrid) -> List[TreeSpec]:
    """Trees from the seed: outside the hull of spawn point + target area (grown by crown + clearance), near it."""
    rng = np.random.default_rng([config.seed, _STREAM_TREES])
    x_lo, x_hi, y_lo, y_hi = config.limits.target_box
    keep_out = np.array([[0.0, 0.0], [x_lo, y_lo], [x_hi, y_lo], [x_hi, y_hi], [x_lo, y_hi]], dtype=np.float32)
    keep_out = cv2.convexHull(keep_out)
    tx0, tx1, ty0, ty1 = grid.bounds
    margin = 4.0
    reach = 12.0  # trees this far around the area stay in the frontal camera's view from inside it
    sx0, sx1 = max(tx0 + margin, min(x_lo, 0.0) - reach), min(tx1 - margin, x_hi + reach)
    sy0, sy1 = max(ty0 + margin, min(y_lo, 0.0) - reach), min(ty1 - margin, y_hi + reach)
    trees: List[TreeSpec] = []
    for _ in range(200 * max(1, config.num_trees)):
        if len(trees) == config.num_trees:
            break
        shape = _make_tree_shape("pine" if rng.random() < config.pine_fraction else "oak", rng)
        x, y = float(rng.uniform(sx0, sx1)), float(rng.uniform(sy0, sy1))
        outside = -cv2.pointPolygonTest(keep_out, (x, y), True)
        if outside < shape.crown_radius_m + config.tree_clearance_m:
            continue
        if any(math.hypot(x - t.x, y - t.y) < shape.crown_radius_m + t.shape.crown_radius_m + 1.0 for t in trees):
            continue
        a = np.linspace(0.0, 2.0 * math.pi, 6, endpoint=False)
        r = shape.trunk_radius_m
        z = float(grid.heights_at(x + r * np.cos(a), y + r * np.sin(a)).min())
        trees.append(TreeSpec(shape, x, y, z))
    if len(trees) < config.num_trees:
        raise RuntimeError(f"could fit only {len(trees)} of {config.num_trees} trees around the target area")
    return trees


# --------------------------------------------------------------------------------------------------------------
# Textures
# --------------------------------------------------------------------------------------------------------------

def _material_tile(kind: str, rng: np.random.Generator) -> np.ndarray:
    """Seamless (wrapping) RGB float tile, _TILE_PX square, values 0..255: 'grass', 'dirt' or 'fungus'."""
    n = _TILE_PX
    coarse = _fractal_noise(rng, n, n, 4, 4, 0.55, periodic=True)
    fine = _fractal_noise(rng, n, n, 32, 3, 0.5, periodic=True)
    grain = rng.random((n, n))
    shift = rng.uniform(-10.0, 10.0, 3)  # per-seed shade variation
    if kind == "grass":
        dark, mid, dry = np.array([55, 92, 30]), np.array([92, 132, 46]), np.array([150, 148, 70])
        w_dry = np.clip((coarse - 0.55) * 3.0, 0.0, 1.0)[..., None]
        base = dark + (mid - dark) * fine[..., None]
        rgb = base * (1.0 - w_dry) + dry * w_dry
        rgb = rgb * (0.8 + 0.4 * grain[..., None])
    elif kind == "dirt":
        dark, light = np.array([92, 70, 46]), np.array([150, 118, 80])
        rgb = dark + (light - dark) * (0.6 * coarse + 0.4 * fine)[..., None]
        pebbles = (grain > 0.97)[..., None]
        rgb = np.where(pebbles, rgb * 1.3, rgb * (0.88 + 0.2 * rng.random((n, n))[..., None]))
    elif kind == "fungus":
        moss, yellow, dark = np.array([112, 120, 52]), np.array([165, 155, 78]), np.array([58, 64, 30])
        rgb = moss + (yellow - moss) * fine[..., None]
        blotch = np.clip((coarse - 0.6) * 4.0, 0.0, 1.0)[..., None]
        rgb = rgb * (1.0 - blotch) + dark * blotch
        rgb = rgb * (0.85 + 0.3 * grain[..., None])
    else:
        raise ValueError(f"unknown material {kind!r}")
    return np.clip(rgb + shift, 0.0, 255.0)


def _write_png_atomic(path: str, rgb: np.ndarray) -> None:
    """Write an RGB image as PNG via a temporary file, so a concurrent reader never sees half a file."""
    tmp = f"{path}.{os.getpid()}.tmp.png"
    if not cv2.imwrite(tmp, cv2.cvtColor(np.clip(rgb, 0, 255).astype(np.uint8), cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {tmp}")
    os.replace(tmp, path)


def material_tile_paths(seed: int, cache_dir: Optional[str] = None) -> Dict[str, str]:
    """Generate (or reuse) the seeded grass / dirt / fungus tiles as PNGs; returns material -> path."""
    directory = cache_dir or default_cache_dir()
    os.makedirs(directory, exist_ok=True)
    paths = {}
    for index, kind in enumerate(("grass", "dirt", "fungus")):
        path = os.path.join(directory, f"{kind}_seed{_check_seed(seed)}_v{_CACHE_VERSION}.png")
        if not os.path.exists(path):
            _write_png_atomic(path, _material_tile(kind, np.random.default_rng([seed, _STREAM_MATERIALS, index])))
        paths[kind] = path
    return paths


class _TextureMapper:
    """Terrain texture <-> map coordinates. Texel (row, col) centre: x = x0 + (col + .5) * s,
    y = y0 + size - (row + .5) * s (row 0 is the north edge: the TinyRenderer samples v = 1 at the top row)."""

    def __init__(self, grid: TerrainGrid, size_px: int) -> None:
        self.x0, _, self.y0, _ = grid.bounds
        self.size_m = grid.cells * grid.spacing
        self.px = size_px
        self.texel_m = self.size_m / size_px

    def texel_centres(self) -> Tuple[np.ndarray, np.ndarray]:
        c = np.arange(self.px)
        return self.x0 + (c + 0.5) * self.texel_m, self.y0 + self.size_m - (c + 0.5) * self.texel_m

    def to_texel(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) map points -> (N, 2) (col, row) float texel coordinates, cv2 convention (centres at integers)."""
        col = (xy[:, 0] - self.x0) / self.texel_m - 0.5
        row = (self.y0 + self.size_m - xy[:, 1]) / self.texel_m - 0.5
        return np.stack((col, row), axis=-1)

    def uv(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) map points -> mesh (u, v), kept inside [0, 1) so the sampler never reads past the edge."""
        u = (xy[:, 0] - self.x0) / self.size_m
        v = (xy[:, 1] - self.y0) / self.size_m
        return np.clip(np.stack((u, v), axis=-1), 0.0, 1.0 - 1e-6)


def _project_to_ground(points: np.ndarray, light: np.ndarray, grid: TerrainGrid) -> np.ndarray:
    """Shadow of (N, 3) map points on the terrain along -light: (N, 2) ground xy (m).

    Fixed-point iteration on the ground height; converges fast because the hills are gentle.
    """
    xy = points[:, :2].copy()
    for _ in range(4):
        t = (points[:, 2] - grid.heights_at(xy[:, 0], xy[:, 1])) / light[2]
        xy = points[:, :2] - np.maximum(t, 0.0)[:, None] * light[None, :2]
    return xy


def _shadow_mask(triangles_world: np.ndarray, mapper: _TextureMapper, light: np.ndarray,
                 grid: TerrainGrid) -> np.ndarray:
    """Float mask (px, px) in [0, 1] of the ground shadowed by the given (T, 3, 3) map triangles (antialiased)."""
    shift = 4  # sub-texel precision of cv2's polygon filling
    mask = np.zeros((mapper.px, mapper.px), dtype=np.uint8)
    flat = triangles_world.reshape(-1, 3)
    ground = mapper.to_texel(_project_to_ground(flat, light, grid)).reshape(-1, 3, 2)
    pts = np.round(ground * (1 << shift)).astype(np.int32)
    for tri in pts:
        cv2.fillConvexPoly(mask, tri, 255, lineType=cv2.LINE_AA, shift=shift)
    # ~1 texel of penumbra: the sun's 0.5 deg disc blurs a 5 m tree's shadow edge by ~5 cm
    return cv2.GaussianBlur(mask, (3, 3), 0).astype(np.float64) / 255.0


def _ambient_only_factor(normals_dot_light: np.ndarray) -> np.ndarray:
    """Texel multiplier that turns the renderer's lit shading into shadow (ambient-only) shading."""
    return LIGHT_AMBIENT / (LIGHT_AMBIENT + LIGHT_DIFFUSE * np.maximum(normals_dot_light, 0.0))


def _cache_key(fields: Dict[str, object]) -> str:
    return hashlib.sha1(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:12]


def _terrain_textures(config: WorldConfig, grid: TerrainGrid, trees: Sequence[TreeSpec]) -> Tuple[str, str]:
    """Generate (or reuse) the terrain texture PNGs: (with baked tree shadows, without) paths; the same file twice
    when shadows are off. Cached under keys of everything that shapes them."""
    directory = config.cache_dir or default_cache_dir()
    os.makedirs(directory, exist_ok=True)
    base_fields: Dict[str, object] = {"v": _CACHE_VERSION, "seed": config.seed, "px": config.texture_size_px,
                                      "bounds": [round(b, 6) for b in grid.bounds]}
    base_path = os.path.join(directory, f"terrain_base_seed{config.seed}_{_cache_key(base_fields)}.png")
    lit_fields = dict(base_fields, heights=hashlib.sha1(grid.heights.tobytes()).hexdigest(),
                      light=[round(c, 6) for c in config.light_direction],
                      trees=[[t.shape.kind, round(t.x, 4), round(t.y, 4), round(t.z, 4)] for t in trees])
    lit_path = os.path.join(directory, f"terrain_seed{config.seed}_{_cache_key(lit_fields)}.png")
    shadows = config.shadows and bool(trees)
    if os.path.exists(base_path) and (not shadows or os.path.exists(lit_path)):
        return (lit_path if shadows else base_path), base_path

    mapper = _TextureMapper(grid, config.texture_size_px)
    n = mapper.px
    tiles = {kind: cv2.cvtColor(cv2.imread(path), cv2.COLOR_BGR2RGB).astype(np.float32)
             for kind, path in material_tile_paths(config.seed, directory).items()}
    rng = np.random.default_rng([config.seed, _STREAM_TEXTURE])
    # Patches of dirt and fungus in the grass; patch size ~ 5-15 m (lattice 6 over 60 m).
    dirt_w = np.clip((_fractal_noise(rng, n, n, 6, 3, 0.5) - 0.58) * 6.0, 0.0, 1.0)
    fungus_w = np.clip((_fractal_noise(rng, n, n, 5, 3, 0.5) - 0.6) * 6.0, 0.0, 1.0) * (1.0 - dirt_w)
    tone = 0.9 + 0.2 * _fractal_noise(rng, n, n, 12, 2, 0.5)  # breaks the tile repetition
    reps = -(-n // _TILE_PX)

    def tiled(kind: str) -> np.ndarray:
        return np.tile(tiles[kind], (reps, reps, 1))[:n, :n]

    # noise arrays are [x-ish, y-ish]; any orientation is fine for a random field, transpose to [row, col]
    dirt_w, fungus_w, tone = (a.T[..., None].astype(np.float32) for a in (dirt_w, fungus_w, tone))
    base = (tiled("grass") * (1.0 - dirt_w - fungus_w) + tiled("dirt") * dirt_w + tiled("fungus") * fungus_w) * tone
    if shadows:
        light = np.asarray(config.light_direction, dtype=np.float64)
        world_tris = [part + np.array([t.x, t.y, t.z]) for t in trees for part in (t.shape.trunk, t.shape.crown)]
        mask = _shadow_mask(np.concatenate(world_tris), mapper, light, grid)
        rows, cols = np.nonzero(mask > 0.0)
        xs_c, ys_c = mapper.texel_centres()
        n_dot_l = _vertex_field_at(grid, grid.vertex_normals() @ light, xs_c[cols], ys_c[rows])
        darken = 1.0 - mask[rows, cols] * (1.0 - _ambient_only_factor(n_dot_l))
        lit = base.copy()
        lit[rows, cols] *= darken[:, None].astype(np.float32)
        _write_png_atomic(lit_path, lit)
    _write_png_atomic(base_path, base)
    return (lit_path if shadows else base_path), base_path


def _vertex_field_at(grid: TerrainGrid, field_values: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a per-vertex scalar field at map points."""
    u = np.clip((xs - grid.x0) / grid.spacing, 0.0, grid.cells - 1e-9)
    v = np.clip((ys - grid.y0) / grid.spacing, 0.0, grid.cells - 1e-9)
    i, j = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - i, v - j
    f = field_values
    return ((f[i, j] * (1 - fu) + f[i + 1, j] * fu) * (1 - fv) + (f[i, j + 1] * (1 - fu) + f[i + 1, j + 1] * fu) * fv)


# --------------------------------------------------------------------------------------------------------------
# The world
# --------------------------------------------------------------------------------------------------------------

def _convex_hull_ccw(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of (N, 2) points (monotone chain)."""
    pts = sorted(map(tuple, np.round(points, 9)))
    if len(pts) < 3:
        return np.array(pts)

    def cross(o: Tuple[float, ...], a: Tuple[float, ...], b: Tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: List[Tuple[float, ...]] = []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    upper: List[Tuple[float, ...]] = []
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    return np.array(lower[:-1] + upper[:-1])


class World:
    """Terrain, trees and the five targets, built into an existing pybullet client.

    Body ids (pybullet unique ids, also the values of camera segmentation images): ``terrain_body_id``,
    ``tree_body_ids`` (with ``tree_positions`` and ``tree_kinds`` in the same order), ``target_body_ids`` (index i
    is ``target_i``), ``shadow_body_ids`` (visual-only shadow polygons of the targets, -1 without shadows; a
    target's shadow body is re-created, with a new id, only when its yaw crosses a 15 deg step). Move targets only
    through :meth:`move_target` and friends, which keep them resting on the terrain and their shadows under them.
    """

    def __init__(self, client: int, config: Optional[WorldConfig] = None,
                 target_xy: Optional[Sequence[XY]] = None) -> None:
        """Build the scene. target_xy: initial target positions (m); default: ``config.scenario`` from the seed."""
        self.client = client
        self.config = config if config is not None else WorldConfig()
        cfg = self.config
        self.light_direction: Vec3 = tuple(cfg.light_direction)  # type: ignore[assignment]
        self._light = np.asarray(self.light_direction, dtype=np.float64)
        self.grid = _make_terrain_grid(cfg)
        self._trees = _place_trees(cfg, self.grid)
        lit_path, base_path = _terrain_textures(cfg, self.grid, self._trees)
        self.terrain_texture_path = lit_path  # PNG on the terrain (with the baked tree shadows)
        self.ground_texture_path = base_path  # the same ground without shadows
        self._mapper = _TextureMapper(self.grid, cfg.texture_size_px)

        # Draw order = creation order: occluders first (see module notes).
        self.tree_body_ids: List[int] = [self._create_tree(t) for t in self._trees]
        self.tree_positions: List[Vec3] = [(t.x, t.y, t.z) for t in self._trees]  # trunk base on the ground
        self.tree_kinds: List[str] = [t.shape.kind for t in self._trees]  # 'oak' or 'pine'
        positions = list(target_xy) if target_xy is not None else scenario_positions(cfg.scenario, cfg.seed,
                                                                                     cfg.limits)
        self.target_names: List[str] = [f"target_{i}" for i in range(len(positions))]
        self.target_body_ids: List[int] = [self._create_target() for _ in positions]
        self.terrain_body_id = self._create_terrain()
        self._terrain_texture = p.loadTexture(lit_path, physicsClientId=client)
        p.changeVisualShape(self.terrain_body_id, -1, textureUniqueId=self._terrain_texture,
                            physicsClientId=client)
        self.shadow_body_ids: List[int] = [-1] * len(positions)
        self._shadow_yaw_bins: List[int] = [-1] * len(positions)
        self._shadow_shapes: Dict[int, int] = {}  # yaw bin -> visual shape id
        self._shadow_hulls: Dict[int, np.ndarray] = {}  # yaw bin -> (k, 2) polygon in the shape frame (m)
        if cfg.shadows:
            # ground colour without tree shadows: tints the target shadows; grain: their texture detail
            self._ground_rgb = cv2.cvtColor(cv2.imread(base_path), cv2.COLOR_BGR2RGB)
            self._grain_texture = p.loadTexture(_grain_texture_path(cfg.cache_dir), physicsClientId=client)
        self._target_poses: List[Tuple[float, float, float, float]] = [(0.0, 0.0, 0.0, 0.0)] * len(positions)
        self.move_targets(positions)

    # --- terrain -------------------------------------------------------------------------------------------

    @property
    def terrain_bounds(self) -> Tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the terrain in map (m)."""
        return self.grid.bounds

    def terrain_height(self, x: float, y: float) -> float:
        """Terrain height (m) in map at (x, y), identical to the heightfield collision; edge height off the map."""
        return float(self.grid.heights_at(np.array([x]), np.array([y]))[0])

    def terrain_heights(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`terrain_height`."""
        return self.grid.heights_at(xs, ys)

    def _create_terrain(self) -> int:
        g = self.grid
        h = g.heights
        mid = 0.5 * (h.min() + h.max())  # Bullet centres a heightfield on the middle of its height range
        n = g.cells + 1
        collision = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD, meshScale=[g.spacing, g.spacing, 1.0], heightfieldData=h.flatten(order="F").tolist(),
            numHeightfieldRows=n, numHeightfieldColumns=n, physicsClientId=self.client)
        # Visual mesh over the same vertices and triangle split, in the body frame (centred like the heightfield).
        size = g.cells * g.spacing
        xs = g.x0 + g.spacing * np.arange(n)
        ys = g.y0 + g.spacing * np.arange(n)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        centre = np.array([g.x0 + 0.5 * size, g.y0 + 0.5 * size, mid])
        vertices = np.stack((X, Y, h), axis=-1).reshape(-1, 3) - centre
        uvs = self._mapper.uv(np.stack((X, Y), axis=-1).reshape(-1, 2))
        idx = np.arange(n * n).reshape(n, n)  # vertex index of (ix, iy)
        v00, v10, v01, v11 = idx[:-1, :-1], idx[1:, :-1], idx[:-1, 1:], idx[1:, 1:]
        indices = np.stack((v00, v10, v01, v10, v11, v01), axis=-1).reshape(-1)
        visual = p.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(), indices=indices.tolist(),
                                     uvs=uvs.tolist(), normals=g.vertex_normals().reshape(-1, 3).tolist(),
                                     rgbaColor=[1.0, 1.0, 1.0, 1.0], physicsClientId=self.client)
        return p.createMultiBody(0.0, collision, visual, basePosition=centre.tolist(), physicsClientId=self.client)

    # --- trees ---------------------------------------------------------------------------------------------

    def _create_tree(self, tree: TreeSpec) -> int:
        """One static multibody per tree: trunk as the base, crown as a fixed link (segmentation: one id)."""
        c = self.client
        shape = tree.shape
        tv, ti, tn = _flat_mesh(shape.trunk)
        cv_, ci, cn = _flat_mesh(shape.crown)
        trunk_visual = p.createVisualShape(p.GEOM_MESH, vertices=tv, indices=ti, normals=tn,
                                           rgbaColor=list(shape.trunk_rgba), physicsClientId=c)
        crown_visual = p.createVisualShape(p.GEOM_MESH, vertices=cv_, indices=ci, normals=cn,
                                           rgbaColor=list(shape.crown_rgba), physicsClientId=c)
        trunk_collision = p.createCollisionShape(p.GEOM_CYLINDER, radius=shape.trunk_radius_m,
                                                 height=shape.trunk_top_m + 0.3,
                                                 collisionFramePosition=[0.0, 0.0, 0.5 * (shape.trunk_top_m - 0.3)],
                                                 physicsClientId=c)
        # a mesh collision shape from bare vertices is their convex hull: good enough for a crown
        crown_collision = p.createCollisionShape(p.GEOM_MESH, vertices=shape.crown.reshape(-1, 3).tolist(),
                                                 physicsClientId=c)
        return p.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=trunk_collision, baseVisualShapeIndex=trunk_visual,
            basePosition=[tree.x, tree.y, tree.z],
            linkMasses=[0.0], linkCollisionShapeIndices=[crown_collision], linkVisualShapeIndices=[crown_visual],
            linkPositions=[[0.0, 0.0, 0.0]], linkOrientations=[list(IDENTITY_QUAT)],
            linkInertialFramePositions=[[0.0, 0.0, 0.0]], linkInertialFrameOrientations=[list(IDENTITY_QUAT)],
            linkParentIndices=[0], linkJointTypes=[p.JOINT_FIXED], linkJointAxis=[[0.0, 0.0, 1.0]],
            physicsClientId=c)

    # --- targets -------------------------------------------------------------------------------------------

    def _create_target(self) -> int:
        half = [0.5 * TARGET_EDGE_M] * 3
        collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client)
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=list(TARGET_COLOR_RGBA),
                                     physicsClientId=self.client)
        return p.createMultiBody(0.0, collision, visual, basePosition=[0.0, 0.0, -100.0],
                                 physicsClientId=self.client)

    def _footprint(self, x: float, y: float, yaw: float) -> np.ndarray:
        """(N, 2) sample points of a target's footprint: corners, edge points and the terrain vertices inside."""
        half = 0.5 * TARGET_EDGE_M
        c, s = math.cos(yaw), math.sin(yaw)
        t = np.linspace(-half, half, 5)
        local = np.concatenate([np.stack((t, np.full(5, e)), -1) for e in (-half, half)] +
                               [np.stack((np.full(5, e), t), -1) for e in (-half, half)])
        pts = np.stack((x + c * local[:, 0] - s * local[:, 1], y + s * local[:, 0] + c * local[:, 1]), -1)
        g = self.grid
        ix = np.arange(math.floor((x - g.x0) / g.spacing) - 1, math.ceil((x - g.x0) / g.spacing) + 2)
        iy = np.arange(math.floor((y - g.y0) / g.spacing) - 1, math.ceil((y - g.y0) / g.spacing) + 2)
        vx, vy = np.meshgrid(g.x0 + g.spacing * ix, g.y0 + g.spacing * iy, indexing="ij")
        dx, dy = vx.ravel() - x, vy.ravel() - y
        inside = (np.abs(c * dx + s * dy) <= half) & (np.abs(-s * dx + c * dy) <= half)
        return np.concatenate((pts, np.stack((vx.ravel()[inside], vy.ravel()[inside]), -1)))

    def resting_height(self, x: float, y: float, yaw: float = 0.0) -> float:
        """Centre z (m) of a target at (x, y, yaw) resting on the highest terrain under its footprint."""
        pts = self._footprint(x, y, yaw)
        return float(self.grid.heights_at(pts[:, 0], pts[:, 1]).max()) + 0.5 * TARGET_EDGE_M

    def move_target(self, i: int, x: float, y: float, yaw: float = 0.0) -> Vec3:
        """Place target i at map (x, y) (m), heading yaw (rad), resting on the terrain; returns its centre."""
        if not 0 <= i < len(self.target_body_ids):
            raise IndexError(f"target index {i} out of range 0..{len(self.target_body_ids) - 1}")
        x0, x1, y0, y1 = self.grid.bounds
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise ValueError(f"target position ({x}, {y}) is off the terrain {self.grid.bounds}")
        z = self.resting_height(x, y, yaw)
        p.resetBasePositionAndOrientation(self.target_body_ids[i], [x, y, z], quat_from_euler(0.0, 0.0, yaw),
                                          physicsClientId=self.client)
        self._target_poses[i] = (x, y, z, yaw)
        if self.config.shadows:
            self._place_shadow(i)
        return (x, y, z)

    def move_targets(self, xy_list: Sequence[XY]) -> None:
        """Place the targets at the given map (x, y) positions (m), in index order, yaw 0."""
        if len(xy_list) != len(self.target_body_ids):
            raise ValueError(f"expected {len(self.target_body_ids)} positions, got {len(xy_list)}")
        for i, (x, y) in enumerate(xy_list):
            self.move_target(i, float(x), float(y))

    def move_model(self, name: str, x: float, y: float, yaw: float = 0.0) -> Vec3:
        """:meth:`move_target` by model name ('target_3'); the node's SetModelState maps to this."""
        if name not in self.target_names:
            raise KeyError(f"unknown model {name!r}; models: {', '.join(self.target_names)}")
        return self.move_target(self.target_names.index(name), x, y, yaw)

    def target_positions(self) -> List[Vec3]:
        """Centres (x, y, z) of the targets in map (m), index order."""
        return [(x, y, z) for x, y, z, _ in self._target_poses]

    def models(self) -> Dict[str, int]:
        """Model name -> pybullet body id of everything a user may move (the targets)."""
        return dict(zip(self.target_names, self.target_body_ids))

    def _shadow_shape(self, yaw_bin: int) -> int:
        """Visual shape of a resting target's shadow on level ground, for cube yaw ``yaw_bin`` * 15 deg (cached).

        Frame: origin at the centre of the cube's footprint, axes parallel to map; the polygon is the convex hull
        of the cube's corners projected along the light onto z = 0 (kept in ``_shadow_hulls``).
        """
        if yaw_bin in self._shadow_shapes:
            return self._shadow_shapes[yaw_bin]
        yaw = yaw_bin * (0.5 * math.pi / _DECAL_YAW_BINS)
        half = 0.5 * TARGET_EDGE_M
        cs, sn = math.cos(yaw), math.sin(yaw)
        light = self._light
        projected = np.array([(cs * sx - sn * sy - z * light[0] / light[2], sn * sx + cs * sy - z * light[1] / light[2])
                              for sx in (-half, half) for sy in (-half, half) for z in (0.0, TARGET_EDGE_M)])
        hull = _convex_hull_ccw(projected)
        vertices = np.concatenate((hull, np.zeros((len(hull), 1))), axis=1)
        indices = [index for k in range(1, len(hull) - 1) for index in (0, k, k + 1)]  # fan of the convex hull
        # Normals away from the light: the renderer then applies only the ambient term, i.e. shadow shading.
        normals = np.tile(-light, (len(hull), 1))
        shape = p.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(), indices=indices,
                                    uvs=np.clip(hull / _GRAIN_TILE_M + 0.5, 0.0, 1.0 - 1e-6).tolist(),
                                    normals=normals.tolist(),
                                    physicsClientId=self.client)
        self._shadow_shapes[yaw_bin] = shape
        self._shadow_hulls[yaw_bin] = hull
        return shape

    def _place_shadow(self, i: int) -> None:
        """Lay target i's shadow on the ground plane fitted under it, tinted with the local ground colour."""
        c = self.client
        x, y, _, yaw = self._target_poses[i]
        step = 0.5 * math.pi / _DECAL_YAW_BINS
        yaw_bin = int(round((yaw % (0.5 * math.pi)) / step)) % _DECAL_YAW_BINS
        if yaw_bin != self._shadow_yaw_bins[i]:  # rare: targets are mostly moved without yaw
            if self.shadow_body_ids[i] >= 0:
                p.removeBody(self.shadow_body_ids[i], physicsClientId=c)
            body = p.createMultiBody(0.0, -1, self._shadow_shape(yaw_bin), physicsClientId=c)
            p.changeVisualShape(body, -1, textureUniqueId=self._grain_texture, physicsClientId=c)
            self.shadow_body_ids[i] = body
            self._shadow_yaw_bins[i] = yaw_bin
        hull = self._shadow_hulls[yaw_bin]
        # ground under the polygon: fit a plane, tilt the polygon onto it, lift it clear of the bumps
        samples = np.concatenate((hull, 0.5 * hull, np.zeros((1, 2))))
        heights = self.grid.heights_at(x + samples[:, 0], y + samples[:, 1])
        design = np.concatenate((np.ones((len(samples), 1)), samples), axis=1)
        coeffs = np.linalg.lstsq(design, heights, rcond=None)[0]
        lift = max(0.0, float((heights - design @ coeffs).max())) + _DECAL_CLEARANCE_M
        p.resetBasePositionAndOrientation(self.shadow_body_ids[i], [x, y, float(coeffs[0]) + lift],
                                          _tilt_to_slope(float(coeffs[1]), float(coeffs[2])), physicsClientId=c)
        p.changeVisualShape(self.shadow_body_ids[i], -1, rgbaColor=self._shadow_tint(x + hull[:, 0], y + hull[:, 1]),
                            physicsClientId=c)

    def _shadow_tint(self, xs: np.ndarray, ys: np.ndarray) -> List[float]:
        """RGBA multiplier for a shadow polygon: the mean unshadowed ground colour over its bounding box, divided by
        the grain texture's mean, so that the ambient-lit shadow matches shadowed ground."""
        cols_rows = self._mapper.to_texel(np.stack((xs, ys), axis=-1))
        c0, r0 = np.floor(cols_rows.min(axis=0)).astype(int)
        c1, r1 = np.ceil(cols_rows.max(axis=0)).astype(int)
        n = self._mapper.px
        patch = self._ground_rgb[max(0, r0):min(n, r1 + 1), max(0, c0):min(n, c1 + 1)].reshape(-1, 3)
        mean = patch.mean(axis=0) / 255.0 / _GRAIN_MEAN
        return [float(v) for v in np.clip(mean, 0.0, 1.0)] + [1.0]


def _tilt_to_slope(slope_x: float, slope_y: float) -> Quat:
    """Quaternion turning map z onto the normal of the plane z = slope_x * x + slope_y * y."""
    normal = np.array([-slope_x, -slope_y, 1.0])
    normal /= np.linalg.norm(normal)
    axis = np.cross([0.0, 0.0, 1.0], normal)
    sin_angle = float(np.linalg.norm(axis))
    if sin_angle < 1e-12:
        return IDENTITY_QUAT
    half = 0.5 * math.asin(min(1.0, sin_angle))
    ax, ay, az = axis / sin_angle * math.sin(half)
    return (float(ax), float(ay), float(az), math.cos(half))


_GRAIN_PX = 64
_GRAIN_MEAN = 0.9  # mean texel value (0..1) of the shadow grain texture


def _grain_texture_path(cache_dir: Optional[str]) -> str:
    """Grey grain texture of the target shadows (texel values 0.8..1.0, mean 0.9), generated once into the cache."""
    directory = cache_dir or default_cache_dir()
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, f"shadow_grain_v{_CACHE_VERSION}.png")
    if not os.path.exists(path):
        rng = np.random.default_rng(_STREAM_MATERIALS)
        grain = _GRAIN_MEAN + 0.1 * (2.0 * rng.random((_GRAIN_PX, _GRAIN_PX)) - 1.0)
        _write_png_atomic(path, np.repeat(255.0 * grain[..., None], 3, axis=2))
    return path


# --------------------------------------------------------------------------------------------------------------
# The UAV body
# --------------------------------------------------------------------------------------------------------------

IRIS_MASS_KG = 1.5
IRIS_INERTIA_DIAG = (0.029125, 0.029125, 0.055225)  # kg m^2, PX4 SITL iris model
IRIS_COLLISION_SIZE_M = (0.47, 0.47, 0.11)


def _iris_visual_triangles() -> np.ndarray:
    """Dark central body and four rotor discs, placed so that neither camera sees them up to ~15 deg of tilt.

    The frontal camera sits at x = 0.1 m, the downward one at z = -0.04 m; the body stays behind and above them
    (x <= 0.06 m, z >= -0.02 m), the discs 7 cm above the lens plane, 0.1 m in radius, at the Iris rotor positions.
    """
    body = _box_triangles((0.08, 0.06, 0.035), (-0.02, 0.0, 0.015))
    parts = [body]
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        disc = _cone(0.07, 0.0001, 0.10, 8, 0.0)  # a flat octagon: a cone of no height, closed below
        disc[:, :, 0] += 0.13 * sx
        disc[:, :, 1] += 0.22 * sy
        parts.append(disc)
    return np.concatenate(parts)


def create_iris(client: int, position: Sequence[float] = (0.0, 0.0, 0.5 * IRIS_COLLISION_SIZE_M[2]),
                orientation: Quat = IDENTITY_QUAT) -> int:
    """Create the Iris quadrotor body (base_link at its centre of mass) and return its pybullet body id.

    Box collision 0.47 x 0.47 x 0.11 m, 1.5 kg, inertia diag (0.029125, 0.029125, 0.055225) kg m^2, no damping
    (aerodynamic drag is modelled by the flight dynamics code). Default pose: resting on the ground at the spawn.
    """
    half = [0.5 * s for s in IRIS_COLLISION_SIZE_M]
    collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vertices, indices, normals = _flat_mesh(_iris_visual_triangles())
    visual = p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices, normals=normals,
                                 rgbaColor=[0.12, 0.12, 0.13, 1.0], physicsClientId=client)
    body = p.createMultiBody(IRIS_MASS_KG, collision, visual, basePosition=list(position),
                             baseOrientation=list(orientation), physicsClientId=client)
    p.changeDynamics(body, -1, mass=IRIS_MASS_KG, localInertiaDiagonal=list(IRIS_INERTIA_DIAG),
                     linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
    return body
