"""Procedural textures: grass / dirt / fungus tiles, the terrain texture with baked tree shadows, the shadow grain.
"""
from __future__ import annotations

import hashlib
import json
import os
from typing import Dict, Optional, Sequence, Tuple

import cv2
import numpy as np

from uav_common.scenarios import check_seed

from .appearance import DEFAULT, RGB, Appearance
from .config import STREAM_MATERIALS, STREAM_TEXTURE, WorldConfig, default_cache_dir
from .terrain import TerrainGrid, fractal_noise, vertex_field_at
from .trees import TreeSpec


_CACHE_VERSION = 1  # bump when the texture generator changes, so stale cached PNGs are not reused
_TILE_PX = 256  # material tile size (texels); tiles wrap seamlessly
GRAIN_TILE_M = 4.0  # the shadows' grain texture spans 4 m (64 texels: ~6 cm, like the terrain texture)


_GREEN_GRASS: Tuple[RGB, RGB, RGB] = ((55, 92, 30), (92, 132, 46), (150, 148, 70))  # dark, mid, dry


def _material_tile(kind: str, rng: np.random.Generator,
                   grass_rgb: Optional[Tuple[RGB, RGB, RGB]] = None) -> np.ndarray:
    """Seamless (wrapping) RGB float tile, _TILE_PX square, values 0..255: 'grass', 'dirt' or 'fungus';
    ``grass_rgb`` replaces the green grass colours (dark, mid, dry) of an appearance."""
    n = _TILE_PX
    coarse = fractal_noise(rng, n, n, 4, 4, 0.55, periodic=True)
    fine = fractal_noise(rng, n, n, 32, 3, 0.5, periodic=True)
    grain = rng.random((n, n))
    shift = rng.uniform(-10.0, 10.0, 3)  # per-seed shade variation
    if kind == "grass":
        dark, mid, dry = (np.array(c) for c in (grass_rgb or _GREEN_GRASS))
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


def _look_key(look: Appearance) -> str:
    """File-name part of an appearance's textures ("" for the default's, so their cache names stay as they were)."""
    return "" if look.texture_fields == DEFAULT.texture_fields else f"_{_cache_key(look.texture_fields)}"


def material_tile_paths(seed: int, cache_dir: Optional[str] = None, look: Appearance = DEFAULT) -> Dict[str, str]:
    """Generate (or reuse) the seeded grass / dirt / fungus tiles as PNGs; returns material -> path."""
    directory = cache_dir or default_cache_dir()
    os.makedirs(directory, exist_ok=True)
    paths = {}
    for index, kind in enumerate(("grass", "dirt", "fungus")):
        path = os.path.join(directory, f"{kind}_seed{check_seed(seed)}_v{_CACHE_VERSION}{_look_key(look)}.png")
        if not os.path.exists(path):
            rng = np.random.default_rng([seed, STREAM_MATERIALS, index])
            _write_png_atomic(path, _material_tile(kind, rng, look.grass_rgb))
        paths[kind] = path
    return paths


class TextureMapper:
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


def _shadow_mask(triangles_world: np.ndarray, mapper: TextureMapper, light: np.ndarray,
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


def _ambient_only_factor(normals_dot_light: np.ndarray, look: Appearance) -> np.ndarray:
    """Texel multiplier that turns the renderer's lit shading into shadow (ambient-only) shading."""
    return look.ambient / (look.ambient + look.diffuse * np.maximum(normals_dot_light, 0.0))


def _cache_key(fields: Dict[str, object]) -> str:
    return hashlib.sha1(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:12]


def terrain_textures(config: WorldConfig, grid: TerrainGrid, trees: Sequence[TreeSpec]) -> Tuple[str, str]:
    """Generate (or reuse) the terrain texture PNGs: (with baked tree shadows, without) paths; the same file twice
    when shadows are off. Cached under keys of everything that shapes them."""
    directory = config.cache_dir or default_cache_dir()
    os.makedirs(directory, exist_ok=True)
    look = config.look
    base_fields: Dict[str, object] = {"v": _CACHE_VERSION, "seed": config.seed, "px": config.texture_size_px,
                                      "bounds": [round(b, 6) for b in grid.bounds]}
    if _look_key(look):
        base_fields["look"] = look.texture_fields
    light_fields = {"ambient": look.ambient, "diffuse": look.diffuse} if look.name != DEFAULT.name else {}
    base_path = os.path.join(directory, f"terrain_base_seed{config.seed}_{_cache_key(base_fields)}.png")
    lit_fields = dict(base_fields, heights=hashlib.sha1(grid.heights.tobytes()).hexdigest(),
                      light=[round(c, 6) for c in config.light_direction],
                      trees=[[t.shape.kind, round(t.x, 4), round(t.y, 4), round(t.z, 4)] for t in trees],
                      **light_fields)
    lit_path = os.path.join(directory, f"terrain_seed{config.seed}_{_cache_key(lit_fields)}.png")
    shadows = config.shadows and bool(trees)
    if os.path.exists(base_path) and (not shadows or os.path.exists(lit_path)):
        return (lit_path if shadows else base_path), base_path

    mapper = TextureMapper(grid, config.texture_size_px)
    n = mapper.px
    tiles = {kind: cv2.cvtColor(cv2.imread(path), cv2.COLOR_BGR2RGB).astype(np.float32)
             for kind, path in material_tile_paths(config.seed, directory, look).items()}
    rng = np.random.default_rng([config.seed, STREAM_TEXTURE])
    # Patches of dirt and fungus in the grass; patch size ~ 5-15 m (lattice 6 over 60 m).
    dirt_w = np.clip((fractal_noise(rng, n, n, 6, 3, 0.5) - (0.58 - look.bare_soil)) * 6.0, 0.0, 1.0)
    fungus_w = np.clip((fractal_noise(rng, n, n, 5, 3, 0.5) - 0.6) * 6.0, 0.0, 1.0) * (1.0 - dirt_w)
    tone = 0.9 + 0.2 * fractal_noise(rng, n, n, 12, 2, 0.5)  # breaks the tile repetition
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
        n_dot_l = vertex_field_at(grid, grid.vertex_normals() @ light, xs_c[cols], ys_c[rows])
        darken = 1.0 - mask[rows, cols] * (1.0 - _ambient_only_factor(n_dot_l, look))
        lit = base.copy()
        lit[rows, cols] *= darken[:, None].astype(np.float32)
        _write_png_atomic(lit_path, lit)
    _write_png_atomic(base_path, base)
    return (lit_path if shadows else base_path), base_path


_GRAIN_PX = 64
GRAIN_MEAN = 0.9  # mean texel value (0..1) of the shadow grain texture


def grain_texture_path(cache_dir: Optional[str]) -> str:
    """Grey grain texture of the target shadows (texel values 0.8..1.0, mean 0.9), generated once into the cache."""
    directory = cache_dir or default_cache_dir()
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, f"shadow_grain_v{_CACHE_VERSION}.png")
    if not os.path.exists(path):
        rng = np.random.default_rng(STREAM_MATERIALS)
        grain = GRAIN_MEAN + 0.1 * (2.0 * rng.random((_GRAIN_PX, _GRAIN_PX)) - 1.0)
        _write_png_atomic(path, np.repeat(255.0 * grain[..., None], 3, axis=2))
    return path
