"""Planner and renderer of the simulator-labelled segmentation data set (beyond thesis 3.2.1): which scenes, poses,
target layouts and appearances a data set holds (all drawn from its seed), and the PyBullet simulator of
uav_sim_bridge that renders them. The files they go into are :mod:`drone_ml_main.segmentation.dataset_files`'; the
whole run and its CLI :mod:`drone_ml_main.segmentation.dataset`'s.

The simulated UAV is teleported (``set_model``; no flight controller involved) through varied poses in seeded
scenes, and every frontal frame comes with its exact mask from the renderer's segmentation buffer.

Scenes. Frame i of a split belongs to scene i // frames_per_scene; a scene is
``Simulator(SimConfig(seed=scene_seed, scenario=...))`` with ``scenario`` "scattered" (70 %) or "vineyard_row"; its
terrain, trees, baked shadows and textures follow from the scene seed. Scene seeds are
``SPLIT_SEED_BASE[split] + seed * SCENES_PER_SEED + k`` (uav_common.seeds.SEGMENTATION): the three splits never
share a scene (any ``seed`` below 1000), and no data set ever uses a mission's (evaluation) world seed. Scene k is
seen under appearance ``appearances[k % len(appearances)]`` (uav_sim_bridge.world.appearance; default: the
default preset only, as in the thesis), so the presets are balanced over the scenes.

Frames. Every frame has a kind (KIND_SHARES, exact proportions per split, shuffled): the scenario's own layout seen
from around and between the targets (``scene``), 1-5 targets placed at random pixels of the view (``cluster``), a
target cut by the image border (``edge``), targets 12-26 m away (``far``), two cubes one behind the other along the
view line, superimposed as in thesis figure 3.7a (``overlap``), targets next to a tree, its crown and shadow
(``tree``), and no target at all (``empty``, 10 %). The UAV is 1.5-6 m above the terrain with roll and pitch within
+-8 deg (the attitude during manoeuvres) and any heading. Targets that a frame does not use are parked out of view
behind the UAV. Everything is drawn from generators seeded by (seed, split, frame), so the output is byte-identical
for a seed.

Units: metres, radians inside, degrees in the manifest's ``rpy_deg``; map frame ENU, base_link FLU.
"""
from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np
from tqdm import tqdm

from drone_ml_main.segmentation.dataset_files import SPLITS, PathLike, SplitWriter
from drone_ml_main.segmentation.manifest import DEFAULT_APPEARANCES, LEFT_OUT_APPEARANCE, MANIFEST_FORMAT
from uav_common import frames, seeds
from uav_common.scenarios import TARGET_EDGE_M, TargetLimits, scenario_positions
from uav_sim_bridge.cameras import FRONTAL, camera_pose_in_world, intrinsics, target_mask
from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator
from uav_sim_bridge.world import WorldConfig
from uav_sim_bridge.world.appearance import APPEARANCES


DEFAULT_COUNTS: Dict[str, int] = {"train": 300, "val": 60, "test": 60}
DEFAULT_FRAMES_PER_SCENE: int = 6
#: Scene seed of frame k of a split: SPLIT_SEED_BASE[split] + seed * SCENES_PER_SEED + k (disjoint splits).
SPLIT_SEED_BASE: Dict[str, int] = dict(seeds.SEGMENTATION_SPLIT_BASE)
SCENES_PER_SEED: int = 100_000
#: The presets of the shipped weights: all but LEFT_OUT_APPEARANCE (segmentation.manifest).
TRAINING_APPEARANCES: Tuple[str, ...] = tuple(a for a in APPEARANCES if a != LEFT_OUT_APPEARANCE)
MAX_SEED: int = 999

#: Share of the frames of each kind (sums to 1).
KIND_SHARES: Dict[str, float] = {"scene": 0.22, "cluster": 0.22, "edge": 0.12, "far": 0.10, "overlap": 0.12,
                                 "tree": 0.12, "empty": 0.10}
