"""The targets' shadows: a visual-only polygon under each cube, lit by the ambient term only.

The TinyRenderer's own shadow pass would add ~3 ms per frame for a 20 % darkening with self-shadowing stripes on the
terrain (see agri_uav/render_bench.py); these polygons cost a handful of triangles. Shapes are made once per yaw
step (15 deg: a cube repeats every 90 deg) and then only moved and re-tinted: pybullet never frees a visual shape,
so re-creating them per episode would leak memory.
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Optional

import cv2
import numpy as np
import pybullet as p

from uav_common.frames import IDENTITY_QUAT, Quat
from uav_common.scenarios import TARGET_EDGE_M

from .meshes import convex_hull_ccw
from .terrain import TerrainGrid
from .textures import GRAIN_MEAN, GRAIN_TILE_M, TextureMapper, grain_texture_path


_DECAL_CLEARANCE_M = 0.02  # shadows float this far above the highest ground under them: no depth fighting
_DECAL_YAW_BINS = 6  # shadow shapes are built for yaw in steps of 15 deg


class TargetShadows:
    """One shadow body per target, following it (:meth:`place`); ``body_ids[i]`` is -1 until target i is placed."""

    def __init__(self, client: int, grid: TerrainGrid, mapper: TextureMapper, light: np.ndarray, ground_path: str,
                 cache_dir: Optional[str], count: int, pb: Any = p) -> None:
        """:param light: unit vector towards the sun (map). :param ground_path: PNG of the terrain texture without
        the tree shadows, whose colour tints the target shadows. :param count: number of targets.
        :param pb: what the visuals are made with: pybullet, or the world's recording stand-in for it
        (fast_render.SceneRecorder.pybullet), so that its camera renderer sees them."""
        self.client = client
        self._pb = pb
        self.grid = grid
        self._mapper = mapper
        self._light = light
        self.body_ids: List[int] = [-1] * count
        self._yaw_bins: List[int] = [-1] * count
        self._shapes: Dict[int, int] = {}  # yaw bin -> visual shape id
        self._hulls: Dict[int, np.ndarray] = {}  # yaw bin -> (k, 2) polygon in the shape frame (m)
        self._ground_rgb = cv2.cvtColor(cv2.imread(ground_path), cv2.COLOR_BGR2RGB)
        self._grain_texture = self._pb.loadTexture(grain_texture_path(cache_dir), physicsClientId=client)

    def _shape(self, yaw_bin: int) -> int:
        """Visual shape of a resting target's shadow on level ground, for cube yaw ``yaw_bin`` * 15 deg (cached).

        Frame: origin at the centre of the cube's footprint, axes parallel to map; the polygon is the convex hull
        of the cube's corners projected along the light onto z = 0 (kept in ``_hulls``).
        """
        if yaw_bin in self._shapes:
            return self._shapes[yaw_bin]
        yaw = yaw_bin * (0.5 * math.pi / _DECAL_YAW_BINS)
        half = 0.5 * TARGET_EDGE_M
        cs, sn = math.cos(yaw), math.sin(yaw)
        light = self._light
        projected = np.array([(cs * sx - sn * sy - z * light[0] / light[2], sn * sx + cs * sy - z * light[1] / light[2])
                              for sx in (-half, half) for sy in (-half, half) for z in (0.0, TARGET_EDGE_M)])
        hull = convex_hull_ccw(projected)
        vertices = np.concatenate((hull, np.zeros((len(hull), 1))), axis=1)
        indices = [index for k in range(1, len(hull) - 1) for index in (0, k, k + 1)]  # fan of the convex hull
        # Normals away from the light: the renderer then applies only the ambient term, i.e. shadow shading.
        normals = np.tile(-light, (len(hull), 1))
        shape = self._pb.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(), indices=indices,
                                           uvs=np.clip(hull / GRAIN_TILE_M + 0.5, 0.0, 1.0 - 1e-6).tolist(),
                                           normals=normals.tolist(),
                                           physicsClientId=self.client)
        self._shapes[yaw_bin] = shape
        self._hulls[yaw_bin] = hull
        return shape

    def place(self, i: int, x: float, y: float, yaw: float) -> None:
        """Lay the shadow of target i, resting at map (x, y) (m) with heading yaw (rad), on the ground plane fitted
        under it, tinted with the local ground colour."""
        c = self.client
        step = 0.5 * math.pi / _DECAL_YAW_BINS
        yaw_bin = int(round((yaw % (0.5 * math.pi)) / step)) % _DECAL_YAW_BINS
        if yaw_bin != self._yaw_bins[i]:  # rare: targets are mostly moved without yaw
            if self.body_ids[i] >= 0:
                self._pb.removeBody(self.body_ids[i], physicsClientId=c)
            body = self._pb.createMultiBody(0.0, -1, self._shape(yaw_bin), physicsClientId=c)
            self._pb.changeVisualShape(body, -1, textureUniqueId=self._grain_texture, physicsClientId=c)
            self.body_ids[i] = body
            self._yaw_bins[i] = yaw_bin
        hull = self._hulls[yaw_bin]
        # ground under the polygon: fit a plane, tilt the polygon onto it, lift it clear of the bumps
        samples = np.concatenate((hull, 0.5 * hull, np.zeros((1, 2))))
        heights = self.grid.heights_at(x + samples[:, 0], y + samples[:, 1])
        design = np.concatenate((np.ones((len(samples), 1)), samples), axis=1)
        coeffs = np.linalg.lstsq(design, heights, rcond=None)[0]
        lift = max(0.0, float((heights - design @ coeffs).max())) + _DECAL_CLEARANCE_M
        pb = self._pb
        pb.resetBasePositionAndOrientation(self.body_ids[i], [x, y, float(coeffs[0]) + lift],
                                           tilt_to_slope(float(coeffs[1]), float(coeffs[2])), physicsClientId=c)
        pb.changeVisualShape(self.body_ids[i], -1, rgbaColor=self._tint(x + hull[:, 0], y + hull[:, 1]),
                             physicsClientId=c)

    def _tint(self, xs: np.ndarray, ys: np.ndarray) -> List[float]:
        """RGBA multiplier for a shadow polygon: the mean unshadowed ground colour over its bounding box, divided by
        the grain texture's mean, so that the ambient-lit shadow matches shadowed ground."""
        cols_rows = self._mapper.to_texel(np.stack((xs, ys), axis=-1))
        c0, r0 = np.floor(cols_rows.min(axis=0)).astype(int)
        c1, r1 = np.ceil(cols_rows.max(axis=0)).astype(int)
        n = self._mapper.px
        patch = self._ground_rgb[max(0, r0):min(n, r1 + 1), max(0, c0):min(n, c1 + 1)].reshape(-1, 3)
        mean = patch.mean(axis=0) / 255.0 / GRAIN_MEAN
        return [float(v) for v in np.clip(mean, 0.0, 1.0)] + [1.0]


def tilt_to_slope(slope_x: float, slope_y: float) -> Quat:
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
