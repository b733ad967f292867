"""The scene: builds terrain, trees, targets and their shadows into a pybullet client and moves the targets."""
from __future__ import annotations

import dataclasses
import logging
import math
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import pybullet as p

from uav_common.frames import IDENTITY_QUAT, Vec3, quat_from_euler
from uav_common.scenarios import TARGET_EDGE_M, XY, scenario_positions
from uav_sim_bridge import fast_render
from uav_sim_bridge import cameras as cameras_module
from uav_sim_bridge.cameras import CameraFrame, CameraSpec, render

from .config import RENDERERS, STREAM_CAMERA, WorldConfig
from .meshes import flat_mesh
from .shadows import TargetShadows
from .terrain import make_terrain_grid
from .textures import TextureMapper, terrain_textures
from .trees import TreeSpec, place_trees


TARGET_COLOR_RGBA = (0.85, 0.04, 0.04, 1.0)
TARGET_MODEL_PREFIX = "target_"  # the targets' Gazebo model names: target_0, target_1, ...


class World:
    """Terrain, trees and the five targets, built into an existing pybullet client.

    Body ids (pybullet unique ids, also the values of camera segmentation images): ``terrain_body_id``,
    ``tree_body_ids`` (with ``tree_positions`` and ``tree_kinds`` in the same order), ``target_body_ids`` (index i
    is ``target_i``), ``shadow_body_ids`` (visual-only shadow polygons of the targets, -1 without shadows; a
    target's shadow body is re-created, with a new id, only when its yaw crosses a 15 deg step). Move targets only
    through :meth:`move_target` and friends, which keep them resting on the terrain and their shadows under them.
    Camera frames (:meth:`render`) are drawn by ``config.renderer`` (:meth:`use_renderer`): the compiled copy of
    TinyRenderer by default, fed by :attr:`scene`, through which every visual of the world is made.
    """

    def __init__(self, client: int, config: Optional[WorldConfig] = None,
                 target_xy: Optional[Sequence[XY]] = None) -> None:
        """Build the scene. target_xy: initial target positions (m); default: ``config.scenario`` from the seed."""
        self.client = client
        self.config = config if config is not None else WorldConfig()
        cfg = self.config
        # Every visual is made through the scene recorder, so that the compiled renderer draws what pybullet would.
        self.scene = fast_render.SceneRecorder(client)
        fast_render.register_scene(self.scene)  # the Iris (create_iris) joins it
        self._pb = self.scene.pybullet
        self.light_direction: Vec3 = tuple(cfg.light_direction)  # type: ignore[assignment]
        self._light = np.asarray(self.light_direction, dtype=np.float64)
        self.grid = make_terrain_grid(cfg)
        self._trees = place_trees(cfg, self.grid)
        lit_path, base_path = terrain_textures(cfg, self.grid, self._trees)
        self.terrain_texture_path = lit_path  # PNG on the terrain (with the baked tree shadows)
        self.ground_texture_path = base_path  # the same ground without shadows
        self._mapper = TextureMapper(self.grid, cfg.texture_size_px)

        # Draw order = creation order: occluders first (see module notes).
        self.tree_body_ids: List[int] = [self._create_tree(t) for t in self._trees]
        self.tree_positions: List[Vec3] = [(t.x, t.y, t.z) for t in self._trees]  # trunk base on the ground
        self.tree_kinds: List[str] = [t.shape.kind for t in self._trees]  # 'oak' or 'pine'
        positions = list(target_xy) if target_xy is not None else scenario_positions(cfg.scenario, cfg.seed,
                                                                                     cfg.limits)
        self.target_names: List[str] = [f"{TARGET_MODEL_PREFIX}{i}" for i in range(len(positions))]
        self.target_body_ids: List[int] = [self._create_target() for _ in positions]
        self.terrain_body_id = self._create_terrain()
        self._terrain_texture = self._pb.loadTexture(lit_path, physicsClientId=client)
        self._pb.changeVisualShape(self.terrain_body_id, -1, textureUniqueId=self._terrain_texture,
                                   physicsClientId=client)
        self._shadows = (TargetShadows(client, self.grid, self._mapper, self._light, base_path, cfg.cache_dir,
                                       len(positions), self._pb) if cfg.shadows else None)
        self._target_poses: List[Tuple[float, float, float, float]] = [(0.0, 0.0, 0.0, 0.0)] * len(positions)
        self._frames_rendered = 0
        self._pybullet_frames = 0  # frames drawn by pybullet: its normals drift from frame to frame (see use_renderer)
        self._fast: Optional[fast_render.FastRenderer] = None
        self._log_warn: Callable[[str], None] = logging.getLogger(__name__).warning
        self.renderer_used = "pybullet"
        self.move_targets(positions)
        self.use_renderer(cfg.renderer)

    # --- cameras -------------------------------------------------------------------------------------------

    @property
    def frames_rendered(self) -> int:
        """Frames drawn with camera effects so far: the number of the last one."""
        return self._frames_rendered

    def render(self, spec: CameraSpec, position: Sequence[float], orientation: Sequence[float],
               number: Optional[int] = None) -> CameraFrame:
        """One camera frame of this world for the UAV base_link pose (map), under its appearance: the light, then
        the camera's effects with noise drawn from (seed, frame number), so a lockstep run renders the same.

        :param number: the frame number of the noise: None for the next frame; a frame drawn before, to draw that
            frame again with the same noise (a lockstep pipeline that renders a frame anew after a model moved)
        """
        look = self.config.look
        frame = render(self.client, spec, position, orientation, light_direction=self.light_direction,
                       ambient=look.ambient, diffuse=look.diffuse, light_color=look.light_rgb,
                       renderer=self._renderer_now())
        if not look.has_camera_effects:
            return frame
        if number is None:
            self._frames_rendered += 1
            number = self._frames_rendered
        rng = np.random.default_rng([self.config.seed, STREAM_CAMERA, number])
        return dataclasses.replace(frame, bgr=look.apply_camera(frame.bgr, rng))

    def use_renderer(self, name: str, log_warn: Optional[Callable[[str], None]] = None) -> str:
        """Draw the camera frames with ``name`` (one of RENDERERS) from now on; returns what is used, also in
        :attr:`renderer_used`: "fast", "pybullet", or "pybullet (fast unavailable: <why>)".

        "fast" (uav_sim_bridge.fast_render) draws the pictures pybullet's TinyRenderer would, bit for bit, for
        everything the world holds; it is not used when its library does not load, when the scene holds something
        it cannot draw, or once pybullet drew frames of this world (TinyRenderer normalises the mesh normals in
        place at every frame: the two would no longer start from the same normals). If a body appears later that
        was not made through the world's scene recorder, frames go back to pybullet, said once through log_warn.
        A render worker started later from this world's config renders the same way (the name is kept in it).

        :param log_warn: where a later fallback is reported (default: this module's logger)
        """
        if name not in RENDERERS:
            raise ValueError(f"renderer must be one of {', '.join(RENDERERS)}, got {name!r}")
        if log_warn is not None:
            self._log_warn = log_warn
        if name == "fast" and self._fast is not None:
            return self.renderer_used  # in use: a new one would start its per-vertex caches again
        self.config.renderer = name
        self._fast = None
        self.renderer_used = "pybullet"
        if name == "fast":
            why = self._fast_problem()
            if why is None:
                try:
                    self._fast = fast_render.FastRenderer(self.scene)
                    self.renderer_used = "fast"
                except OSError as exc:
                    why = str(exc)
            if why is not None:
                self.renderer_used = f"pybullet (fast unavailable: {why})"
        return self.renderer_used

    def _fast_problem(self) -> Optional[str]:
        """Why the fast renderer may not draw this world now, or None."""
        if self._pybullet_frames:
            return f"pybullet drew {self._pybullet_frames} frames of this world already"
        return self.scene.complete()

    def _renderer_now(self) -> Optional[cameras_module.Renderer]:
        """The fast renderer's drawing function, or None for pybullet's (falling back once, logged)."""
        if self._fast is not None:
            why = self.scene.complete()
            if why is None:
                return self._draw_fast
            self._fast = None
            self.renderer_used = f"pybullet (fast unavailable: {why})"
            self._log_warn(f"camera renderer: {self.renderer_used}; frames drawn by pybullet from now on")
        self._pybullet_frames += 1
        return None

    def _draw_fast(self, *args: object) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        assert self._fast is not None
        frame = self._fast.render(*args)  # type: ignore[arg-type]
        return frame.rgba, frame.depth, frame.seg

    @property
    def fast_renderer(self) -> Optional[fast_render.FastRenderer]:
        """The compiled renderer drawing this world's frames, None while pybullet draws them."""
        return self._fast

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
        pb = self._pb
        visual = pb.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(), indices=indices.tolist(),
                                      uvs=uvs.tolist(), normals=g.vertex_normals().reshape(-1, 3).tolist(),
                                      rgbaColor=[1.0, 1.0, 1.0, 1.0], physicsClientId=self.client)
        return pb.createMultiBody(0.0, collision, visual, basePosition=centre.tolist(), physicsClientId=self.client)

    # --- trees ---------------------------------------------------------------------------------------------

    def _create_tree(self, tree: TreeSpec) -> int:
        """One static multibody per tree: trunk as the base, crown as a fixed link (segmentation: one id)."""
        c = self.client
        shape = tree.shape
        tv, ti, tn = flat_mesh(shape.trunk)
        cv_, ci, cn = flat_mesh(shape.crown)
        pb = self._pb
        trunk_visual = pb.createVisualShape(p.GEOM_MESH, vertices=tv, indices=ti, normals=tn,
                                            rgbaColor=list(shape.trunk_rgba), physicsClientId=c)
        crown_visual = pb.createVisualShape(p.GEOM_MESH, vertices=cv_, indices=ci, normals=cn,
                                            rgbaColor=list(shape.crown_rgba), physicsClientId=c)
        trunk_collision = p.createCollisionShape(p.GEOM_CYLINDER, radius=shape.trunk_radius_m,
                                                 height=shape.trunk_top_m + 0.3,
                                                 collisionFramePosition=[0.0, 0.0, 0.5 * (shape.trunk_top_m - 0.3)],
                                                 physicsClientId=c)
        # a mesh collision shape from bare vertices is their convex hull: good enough for a crown
        crown_collision = p.createCollisionShape(p.GEOM_MESH, vertices=shape.crown.reshape(-1, 3).tolist(),
                                                 physicsClientId=c)
        return pb.createMultiBody(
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
        visual = self._pb.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=list(TARGET_COLOR_RGBA),
                                            physicsClientId=self.client)
        return self._pb.createMultiBody(0.0, collision, visual, basePosition=[0.0, 0.0, -100.0],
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
        self._pb.resetBasePositionAndOrientation(self.target_body_ids[i], [x, y, z],
                                                 quat_from_euler(0.0, 0.0, yaw), physicsClientId=self.client)
        self._target_poses[i] = (x, y, z, yaw)
        if self._shadows is not None:
            self._shadows.place(i, x, y, yaw)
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

    @property
    def shadow_body_ids(self) -> List[int]:
        """Body ids of the targets' shadow polygons (index order); -1 each without shadows."""
        return list(self._shadows.body_ids) if self._shadows is not None else [-1] * len(self.target_body_ids)

    def models(self) -> Dict[str, int]:
        """Model name -> pybullet body id of everything a user may move (the targets)."""
        return dict(zip(self.target_names, self.target_body_ids))