SCATTERED_SHARE: float = 0.7

ALTITUDE_RANGE_M: Tuple[float, float] = (1.5, 6.0)  # above the terrain under the UAV
MAX_TILT_DEG: float = 8.0  # roll and pitch, uniform in +-this
UAV_TREE_CLEARANCE_M: float = 3.5  # horizontal, trunk axis to UAV: keeps the camera out of every crown
UAV_TARGET_CLEARANCE_M: float = 1.6  # horizontal, UAV to cube centre
TARGET_SPACING_M: float = 1.6  # cube centres (1 m cubes, any yaw: a 1.42 m diagonal)
MAX_ATTEMPTS: int = 40  # poses tried for a frame before its last try is kept as it is
OBJECT_MIN_PIXELS: int = 20  # a connected mask component this large counts as an object (segmentation.object_recall)

# Where unused targets are parked, relative to the UAV: distance back (m), sideways (m), turn off the tail (rad).
_PARK_BACK_M = (9.0, 12.0, 15.0, 18.0, 6.0)
_PARK_SIDE_M = (0.0, 2.5, -2.5, 5.0, -5.0, 7.5, -7.5)
_PARK_TURN_RAD = (0.0, 0.9, -0.9, 1.6, -1.6)

_STREAM_KINDS = 1
_STREAM_FRAME = 2
_STREAM_SCENE = 3
_HEIGHT, _WIDTH = FRONTAL.height, FRONTAL.width

XY = Tuple[float, float]


def scene_seed(split: str, seed: int, scene_index: int) -> int:
    """Simulator seed of scene ``scene_index`` of ``split`` for data-set seed ``seed`` (see the module doc)."""
    if split not in SPLIT_SEED_BASE:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"seed must be in 0..{MAX_SEED}, got {seed}")
    if not 0 <= scene_index < SCENES_PER_SEED:
        raise ValueError(f"scene index must be in 0..{SCENES_PER_SEED - 1}, got {scene_index}")
    return SPLIT_SEED_BASE[split] + seed * SCENES_PER_SEED + scene_index


def kind_schedule(count: int, rng: np.random.Generator) -> List[str]:
    """``count`` frame kinds in KIND_SHARES proportions (largest remainder), shuffled by ``rng``."""
    names = list(KIND_SHARES)
    exact = np.array([KIND_SHARES[k] * count for k in names])
    counts = np.floor(exact).astype(int)
    for j in np.argsort(-(exact - counts), kind="stable")[:count - int(counts.sum())]:
        counts[j] += 1
    kinds = [k for k, c in zip(names, counts) for _ in range(c)]
    return [kinds[j] for j in rng.permutation(len(kinds))]


# --- camera geometry -------------------------------------------------------------------------------------------

