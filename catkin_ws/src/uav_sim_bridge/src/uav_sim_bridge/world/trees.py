"""Deciduous trees and pines: their shapes and where they stand (clear of the area the UAV flies through).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Tuple

import cv2
import numpy as np

from .config import STREAM_TREES, WorldConfig
from .meshes import blob, cone, prism
from .terrain import TerrainGrid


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
        main = blob((0.0, 0.0, cz), (rx, rx * rng.uniform(0.85, 1.0), rz), 6, 3, rng, 0.15)
        off = rng.uniform(0.0, 2.0 * math.pi)
        side = blob((0.55 * rx * math.cos(off), 0.55 * rx * math.sin(off), cz + 0.35 * rz),
                     (0.6 * rx, 0.6 * rx, 0.7 * rz), 5, 2, rng, 0.1)
        crown_rgba = (rng.uniform(0.20, 0.32), rng.uniform(0.40, 0.52), rng.uniform(0.10, 0.18), 1.0)
        return TreeShape(kind, prism(trunk_r, -0.3, cz, 5, rng), np.concatenate((main, side)), float(trunk_r),
                         float(trunk_h), float(1.1 * rx), trunk_rgba, crown_rgba)
    if kind == "pine":
        trunk_r = rng.uniform(0.12, 0.18)
        base = rng.uniform(0.7, 1.2)
        r0 = rng.uniform(1.3, 1.8)
        layers = []
        z, r, hgt = base, r0, rng.uniform(2.0, 2.5)
        for _ in range(3):
            # open cones: their undersides face the ground, away from every camera above them
            layers.append(cone(z, hgt, r, 6, float(rng.uniform(0.0, math.pi)), closed=False))
            z += 0.55 * hgt
            r *= 0.72
            hgt *= 0.85
        crown_rgba = (rng.uniform(0.08, 0.15), rng.uniform(0.27, 0.36), rng.uniform(0.11, 0.17), 1.0)
        return TreeShape(kind, prism(trunk_r, -0.3, base + 1.0, 5, rng), np.concatenate(layers), float(trunk_r),
                         float(base), float(r0), trunk_rgba, crown_rgba)
    raise ValueError(f"unknown tree kind {kind!r}")


def place_trees(config: WorldConfig, grid: TerrainGrid) -> List[TreeSpec]:
    """Trees from the seed: outside the hull of spawn point + target area (grown by crown + clearance), near it."""
    rng = np.random.default_rng([config.seed, STREAM_TREES])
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
