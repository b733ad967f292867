"""Triangle-mesh primitives (prisms, blobs, cones, boxes) and the flat-shaded vertex layout pybullet wants.

Flat-shaded low-poly meshes: one vertex per face corner, so each face gets its own normal.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np


def flat_mesh(triangles: np.ndarray) -> Tuple[List[List[float]], List[int], List[List[float]]]:
    """(T, 3, 3) counter-clockwise (seen from outside) triangles -> pybullet vertices, indices, normals."""
    tris = np.asarray(triangles, dtype=np.float64)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    vertices = tris.reshape(-1, 3)
    normals = np.repeat(n, 3, axis=0)
    return vertices.tolist(), list(range(len(vertices))), normals.tolist()


def prism(radius: float, z0: float, z1: float, sides: int, rng: Optional[np.random.Generator] = None) -> np.ndarray:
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


def blob(center: Sequence[float], radii: Sequence[float], segments: int, rings: int,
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


def cone(base_z: float, height: float, radius: float, sides: int, phase: float, closed: bool = True) -> np.ndarray:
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


def box_triangles(half: Sequence[float], center: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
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


def convex_hull_ccw(points: np.ndarray) -> np.ndarray:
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