class _FrontalView:
    """Frontal camera projection at one UAV pose (map ENU), consistent with the renderer (cameras.intrinsics)."""

    def __init__(self, position: Sequence[float], orientation: Sequence[float]) -> None:
        self.origin, self.q = camera_pose_in_world(FRONTAL, position, orientation)
        self.fx, self.fy, self.cx, self.cy = intrinsics(FRONTAL)

    def ray(self, u: float, v: float) -> np.ndarray:
        """Unit direction in map of the ray through pixel (u, v) (column, row; may lie off the image)."""
        d = np.array(frames.rotate(self.q, ((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0)))
        return d / np.linalg.norm(d)

    def pixel(self, point: Sequence[float]) -> Optional[Tuple[float, float]]:
        """(u, v) of a map point, None when it is behind the camera."""
        rel = (point[0] - self.origin[0], point[1] - self.origin[1], point[2] - self.origin[2])
        x, y, z = frames.rotate_inverse(self.q, rel)
        if z <= FRONTAL.near_m:
            return None
        return self.cx + self.fx * x / z, self.cy + self.fy * y / z

    def sees_cube(self, centre: Sequence[float], margin_px: float = 2.0) -> bool:
        """Whether any corner of a cube at ``centre`` projects into the image grown by ``margin_px``."""
        h = 0.5 * TARGET_EDGE_M * math.sqrt(2.0)  # any yaw: the corners stay within this radius
        for dx, dy, dz in ((a, b, c) for a in (-h, h) for b in (-h, h) for c in (-0.5, 0.5)):
            uv = self.pixel((centre[0] + dx, centre[1] + dy, centre[2] + dz))
            if uv is not None and -margin_px <= uv[0] <= _WIDTH - 1 + margin_px \
                    and -margin_px <= uv[1] <= _HEIGHT - 1 + margin_px:
                return True
        return False


def _ray_hits_cube_height(sim: Simulator, origin: Sequence[float], direction: np.ndarray,
                          max_range_m: float = 35.0) -> Optional[Tuple[float, float]]:
    """(x, y) where the ray first comes down to cube-centre height above the terrain, None within max_range_m."""
    if direction[2] >= -1e-3:
        return None
    t = np.arange(0.2, max_range_m, 0.05)
    pts = np.asarray(origin)[None, :] + t[:, None] * direction[None, :]
    below = pts[:, 2] <= sim.world.terrain_heights(pts[:, 0], pts[:, 1]) + 0.5 * TARGET_EDGE_M
    if not below.any():
        return None
    k = int(np.argmax(below))
    return float(pts[k, 0]), float(pts[k, 1])


# --- one frame -------------------------------------------------------------------------------------------------

@dataclass
class FramePlan:
    """What a frame shows: UAV pose and the (x, y, yaw) of every target (index order), plus its kind."""

    kind: str
    position: Tuple[float, float, float]
    rpy: Tuple[float, float, float]
    altitude_m: float
    targets: List[Tuple[float, float, float]]


class _FramePlanner:
    """Draws UAV poses and target layouts of the frame kinds for one scene (see the module doc)."""

    def __init__(self, sim: Simulator, layout: Sequence[XY]) -> None:
        self.sim = sim
        self.world = sim.world
        self.layout = [tuple(xy) for xy in layout]
        self.n_targets = len(self.world.target_body_ids)
        x0, x1, y0, y1 = self.world.terrain_bounds
        self.bounds = (x0 + 1.5, x1 - 1.5, y0 + 1.5, y1 - 1.5)  # where a cube may go
        bx0, bx1, by0, by1 = TargetLimits().target_box
        self.flight_box = (bx0 - 3.0, bx1 + 3.0, by0 - 3.0, by1 + 3.0)  # "around and between the targets"
        # Trees with room around them for a target and the UAV (a few lie near the terrain's edge).
        cx0, cx1, cy0, cy1 = self.bounds
        self.trees = [(float(x), float(y)) for x, y, _z in self.world.tree_positions
                      if cx0 + 4 <= x <= cx1 - 4 and cy0 + 4 <= y <= cy1 - 4]

    # geometry checks
    def _on_terrain(self, xy: XY) -> bool:
        return self.bounds[0] <= xy[0] <= self.bounds[1] and self.bounds[2] <= xy[1] <= self.bounds[3]

    def _uav_ok(self, xy: XY) -> bool:
        return self._on_terrain(xy) and all(math.hypot(xy[0] - tx, xy[1] - ty) >= UAV_TREE_CLEARANCE_M
                                            for tx, ty, _ in self.world.tree_positions)

    def _cube_ok(self, xy: XY, uav_xy: XY, placed: Sequence[Tuple[float, float, float]],
                 spacing: float = TARGET_SPACING_M) -> bool:
        return (self._on_terrain(xy) and math.hypot(xy[0] - uav_xy[0], xy[1] - uav_xy[1]) >= UAV_TARGET_CLEARANCE_M
                and all(math.hypot(xy[0] - p[0], xy[1] - p[1]) >= spacing for p in placed)
                and all(math.hypot(xy[0] - tx, xy[1] - ty) >= 0.6 for tx, ty, _ in self.world.tree_positions))

    def _pose(self, rng: np.random.Generator, xy: XY, yaw: float) -> Tuple[Tuple[float, float, float],
                                                                          Tuple[float, float, float], float]:
        altitude = float(rng.uniform(*ALTITUDE_RANGE_M))
        tilt = math.radians(MAX_TILT_DEG)
        rpy = (float(rng.uniform(-tilt, tilt)), float(rng.uniform(-tilt, tilt)), frames.wrap_pi(yaw))
        z = self.sim.terrain_height(xy[0], xy[1]) + altitude
        return (float(xy[0]), float(xy[1]), float(z)), rpy, altitude

    @staticmethod
    def _view(position: Sequence[float], rpy: Sequence[float]) -> _FrontalView:
        return _FrontalView(position, frames.quat_from_euler(*rpy))

    def _cube_centre(self, xy: XY) -> Tuple[float, float, float]:
        return xy[0], xy[1], self.sim.terrain_height(xy[0], xy[1]) + 0.5 * TARGET_EDGE_M

    def _at_pixel(self, view: _FrontalView, u: float, v: float, uav_xy: XY,
                  placed: Sequence[Tuple[float, float, float]], range_m: Tuple[float, float]) -> Optional[XY]:
        hit = _ray_hits_cube_height(self.sim, view.origin, view.ray(u, v))
        if hit is None:
            return None
        distance = math.hypot(hit[0] - uav_xy[0], hit[1] - uav_xy[1])
        if not range_m[0] <= distance <= range_m[1] or not self._cube_ok(hit, uav_xy, placed):
            return None
        return hit

    def _add_random_in_view(self, rng: np.random.Generator, view: _FrontalView, uav_xy: XY, count: int,
                            placed: List[Tuple[float, float, float]], range_m: Tuple[float, float] = (1.8, 16.0),
                            tries: int = 40) -> None:
        for _ in range(tries):
            if count <= 0:
                return
            u, v = float(rng.uniform(4, _WIDTH - 5)), float(rng.uniform(0, _HEIGHT - 6))
            xy = self._at_pixel(view, u, v, uav_xy, placed, range_m)
            if xy is not None:
                placed.append((xy[0], xy[1], float(rng.uniform(0.0, 0.5 * math.pi))))
                count -= 1

    def _park(self, view: _FrontalView, uav_xy: XY, yaw: float, placed: List[Tuple[float, float, float]]) -> bool:
        """Put the unused targets out of view, behind the UAV first; False when one finds no hidden spot."""
        for _ in range(self.n_targets - len(placed)):
            candidates = (self._behind(uav_xy, yaw, back, side, turn) for back in _PARK_BACK_M
                          for side in _PARK_SIDE_M for turn in _PARK_TURN_RAD)
            spot = next((xy for xy in candidates if self._cube_ok(xy, uav_xy, placed)
                         and not view.sees_cube(self._cube_centre(xy), 6.0)), None)
            if spot is None:  # the UAV is in a corner of the terrain: the caller draws another pose
                return False
            placed.append((spot[0], spot[1], 0.0))
        return True

    @staticmethod
    def _behind(uav_xy: XY, yaw: float, back: float, side: float, turn: float) -> XY:
        a = yaw + math.pi + turn
        return (uav_xy[0] + back * math.cos(a) - side * math.sin(a),
                uav_xy[1] + back * math.sin(a) + side * math.cos(a))

    # the frame kinds
    def plan(self, kind: str, rng: np.random.Generator) -> Optional[FramePlan]:
        """One attempt at a frame of ``kind``; None when the draw does not fit (the caller draws again)."""
        planner = getattr(self, f"_plan_{kind}", None)
        if planner is None:
            raise ValueError(f"unknown frame kind {kind!r}; expected one of {tuple(KIND_SHARES)}")
        return planner(rng)

    def _random_uav(self, rng: np.random.Generator) -> Tuple[XY, float]:
        x0, x1, y0, y1 = self.flight_box
        return (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))), float(rng.uniform(-math.pi, math.pi))

    def _finish(self, kind: str, uav_xy: XY, yaw: float, placed: List[Tuple[float, float, float]],
                pose: Tuple[Tuple[float, float, float], Tuple[float, float, float], float]) -> Optional[FramePlan]:
        position, rpy, altitude = pose
        if not self._park(self._view(position, rpy), uav_xy, yaw, placed):
            return None
        return FramePlan(kind, position, rpy, altitude, placed)

    def _plan_scene(self, rng: np.random.Generator) -> Optional[FramePlan]:
        # The scenario's own layout, as the UAV meets it on a mission: near one target or between two.
        i = int(rng.integers(self.n_targets))
        anchor = np.array(self.layout[i])
        if rng.random() < 0.35:
            j = int(rng.integers(self.n_targets))
            anchor = 0.5 * (anchor + np.array(self.layout[j]))
        heading = float(rng.uniform(-math.pi, math.pi))
        back = float(rng.uniform(2.5, 12.0))
        uav_xy = (float(anchor[0] - back * math.cos(heading)), float(anchor[1] - back * math.sin(heading)))
        if not self._uav_ok(uav_xy):
            return None
        yaw = heading + float(rng.uniform(-0.45, 0.45))
        placed = [(x, y, 0.0) for x, y in self.layout]
        if any(math.hypot(x - uav_xy[0], y - uav_xy[1]) < UAV_TARGET_CLEARANCE_M for x, y, _ in placed):
            return None
        position, rpy, altitude = self._pose(rng, uav_xy, yaw)
        return FramePlan("scene", position, rpy, altitude, placed)

    def _random_view(self, rng: np.random.Generator) -> Optional[Tuple[Tuple[float, float], float, Any, Any]]:
        """(uav_xy, yaw, pose, view) of a random UAV pose clear of the targets, or None (the draw is rejected)."""
        uav_xy, yaw = self._random_uav(rng)
        if not self._uav_ok(uav_xy):
            return None
        pose = self._pose(rng, uav_xy, yaw)
        return uav_xy, yaw, pose, self._view(pose[0], pose[1])

    def _plan_cluster(self, rng: np.random.Generator) -> Optional[FramePlan]:
        start = self._random_view(rng)
        if start is None:
            return None
        uav_xy, yaw, pose, view = start
        placed: List[Tuple[float, float, float]] = []
        wanted = int(rng.choice([1, 2, 3, 4, 5], p=[0.15, 0.2, 0.25, 0.2, 0.2]))
        self._add_random_in_view(rng, view, uav_xy, wanted, placed)
        if not placed:
            return None
        return self._finish("cluster", uav_xy, yaw, placed, pose)

    def _plan_edge(self, rng: np.random.Generator) -> Optional[FramePlan]:
        start = self._random_view(rng)
        if start is None:
            return None
        uav_xy, yaw, pose, view = start
        side = rng.choice(["left", "right", "bottom"], p=[0.4, 0.4, 0.2])
        jitter = float(rng.uniform(-3.0, 3.0))  # cube centre on the border: about half of it out of frame
        if side == "left":
            u, v = jitter, float(rng.uniform(20, _HEIGHT - 8))
        elif side == "right":
            u, v = _WIDTH - 1 + jitter, float(rng.uniform(20, _HEIGHT - 8))
        else:
            u, v = float(rng.uniform(8, _WIDTH - 9)), _HEIGHT - 1 + jitter
        placed: List[Tuple[float, float, float]] = []
        xy = self._at_pixel(view, u, v, uav_xy, placed, (UAV_TARGET_CLEARANCE_M, 14.0))
        if xy is None:
            return None
        placed.append((xy[0], xy[1], float(rng.uniform(0.0, 0.5 * math.pi))))
        self._add_random_in_view(rng, view, uav_xy, int(rng.integers(0, 3)), placed)
        return self._finish("edge", uav_xy, yaw, placed, pose)

    def _plan_far(self, rng: np.random.Generator) -> Optional[FramePlan]:
        start = self._random_view(rng)
        if start is None:
            return None
        uav_xy, yaw, pose, view = start
        placed: List[Tuple[float, float, float]] = []
        for _ in range(30):
            if len(placed) >= 3 or (placed and rng.random() < 0.4):
                break
            distance = float(rng.uniform(12.0, 26.0))
            bearing = yaw + math.radians(float(rng.uniform(-38.0, 38.0)))
            xy = (uav_xy[0] + distance * math.cos(bearing), uav_xy[1] + distance * math.sin(bearing))
            if not self._cube_ok(xy, uav_xy, placed):
                continue
            uv = view.pixel(self._cube_centre(xy))
            if uv is None or not (2 <= uv[0] <= _WIDTH - 3 and 2 <= uv[1] <= _HEIGHT - 3):
                continue
            placed.append((xy[0], xy[1], float(rng.uniform(0.0, 0.5 * math.pi))))
        if not placed:
            return None
        return self._finish("far", uav_xy, yaw, placed, pose)

    def _plan_overlap(self, rng: np.random.Generator) -> Optional[FramePlan]:
        # Thesis figure 3.7a: two cubes close together, the far one partly hidden behind the near one.
        start = self._random_view(rng)
        if start is None:
            return None
        uav_xy, yaw, pose, view = start
        placed: List[Tuple[float, float, float]] = []
        near = None
        for _ in range(20):
            near = self._at_pixel(view, float(rng.uniform(20, _WIDTH - 21)), float(rng.uniform(0, _HEIGHT - 20)),
                                  uav_xy, placed, (2.5, 9.0))
            if near is not None:
                break
        if near is None:
            return None
        placed.append((near[0], near[1], float(rng.uniform(0.0, 0.5 * math.pi))))
        bearing = math.atan2(near[1] - view.origin[1], near[0] - view.origin[0])
        behind = float(rng.uniform(1.5, 2.6))
        lateral = float(rng.uniform(-0.6, 0.6))
        far = (near[0] + behind * math.cos(bearing) - lateral * math.sin(bearing),
               near[1] + behind * math.sin(bearing) + lateral * math.cos(bearing))
        if not self._cube_ok(far, uav_xy, placed, spacing=1.45):
            return None
        placed.append((far[0], far[1], float(rng.uniform(0.0, 0.5 * math.pi))))
        self._add_random_in_view(rng, view, uav_xy, int(rng.choice([0, 0, 1, 2])), placed)
        return self._finish("overlap", uav_xy, yaw, placed, pose)

    def _plan_tree(self, rng: np.random.Generator) -> Optional[FramePlan]:
        if not self.trees:
            return self._plan_cluster(rng)
        tx, ty = self.trees[int(rng.integers(len(self.trees)))]
        around = float(rng.uniform(-math.pi, math.pi))
        reach = float(rng.uniform(1.6, 4.0))  # under the crown's edge or just beside it: occlusion and shadow
        target = (tx + reach * math.cos(around), ty + reach * math.sin(around))
        approach = float(rng.uniform(-math.pi, math.pi))
        back = float(rng.uniform(4.0, 11.0))
        uav_xy = (target[0] - back * math.cos(approach), target[1] - back * math.sin(approach))
        if not self._uav_ok(uav_xy):
            return None
        yaw = math.atan2(target[1] - uav_xy[1], target[0] - uav_xy[0]) + float(rng.uniform(-0.35, 0.35))
        placed: List[Tuple[float, float, float]] = []
        if not self._cube_ok(target, uav_xy, placed):
            return None
        placed.append((target[0], target[1], float(rng.uniform(0.0, 0.5 * math.pi))))
        pose = self._pose(rng, uav_xy, yaw)
        self._add_random_in_view(rng, self._view(pose[0], pose[1]), uav_xy, int(rng.choice([0, 1, 2])), placed)
        return self._finish("tree", uav_xy, yaw, placed, pose)

    def _plan_empty(self, rng: np.random.Generator) -> Optional[FramePlan]:
        if self.trees and rng.random() < 0.5:  # looking at a tree and its shadow, with no target about
            tx, ty = self.trees[int(rng.integers(len(self.trees)))]
            approach = float(rng.uniform(-math.pi, math.pi))
            back = float(rng.uniform(5.0, 12.0))
            uav_xy = (tx - back * math.cos(approach), ty - back * math.sin(approach))
            yaw = approach + float(rng.uniform(-0.4, 0.4))
        else:
            uav_xy, yaw = self._random_uav(rng)
        if not self._uav_ok(uav_xy):
            return None
        pose = self._pose(rng, uav_xy, yaw)
        return self._finish("empty", uav_xy, yaw, [], pose)


@dataclass
class RenderedFrame:
    """A rendered frame and what the manifest says about it."""

    bgr: np.ndarray
    mask: np.ndarray
    record: Dict[str, object]


def _visible_pixels(segmentation: np.ndarray, body_ids: Sequence[int]) -> List[int]:
    return [int(np.count_nonzero(segmentation == body)) for body in body_ids]


def _objects(mask: np.ndarray) -> int:
    n, _labels, stats, _centroids = cv2.connectedComponentsWithStats((mask > 0).astype(np.uint8), connectivity=8)
    return int(np.count_nonzero(stats[1:, cv2.CC_STAT_AREA] >= OBJECT_MIN_PIXELS))


def _acceptable(kind: str, pixels: Sequence[int]) -> bool:
    total = sum(pixels)
    if kind == "empty":
        return total == 0
    if kind == "overlap":
        return pixels[0] > 0 and pixels[1] > 0  # both cubes of the pair show
    return max(pixels) >= OBJECT_MIN_PIXELS


def render_frame(sim: Simulator, planner: _FramePlanner, kind: str, rng: np.random.Generator) -> RenderedFrame:
    """Draw poses for a frame of ``kind`` until one fits (MAX_ATTEMPTS at most), move the models, render."""
    world = sim.world
    last: Optional[Tuple[FramePlan, np.ndarray, np.ndarray, List[int]]] = None
    attempts = 0
    for attempts in range(1, MAX_ATTEMPTS + 1):
        plan = planner.plan(kind, rng)
        if plan is None:
            continue
        for i, (x, y, yaw) in enumerate(plan.targets):
            world.move_target(i, x, y, yaw)
        sim.set_model("iris", ModelPose(plan.position, frames.quat_from_euler(*plan.rpy)))
        camera = sim.render_camera(FRONTAL)
        pixels = _visible_pixels(camera.segmentation, world.target_body_ids)
        last = (plan, camera.bgr, target_mask(camera.segmentation, world.target_body_ids), pixels)
        if _acceptable(kind, pixels):
            break
    if last is None:
        raise RuntimeError(f"no {kind} frame could be planned in {MAX_ATTEMPTS} attempts (scene seed "
                           f"{sim.config.seed})")
    plan, bgr, mask, pixels = last
    record: Dict[str, object] = {
        "kind": plan.kind,
        "accepted": _acceptable(kind, pixels),
        "attempts": attempts,
        # Full precision (JSON keeps a float exactly): the pose and layout re-render this very frame.
        "pose": {"position": list(plan.position), "rpy_rad": list(plan.rpy),
                 "rpy_deg": [round(math.degrees(a), 3) for a in plan.rpy], "altitude_m": plan.altitude_m},
        "targets_xy_yaw": [list(t) for t in plan.targets],
        "target_pixels": int(np.count_nonzero(mask)),
        "pixels_per_target": pixels,
        "visible_targets": int(sum(1 for n in pixels if n > 0)),
        "objects": _objects(mask),
    }
    return RenderedFrame(bgr=bgr, mask=mask, record=record)


# --- one split -------------------------------------------------------------------------------------------------

def _split_id(split: str) -> int:
    return SPLITS.index(split)


def generate_split(split_dir: PathLike, split: str, count: int, seed: int = 0,
                   frames_per_scene: int = DEFAULT_FRAMES_PER_SCENE, cache_dir: Optional[PathLike] = None,
                   progress: Optional[tqdm] = None, appearances: Sequence[str] = DEFAULT_APPEARANCES
                   ) -> Dict[str, object]:
    """Render ``count`` frames of ``split`` into ``split_dir``/images and /masks (dataset_files.SplitWriter);
    returns the split's manifest.

    :param cache_dir: the simulator's texture cache (default: a private temporary folder, removed afterwards).
    :param appearances: presets the scenes cycle through (scene k: ``appearances[k % len]``).
    :param progress: a tqdm bar advanced once per frame.
    """
    if count < 0 or frames_per_scene < 1:
        raise ValueError(f"need count >= 0 and frames_per_scene >= 1, got {count}, {frames_per_scene}")
    writer = SplitWriter(split_dir)
    kinds = kind_schedule(count, np.random.default_rng([seed, _split_id(split), _STREAM_KINDS]))
    with tempfile.TemporaryDirectory(prefix="seg_dataset_cache_") as private_cache:
        cache = str(cache_dir) if cache_dir is not None else private_cache
        for k in range(math.ceil(count / frames_per_scene)):
            s_seed = scene_seed(split, seed, k)
            scene_rng = np.random.default_rng([seed, _split_id(split), _STREAM_SCENE, k])
            scenario = "scattered" if scene_rng.random() < SCATTERED_SHARE else "vineyard_row"
            look = appearances[k % len(appearances)]
            sim = Simulator(SimConfig(seed=s_seed, scenario=scenario, world=WorldConfig(
                seed=s_seed, scenario=scenario, cache_dir=cache, appearance=look)))
            try:
                layout = scenario_positions(scenario, s_seed)
                planner = _FramePlanner(sim, layout)
                writer.add_scene({"scene_seed": s_seed, "scenario": scenario, "appearance": look,
                                  "trees": len(sim.world.tree_positions)})
                for n in range(k * frames_per_scene, min(count, (k + 1) * frames_per_scene)):
                    rng = np.random.default_rng([seed, _split_id(split), _STREAM_FRAME, n])
                    frame = render_frame(sim, planner, kinds[n], rng)
                    writer.add_frame(n, frame.bgr, frame.mask, {"scene_seed": s_seed, "scenario": scenario,
                                                                "appearance": look, **frame.record})
                    if progress is not None:
                        progress.update(1)
            finally:
                sim.close()
    return writer.manifest(count)


def dataset_header(seed: int, frames_per_scene: int, appearances: Sequence[str]) -> Dict[str, object]:
    """The manifest of a data set before its splits: how it was planned and with which camera and mask."""
    return {
        "format": MANIFEST_FORMAT, "seed": seed, "frames_per_scene": frames_per_scene,
        "appearances": list(appearances),
        "camera": {"name": FRONTAL.name, "width": FRONTAL.width, "height": FRONTAL.height,
                   "hfov_deg": FRONTAL.hfov_deg, "pitch_down_deg": FRONTAL.mount_pitch_down_deg},
        "mask": "255 = target cube (renderer segmentation buffer), 0 = anything else",
        "kind_shares": KIND_SHARES, "altitude_range_m": list(ALTITUDE_RANGE_M), "max_tilt_deg": MAX_TILT_DEG,
        "splits": {},
    }
