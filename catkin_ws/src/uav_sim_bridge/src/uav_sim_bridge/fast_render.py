"""A compiled re-implementation of pybullet's TinyRenderer for the simulator's cameras (docs/fast_renderer.md).

The C library (``src/fast_render/fast_render.c``, plain C ABI, loaded with ctypes; catkin builds it as
libuav_fast_render.so) repeats TinyRenderer's arithmetic operation for operation; this module feeds it the scene.
``World`` draws its camera frames with it by default (``WorldConfig.renderer``, ``World.use_renderer``).

The scene is taken from what the world hands pybullet, not rebuilt: the world makes its visuals through
:attr:`SceneRecorder.pybullet`, a stand-in for the pybullet module that also records, per body, the vertices,
normals, uvs, colour, texture and the pose exactly as given (the Iris joins through :func:`pybullet_for`). Bodies
with a mass are moved by the physics: their pose is read back from pybullet at every frame.

Comparison with TinyRenderer: ``python -m uav_sim_bridge.fast_render --compare --seeds 0,1 --scenarios
scattered,vineyard_row --appearances default,low_sun --cameras frontal,downward --random 10 --move-targets``.
"""
from __future__ import annotations

import argparse
import ctypes
import math
import os
import sys
import time
import weakref
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import pybullet as p

LIB_ENV = "UAV_FAST_RENDER_LIB"
LIB_NAME = "libuav_fast_render.so"  # catkin's target uav_fast_render (CMakeLists.txt)
_HERE = os.path.dirname(os.path.abspath(__file__))
_WS_DIR = os.path.abspath(os.path.join(_HERE, "..", "..", "..", ".."))  # from the sources: catkin_ws


def library_candidates() -> List[str]:
    """Where the library may be, in order: each catkin prefix's lib/ ($CMAKE_PREFIX_PATH, which setup.bash sets
    to the devel or install space), the lib/ three levels above this module (an install space:
    <prefix>/lib/python3/dist-packages/uav_sim_bridge/), the workspace's devel/lib (this module in the sources),
    the by-hand build of docs/fast_renderer.md."""
    prefixes = [d for d in os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep) if d]
    places = [os.path.join(d, "lib", LIB_NAME) for d in prefixes]
    places += [os.path.abspath(os.path.join(_HERE, "..", "..", "..", LIB_NAME)),
               os.path.join(_WS_DIR, "devel", "lib", LIB_NAME),
               os.path.join(_WS_DIR, "build", "fast_render", "libfast_render.so")]
    return list(dict.fromkeys(places))


# The box TinyRenderer tessellates a GEOM_BOX into (bullet3 ShapeData.h): 24 vertices, 4 per face, as
# (position signs, normal, uv), and the 12 triangles over them. Only positions, normals and the winding matter here
# (a box visual has no texture), but the uvs are kept so a textured box would sample the same texels.
_CUBE = np.array([
    (-1, -1, 1, 0, 0, 1, .75, .25), (1, -1, 1, 0, 0, 1, 1, .25), (1, 1, 1, 0, 0, 1, 1, 0), (-1, 1, 1, 0, 0, 1, .75, 0),
    (-1, -1, -1, 0, 0, -1, .5, .25), (1, -1, -1, 0, 0, -1, .25, .25), (1, 1, -1, 0, 0, -1, .25, 0),
    (-1, 1, -1, 0, 0, -1, .5, 0), (-1, -1, -1, -1, 0, 0, .5, 0), (-1, 1, -1, -1, 0, 0, .75, 0),
    (-1, 1, 1, -1, 0, 0, .75, .25), (-1, -1, 1, -1, 0, 0, .5, .25), (1, -1, -1, 1, 0, 0, .25, .5),
    (1, 1, -1, 1, 0, 0, .25, .25), (1, 1, 1, 1, 0, 0, 0, .25), (1, -1, 1, 1, 0, 0, 0, .5),
    (-1, -1, -1, 0, -1, 0, .25, .5), (-1, -1, 1, 0, -1, 0, .25, .25), (1, -1, 1, 0, -1, 0, .5, .25),
    (1, -1, -1, 0, -1, 0, .5, .5), (-1, 1, -1, 0, 1, 0, 0, 0), (-1, 1, 1, 0, 1, 0, 0, .25),
    (1, 1, 1, 0, 1, 0, .25, .25), (1, 1, -1, 0, 1, 0, .25, 0)], dtype=np.float64)
_CUBE_INDICES = (0, 1, 2, 0, 2, 3, 6, 5, 4, 7, 6, 4, 10, 9, 8, 11, 10, 8, 12, 13, 14, 12, 14, 15, 18, 17, 16, 19, 18,
                 16, 20, 21, 22, 20, 22, 23)


class FrObject(ctypes.Structure):
    """fr_object of fast_render.c: one visual (a body link's mesh)."""

    _fields_ = [("verts", ctypes.c_void_p), ("norms", ctypes.c_void_p), ("uvs", ctypes.c_void_p),
                ("indices", ctypes.c_void_p), ("nverts", ctypes.c_int32), ("nindices", ctypes.c_int32),
                ("tex", ctypes.c_void_p), ("tex_w", ctypes.c_int32), ("tex_h", ctypes.c_int32),
                ("seg", ctypes.c_int32), ("tex_tiles_x", ctypes.c_int32), ("vcache", ctypes.c_void_p),
                ("vstamp", ctypes.c_void_p), ("vstable", ctypes.c_void_p), ("bbox", ctypes.c_float * 6),
                ("settled", ctypes.c_void_p)]


def find_library() -> Optional[str]:
    """Path of the built library: $UAV_FAST_RENDER_LIB when set (None if no file is there), else the first of
    :func:`library_candidates` that exists."""
    env = os.environ.get(LIB_ENV)
    if env:
        return env if os.path.isfile(env) else None
    return next((c for c in library_candidates() if os.path.isfile(c)), None)


def load_library(path: Optional[str] = None) -> ctypes.CDLL:
    """Load the library and declare fr_render's signature; OSError naming the places looked at if it is not built."""
    path = path or find_library()
    if path is None or not os.path.isfile(path):
        looked = path or os.environ.get(LIB_ENV) or ", ".join(library_candidates())
        raise OSError(f"fast_render library not built: looked for {looked}")
    lib = ctypes.CDLL(path)
    ptr = ctypes.c_void_p
    lib.fr_render.argtypes = [ctypes.c_int, ctypes.c_int, ptr, ptr, ptr, ptr, ctypes.c_float, ctypes.c_float,
                              ctypes.c_float, ctypes.c_int, ptr, ptr, ptr, ctypes.c_int, ptr, ctypes.c_size_t,
                              ptr, ptr, ptr, ptr, ptr]
    lib.fr_work_bytes.argtypes = [ctypes.c_int, ctypes.c_int]
    lib.fr_work_bytes.restype = ctypes.c_size_t
    lib.fr_render.restype = ctypes.c_int
    return lib


@dataclass
class Mesh:
    """A visual shape as TinyRenderer stores it: float32 vertices / normals / uvs, int32 indices, RGBA colour."""

    verts: np.ndarray
    norms: np.ndarray
    uvs: np.ndarray
    indices: np.ndarray
    rgba: Tuple[float, float, float, float]


@dataclass
class Visual:
    """One link's visual of a body: its mesh (normals copied: TinyRenderer normalises them in place), colour,
    texture (RGB rows already flipped as TinyRenderer stores them, or None) and segmentation value."""

    mesh: Mesh
    norms: np.ndarray
    rgba: np.ndarray
    seg: int
    texture: Optional[np.ndarray] = None
    work: Tuple[np.ndarray, ...] = ()  # the C side's per-vertex cache and settled flag (see fr_object)
    bbox: Tuple[float, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.mesh.verts)
        self.work = (np.zeros(n * 10, np.float32), np.zeros(n, np.int32), np.zeros(n, np.uint8),
                     np.zeros(1, np.int32))
        self.bbox = tuple(float(b) for b in np.concatenate((self.mesh.verts.min(axis=0),
                                                             self.mesh.verts.max(axis=0))))


@dataclass
class Body:
    """A body's visuals (base first) and its pose as last given to pybullet (m, quaternion x y z w)."""

    visuals: List[Visual]
    position: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: Tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    matrix: np.ndarray = field(default_factory=lambda: np.eye(4, dtype=np.float32))  # of position, orientation

    def place(self, position: Sequence[float], orientation: Sequence[float]) -> None:
        """Set the pose as pybullet was given it, and the model matrix TinyRenderer derives from it."""
        self.position = tuple(float(v) for v in position)  # type: ignore[assignment]
        self.orientation = tuple(float(v) for v in orientation)  # type: ignore[assignment]
        self.matrix = model_matrix(self.position, self.orientation)


def _f32(values: Any, width: int) -> np.ndarray:
    """Python floats -> float32 (n, width), as pybullet's double btVector3 -> TinyRenderer's float."""
    return np.ascontiguousarray(np.asarray(values, dtype=np.float64).reshape(-1, width).astype(np.float32))


def mesh_from_visual_args(shape_type: int, kwargs: Dict[str, Any]) -> Mesh:
    """The mesh TinyRenderer builds for createVisualShape(shape_type, **kwargs) (GEOM_MESH from vertices, GEOM_BOX).

    :raises ValueError: another shape type, or a mesh from a file (not used by the world).
    """
    rgba = tuple(float(v) for v in kwargs.get("rgbaColor", (1.0, 1.0, 1.0, 1.0)))
    if shape_type == p.GEOM_BOX:
        half = np.asarray(kwargs.get("halfExtents", (1.0, 1.0, 1.0)), dtype=np.float64)
        extents = 2.0 * half
        verts = (_CUBE[:, :3] * (extents * 0.5)).astype(np.float32)
        return Mesh(verts, _CUBE[:, 3:6].astype(np.float32), _CUBE[:, 6:8].astype(np.float32),
                    np.asarray(_CUBE_INDICES, dtype=np.int32), rgba)  # type: ignore[arg-type]
    if shape_type != p.GEOM_MESH or "vertices" not in kwargs:
        raise ValueError(f"fast_render handles GEOM_BOX and GEOM_MESH from vertices, not shape type {shape_type}")
    v64 = np.asarray(kwargs["vertices"], dtype=np.float64).reshape(-1, 3)
    if kwargs.get("normals") is not None and len(kwargs["normals"]) == len(v64):
        norms = _f32(kwargs["normals"], 3)
    else:  # btVector3::safeNormalize of the vertex, in double
        length = np.sqrt(v64[:, 0] * v64[:, 0] + v64[:, 1] * v64[:, 1] + v64[:, 2] * v64[:, 2])
        norms = np.where(length[:, None] > 0, v64 * (1.0 / np.where(length > 0, length, 1.0))[:, None],
                         np.array([1.0, 0.0, 0.0])).astype(np.float32)
    uvs = _f32(kwargs["uvs"], 2) if kwargs.get("uvs") is not None and len(kwargs["uvs"]) == len(v64) else \
        np.full((len(v64), 2), 0.5, dtype=np.float32)
    indices = np.asarray(kwargs.get("indices", range(len(v64))), dtype=np.int32)
    return Mesh(np.ascontiguousarray(v64.astype(np.float32)), norms, uvs, indices, rgba)  # type: ignore[arg-type]


def load_texture_rgb(path: str) -> np.ndarray:
    """A texture as TinyRenderer holds it: RGB (stb_image, 3 channels), rows flipped (texel row 0 = image bottom)."""
    bgr = cv2.imread(path, cv2.IMREAD_COLOR)
    if bgr is None:
        raise OSError(f"cannot read texture {path}")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)[::-1])


_TILED: Dict[int, Tuple[np.ndarray, np.ndarray]] = {}  # id(texture) -> (texture, its tiled copy)


def tile_texture(rgb: np.ndarray) -> np.ndarray:
    """The layout fast_render.c reads (see fr_object.tex): (tiles_y, tiles_x, 4, 4, 4) uint8 RGBX, edge-padded;
    one copy per texture array, kept while the array lives."""
    cached = _TILED.get(id(rgb))
    if cached is not None and cached[0] is rgb:
        return cached[1]
    h, w, _ = rgb.shape
    th, tw = -(-h // 4), -(-w // 4)
    padded = np.zeros((th * 4, tw * 4, 4), np.uint8)
    padded[:h, :w, :3] = rgb
    tiled = np.ascontiguousarray(padded.reshape(th, 4, tw, 4, 4).transpose(0, 2, 1, 3, 4))
    _TILED[id(rgb)] = (rgb, tiled)
    return tiled


class SceneRecorder:
    """The scene of one pybullet client, as it is built and moved: what pybullet was told about visuals and poses.

    Nothing is patched: the world makes its visuals through :attr:`pybullet`, a stand-in for the pybullet module
    that forwards every call and records the ones that make, change or move visuals (``RECORDED``), so geometry,
    colours, textures and poses are exactly what pybullet got. Bodies made with a mass (the Iris) are moved by the
    physics: :class:`FastRenderer` reads their pose back from pybullet at every frame. A body made by another way
    than :attr:`pybullet` is not in the scene; :meth:`complete` then says so.

    Recording never fails the caller: what the renderer cannot draw (another shape type, a link offset) is noted in
    :attr:`refused` and the calls go on to pybullet unchanged.

    :param client: the physics client recorded (calls naming another client pass through untouched)
    """

    RECORDED = ("createVisualShape", "createMultiBody", "changeVisualShape", "loadTexture",
                "resetBasePositionAndOrientation", "removeBody")

    def __init__(self, client: int) -> None:
        self.client = client
        self.meshes: Dict[int, Mesh] = {}
        self.textures: Dict[int, str] = {}
        self.bodies: Dict[int, Body] = {}
        self.dynamic: List[int] = []  # bodies with a mass: posed by the physics
        # TinyRenderer's draw order: its hash map of render instances keeps insertion order, and a removal moves
        # the last entry into the hole (btHashMap::remove)
        self.order: List[Tuple[int, int]] = []
        self.version = 0  # bumped when bodies, their order or textures change
        self.colour_version = 0  # ... when a colour changes
        self.pose_version = 0  # ... when a body moves
        self.moved: set = set()  # bodies moved since a renderer last looked (it empties the set)
        self.refused: Optional[str] = None  # the first thing recorded that the renderer cannot draw
        self._texture_cache: Dict[str, np.ndarray] = {}
        self.pybullet = _RecordingPybullet(self)

    def record(self, name: str, result: Any, *args: Any, **kwargs: Any) -> None:
        """Note one pybullet call ``name`` (one of RECORDED) and what it returned."""
        if kwargs.get("physicsClientId", 0) != self.client:
            return
        try:
            getattr(self, "_on_" + name)(result, *args, **kwargs)
        except (ValueError, KeyError, IndexError, OSError) as exc:
            if self.refused is None:
                self.refused = f"{name}: {exc}"

    def complete(self) -> Optional[str]:
        """None when every body of the client is recorded and drawable, else why the scene is not."""
        if self.refused is not None:
            return self.refused
        count = p.getNumBodies(physicsClientId=self.client)
        if count != len(self.bodies):
            return f"the client holds {count} bodies, {len(self.bodies)} of them made through the scene recorder"
        return None


    def _on_createVisualShape(self, result: int, shape_type: int, **kwargs: Any) -> None:
        if result >= 0:
            self.meshes[result] = mesh_from_visual_args(shape_type, kwargs)

    def _on_loadTexture(self, result: int, path: str, **kwargs: Any) -> None:
        self.textures[result] = path

    def _visual(self, shape: int, body: int) -> Visual:
        mesh = self.meshes[shape]
        return Visual(mesh, mesh.norms.copy(), np.asarray(mesh.rgba, dtype=np.float32), body)

    def _on_createMultiBody(self, body: int, *args: Any, **kwargs: Any) -> None:
        names = ("baseMass", "baseCollisionShapeIndex", "baseVisualShapeIndex", "basePosition", "baseOrientation")
        given = dict(zip(names, args))
        given.update(kwargs)
        if body < 0:
            return
        links = list(given.get("linkVisualShapeIndices", []))
        for k, (pos, orn) in enumerate(zip(given.get("linkPositions", [[0.0] * 3] * len(links)),
                                           given.get("linkOrientations", [[0.0, 0.0, 0.0, 1.0]] * len(links)))):
            if links[k] >= 0 and (any(float(v) != 0.0 for v in pos) or tuple(map(float, orn)) != (0.0, 0.0, 0.0, 1.0)):
                raise ValueError(f"body {body}: link {k} has an offset frame, which fast_render does not handle yet")
        shapes = [(-1, int(given.get("baseVisualShapeIndex", -1)))] + [(k, int(s)) for k, s in enumerate(links)]
        visuals = {}
        for link, shape in shapes:
            if shape >= 0:
                visuals[link] = self._visual(shape, body)
                self.order.append((body, link))
        self.bodies[body] = Body(visuals=visuals)  # type: ignore[arg-type]
        self.bodies[body].place(given.get("basePosition", (0.0, 0.0, 0.0)), given.get("baseOrientation", (0, 0, 0, 1)))
        if float(given.get("baseMass", 0.0)) > 0.0:
            self.dynamic.append(body)
        self.version += 1

    def _on_changeVisualShape(self, result: Any, body: int, link: int, **kwargs: Any) -> None:
        visual = self.bodies.get(body, Body({})).visuals.get(link)  # type: ignore[arg-type, attr-defined]
        if visual is None:
            return
        if kwargs.get("rgbaColor") is not None:
            visual.rgba = np.asarray(kwargs["rgbaColor"], dtype=np.float64).astype(np.float32)
            self.colour_version += 1
        if kwargs.get("textureUniqueId") is not None and kwargs["textureUniqueId"] >= 0:
            path = self.textures[kwargs["textureUniqueId"]]
            if path not in self._texture_cache:
                self._texture_cache[path] = load_texture_rgb(path)
            visual.texture = self._texture_cache[path]
            self.version += 1

    def _on_resetBasePositionAndOrientation(self, result: Any, body: int, position: Sequence[float],
                                            orientation: Sequence[float], **kwargs: Any) -> None:
        if body in self.bodies:
            self.bodies[body].place(position, orientation)
            self.pose_version += 1
            self.moved.add(body)

    def _on_removeBody(self, result: Any, body: int, **kwargs: Any) -> None:
        gone = self.bodies.pop(body, None)
        if gone is None:
            return
        if body in self.dynamic:
            self.dynamic.remove(body)
        for link in gone.visuals:
            i = self.order.index((body, link))
            last = self.order.pop()
            if i < len(self.order):
                self.order[i] = last
        self.version += 1


class _RecordingPybullet:
    """The pybullet module as seen by a :class:`SceneRecorder`: same functions, the RECORDED ones also recorded."""

    def __init__(self, recorder: SceneRecorder) -> None:
        for name in SceneRecorder.RECORDED:
            setattr(self, name, self._wrap(recorder, name, getattr(p, name)))

    @staticmethod
    def _wrap(recorder: SceneRecorder, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def recorded(*args: Any, **kwargs: Any) -> Any:
            result = fn(*args, **kwargs)
            recorder.record(name, result, *args, **kwargs)
            return result
        return recorded

    def __getattr__(self, name: str) -> Any:
        return getattr(p, name)


_RECORDERS: "weakref.WeakValueDictionary[int, SceneRecorder]" = weakref.WeakValueDictionary()


def register_scene(recorder: SceneRecorder) -> None:
    """Make ``recorder`` the scene of its client for :func:`pybullet_for` (held weakly: by its world)."""
    _RECORDERS[recorder.client] = recorder


def pybullet_for(client: int) -> Any:
    """What to make visuals of ``client`` with: the recording stand-in of its world's scene, else pybullet."""
    recorder = _RECORDERS.get(client)
    return recorder.pybullet if recorder is not None else p

def model_matrix(position: Sequence[float], q: Sequence[float]) -> np.ndarray:
    """Row-major float32 4x4 of Bullet's world transform: btMatrix3x3::setRotation(q) in double, then float."""
    x, y, z, w = (float(v) for v in q)
    s = 2.0 / (x * x + y * y + z * z + w * w)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    m = np.array([[1.0 - (yy + zz), xy - wz, xz + wy, position[0]],
                  [xy + wz, 1.0 - (xx + zz), yz - wx, position[1]],
                  [xz - wy, yz + wx, 1.0 - (xx + yy), position[2]],
                  [0.0, 0.0, 0.0, 1.0]], dtype=np.float64)
    return m.astype(np.float32)


def normalised_light(direction: Sequence[float]) -> np.ndarray:
    """The light direction as TinyRenderer uses it: float (pybullet's argument), normalised in double, float."""
    x, y, z = (float(np.float32(v)) for v in direction)
    inv = 1.0 / math.sqrt(x * x + y * y + z * z)
    return np.array([x * inv, y * inv, z * inv], dtype=np.float64).astype(np.float32)


@dataclass
class RawFrame:
    """What getCameraImage returns, as arrays: rgba (H, W, 4) uint8, depth (H, W) float32 OpenGL depth buffer
    in [0, 1], seg (H, W) int32 body id (-1 background)."""

    rgba: np.ndarray
    depth: np.ndarray
    seg: np.ndarray


class FastRenderer:
    """Renders a recorded scene with the C library.

    :param recorder: the scene (keep it active, or at least keep feeding it, while the world moves)
    :param lib: a loaded library (default: :func:`load_library`)
    """

    def __init__(self, recorder: SceneRecorder, lib: Optional[ctypes.CDLL] = None) -> None:
        self.recorder = recorder
        self.lib = lib if lib is not None else load_library()
        self._version = -1
        self._objects: Any = None
        self._visuals: List[Tuple[Body, Visual]] = []
        self._buffers: Dict[Tuple[int, int], Tuple[Tuple[np.ndarray, ...], Tuple[int, int, int, int]]] = {}
        self._light_key: Tuple[Tuple[float, ...], ...] = ()
        self._light = np.zeros(6, np.float32)  # normalised direction, colour
        self._pointers = (0, 0, 0)  # objects, model matrices, colours
        self._frame = 0
        self._rgbas = np.zeros((1, 4), np.float32)
        self._models = np.zeros((1, 4, 4), np.float32)
        self._colour_version = self._pose_version = -1

    def _sync_objects(self) -> None:
        """Rebuild the C object array when bodies, colours or textures changed."""
        rec = self.recorder
        self._visuals = [(rec.bodies[b], rec.bodies[b].visuals[link]) for b, link in rec.order]
        self._rows: Dict[int, List[int]] = {}
        for row, (b, _) in enumerate(rec.order):
            self._rows.setdefault(b, []).append(row)
        objects = (FrObject * max(1, len(self._visuals)))()
        for o, (_, v) in zip(objects, self._visuals):
            m = v.mesh
            o.verts, o.norms, o.uvs, o.indices = (m.verts.ctypes.data, v.norms.ctypes.data, m.uvs.ctypes.data,
                                                  m.indices.ctypes.data)
            o.nverts, o.nindices, o.seg = len(m.verts), len(m.indices), v.seg & 0xFFFFFF
            o.vcache, o.vstamp, o.vstable, o.settled = (a.ctypes.data for a in v.work)
            o.bbox[:] = v.bbox
            if v.texture is not None:
                tiled = tile_texture(v.texture)
                o.tex, o.tex_h, o.tex_w, o.tex_tiles_x = tiled.ctypes.data, v.texture.shape[0], v.texture.shape[1], \
                    tiled.shape[1]
        self._objects = objects
        n = max(1, len(self._visuals))
        self._rgbas, self._models = np.zeros((n, 4), np.float32), np.zeros((n, 4, 4), np.float32)
        self._version = rec.version
        self._colour_version = self._pose_version = -1
        self._pointers = (ctypes.addressof(objects), self._models.ctypes.data, self._rgbas.ctypes.data)

    def _follow_physics(self) -> None:
        """Poses of the bodies the physics moves, read back from pybullet (the Iris: it is out of both cameras'
        view by design, but another vehicle's may be in it)."""
        rec = self.recorder
        for body in rec.dynamic:
            position, orientation = p.getBasePositionAndOrientation(body, physicsClientId=rec.client)
            known = rec.bodies[body]
            if tuple(position) != known.position or tuple(orientation) != known.orientation:
                known.place(position, orientation)
                rec.pose_version += 1
                rec.moved.add(body)

    def _refresh(self) -> None:
        """Bring the object array, colours and model matrices up to date with the recorder."""
        rec = self.recorder
        self._follow_physics()
        if self._version != rec.version:
            self._sync_objects()
        if self._colour_version != rec.colour_version:
            for row, (_, visual) in enumerate(self._visuals):
                self._rgbas[row] = visual.rgba
            self._colour_version = rec.colour_version
        if self._pose_version != rec.pose_version:
            rows = range(len(self._visuals)) if self._pose_version < 0 else \
                [r for b in rec.moved for r in self._rows.get(b, ())]
            for row in rows:
                self._models[row] = self._visuals[row][0].matrix
            rec.moved.clear()
            self._pose_version = rec.pose_version

    def _frame_buffers(self, width: int, height: int) -> Tuple[int, int, int, int]:
        """(work address, its bytes, RGB work address, z-buffer address) for a frame size, kept between frames."""
        key = (width, height)
        if key not in self._buffers:
            work = np.empty(-(-int(self.lib.fr_work_bytes(width, height)) // 8), np.float64)  # 8-byte aligned
            arrays = (work, np.empty(width * height * 3, np.uint8), np.empty(width * height, np.float32))
            self._buffers[key] = (arrays, (work.ctypes.data, work.nbytes, arrays[1].ctypes.data,
                                           arrays[2].ctypes.data))
        return self._buffers[key][1]

    def render(self, width: int, height: int, view: Sequence[float], projection: Sequence[float],
               light_direction: Sequence[float], light_color: Sequence[float] = (1.0, 1.0, 1.0),
               ambient: float = 0.6, diffuse: float = 0.35, specular: float = 0.05) -> RawFrame:
        """One frame, as getCameraImage(width, height, view, projection, lightDirection=..., shadow=0,
        renderer=ER_TINY_RENDERER, ...) would return it (column-major 16-element view / projection matrices)."""
        self._refresh()
        view32, proj32 = np.asarray(view, dtype=np.float32), np.asarray(projection, dtype=np.float32)
        key = (tuple(light_direction), tuple(light_color))
        if key != self._light_key:  # the light changes with the world, not per frame
            self._light = np.concatenate((normalised_light(light_direction), np.asarray(light_color, np.float32)))
            self._light_key = key
        buffers = self._frame_buffers(width, height)
        out = RawFrame(np.empty((height, width, 4), np.uint8), np.empty((height, width), np.float32),
                       np.empty((height, width), np.int32))
        self._frame = self._frame % 2_000_000_000 + 1  # never 0: the caches start at 0
        light = self._light.ctypes.data
        rc = self.lib.fr_render(width, height, view32.ctypes.data, proj32.ctypes.data, light, light + 12,
                                float(np.float32(ambient)), float(np.float32(diffuse)), float(np.float32(specular)),
                                len(self._visuals), self._pointers[0], self._pointers[1], self._pointers[2],
                                self._frame, buffers[0], buffers[1], buffers[2], buffers[3], out.rgba.ctypes.data,
                                out.depth.ctypes.data, out.seg.ctypes.data)
        if rc != 0:
            raise ValueError(f"fr_render refused its arguments ({width} x {height})")
        return out


# --- comparison with TinyRenderer ------------------------------------------------------------------------------

def build_recorded_world(seed: int, client: int, appearance: str = "default", scenario: str = "scattered"
                         ) -> Tuple[Any, int, "FastRenderer"]:
    """A world of ``seed`` under ``appearance`` with the fast renderer, and the Iris, in ``client``; returns (world,
    iris body id, the world's fast renderer).

    :raises OSError: the library does not load (or another reason the world does not take the fast renderer)
    """
    from uav_sim_bridge.world import World, WorldConfig, create_iris  # the world needs ROS-side packages
    world = World(client, WorldConfig(seed=seed, appearance=appearance, scenario=scenario, renderer="fast"))
    iris = create_iris(client)
    if world.fast_renderer is None:
        raise OSError(world.renderer_used)
    return world, iris, world.fast_renderer


def tiny_render(client: int, spec: Any, view: Sequence[float], proj: Sequence[float], world: Any) -> RawFrame:
    """getCameraImage exactly as cameras.render calls it for the world (no renderer shadow pass)."""
    from uav_sim_bridge import cameras
    look = world.config.look
    extra: Dict[str, object] = {}
    if tuple(look.light_rgb) != cameras.WHITE_LIGHT:
        extra["lightColor"] = list(look.light_rgb)
    _, _, rgba, depth, seg = p.getCameraImage(
        spec.width, spec.height, view, proj, shadow=0, lightDirection=list(world.light_direction),
        lightAmbientCoeff=look.ambient, lightDiffuseCoeff=look.diffuse, lightSpecularCoeff=cameras.LIGHT_SPECULAR,
        renderer=p.ER_TINY_RENDERER, physicsClientId=client, **extra)
    shape = (spec.height, spec.width)
    return RawFrame(np.asarray(rgba, np.uint8).reshape(shape + (4,)), np.asarray(depth, np.float32).reshape(shape),
                    np.asarray(seg, np.int32).reshape(shape))


def frame_differences(a: RawFrame, b: RawFrame) -> Dict[str, float]:
    """Per-channel differences of two frames: RGB max / mean |diff| and share of differing pixels, depth-buffer
    max |diff| and share of differing pixels, segmentation agreement."""
    drgb = np.abs(a.rgba[..., :3].astype(np.int32) - b.rgba[..., :3].astype(np.int32))
    ddepth = np.abs(a.depth.astype(np.float64) - b.depth.astype(np.float64))
    return {"rgb_max": float(drgb.max()), "rgb_mean": float(drgb.mean()),
            "rgb_px_differ": float((drgb.max(axis=-1) > 0).mean()),
            "depth_max": float(ddepth.max()), "depth_px_differ": float((a.depth != b.depth).mean()),
            "seg_agree": float((a.seg == b.seg).mean())}


def compare_poses(poses: Sequence[Tuple[Sequence[float], Sequence[float]]], seed: int = 0, spec: Any = None,
                  appearance: str = "default", move_targets: bool = False, scenario: str = "scattered"
                  ) -> Iterator[Tuple[Dict[str, float], float, float]]:
    """For each pose (base_link in map): (differences, TinyRenderer s, fast_render s), Iris placed at the pose.

    :param move_targets: before each pose, move target 0 next to the camera's ground track with a new yaw (which
        re-creates its shadow body now and then, so removals and the draw order are exercised)
    """
    from uav_sim_bridge import cameras
    spec = spec if spec is not None else cameras.FRONTAL
    client = p.connect(p.DIRECT)
    try:
        world, iris, fast = build_recorded_world(seed, client, appearance, scenario)
        look = world.config.look
        for k, (position, orientation) in enumerate(poses):
            p.resetBasePositionAndOrientation(iris, list(position), list(orientation), physicsClientId=client)
            if move_targets:
                world.move_target(0, position[0] + 2.0, position[1] + 0.5, 0.4 * k)
            view = cameras.view_matrix(client, spec, position, orientation)
            proj = cameras.projection_matrix(spec)
            t0 = time.perf_counter()
            ref = tiny_render(client, spec, view, proj, world)
            t1 = time.perf_counter()
            mine = fast.render(spec.width, spec.height, view, proj, world.light_direction, look.light_rgb,
                               look.ambient, look.diffuse, cameras.LIGHT_SPECULAR)
            t2 = time.perf_counter()
            yield frame_differences(ref, mine), t1 - t0, t2 - t1
    finally:
        p.disconnect(client)


def time_separately(poses: Sequence[Tuple[Sequence[float], Sequence[float]]], seed: int = 0, spec: Any = None,
                    appearance: str = "default", rounds: int = 2) -> Tuple[float, float]:
    """(TinyRenderer, fast_render) mean ms per frame, each renderer in its own loop over the poses (alternating them
    pose by pose, as :func:`compare_poses` does, makes each evict the other's caches); the last of ``rounds``."""
    from uav_sim_bridge import cameras
    spec = spec if spec is not None else cameras.FRONTAL
    client = p.connect(p.DIRECT)
    try:
        world, iris, fast = build_recorded_world(seed, client, appearance)
        look = world.config.look
        frames = [(position, orientation, cameras.view_matrix(client, spec, position, orientation),
                   cameras.projection_matrix(spec)) for position, orientation in poses]
        result = (0.0, 0.0)
        for _ in range(rounds):
            times = [0.0, 0.0]
            for which in (0, 1):
                for position, orientation, view, proj in frames:
                    p.resetBasePositionAndOrientation(iris, list(position), list(orientation), physicsClientId=client)
                    t0 = time.perf_counter()
                    if which == 0:
                        tiny_render(client, spec, view, proj, world)
                    else:
                        fast.render(spec.width, spec.height, view, proj, world.light_direction, look.light_rgb,
                                    look.ambient, look.diffuse, cameras.LIGHT_SPECULAR)
                    times[which] += time.perf_counter() - t0
            result = (1e3 * times[0] / len(frames), 1e3 * times[1] / len(frames))
        return result
    finally:
        p.disconnect(client)


def flight_line(count: int) -> List[Tuple[Tuple[float, float, float], Tuple[float, float, float, float]]]:
    """Poses (map, m / quaternion) from the spawn point at 2.5 m to (18, 10), heading along the line, with the few
    degrees of roll and pitch a flying quadrotor has, and a slow yaw sweep so trees come into view (the render
    benchmark's, agri_uav/render_bench.py)."""
    from uav_common.frames import quat_from_euler
    poses = []
    heading = math.atan2(10.0, 18.0)
    for k in range(count):
        s = k / max(1, count - 1)
        roll = math.radians(4.0) * math.sin(6.0 * math.pi * s)
        pitch = math.radians(6.0) * math.cos(4.0 * math.pi * s)
        yaw = heading + math.radians(60.0) * math.sin(2.0 * math.pi * s)
        poses.append(((18.0 * s, 10.0 * s, 2.5 + 0.5 * math.sin(2.0 * math.pi * s)),
                      tuple(quat_from_euler(roll, pitch, yaw))))
    return poses  # type: ignore[return-value]


def random_poses(count: int, seed: int) -> List[Tuple[Tuple[float, float, float], Tuple[float, ...]]]:
    """Any orientation over the workspace, every third lens at or under the ground (near-plane clipping)."""
    from uav_common.frames import quat_from_euler
    rng = np.random.default_rng(seed)
    return [((float(rng.uniform(-15, 30)), float(rng.uniform(-15, 20)),
              float(rng.uniform(0.05, 6.0) if k % 3 else rng.uniform(-0.5, 0.3))),
             tuple(quat_from_euler(*(float(a) for a in rng.uniform((-1.5, -1.5, -3.1), (1.5, 1.5, 3.1))))))
            for k in range(count)]


def _csv(text: str) -> List[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def _sweep(args: argparse.Namespace) -> Tuple[int, int]:
    """Every seed x scenario x appearance x camera: flight-line and random poses, a target moved and turned each
    frame with --move-targets; prints a line per combination and the worst over all; returns (identical frames,
    frames)."""
    from uav_sim_bridge import cameras
    specs = {"frontal": cameras.FRONTAL, "downward": cameras.DOWNWARD}
    rows: List[Dict[str, float]] = []
    identical = 0
    print(f"{'seed':>4s} {'scenario':12s} {'appearance':11s} {'camera':8s} {'frames':>6s} {'identical':>9s} "
          f"{'rgb max':>7s} {'rgb mean':>9s} {'depth max':>9s} {'seg agree':>9s}")
    combinations = [(int(seed), scenario, look, camera) for seed in _csv(args.seeds)
                    for scenario in _csv(args.scenarios) for look in _csv(args.appearances)
                    for camera in _csv(args.cameras)]
    for seed, scenario, look, camera in combinations:
        poses = flight_line(args.poses) + random_poses(args.random, seed)
        diffs = [d for d, _, _ in compare_poses(poses, seed=seed, spec=specs[camera], appearance=look,
                                                move_targets=args.move_targets, scenario=scenario)]
        same = sum(1 for d in diffs if d["rgb_max"] == 0 and d["depth_max"] == 0 and d["seg_agree"] == 1)
        identical += same
        rows.extend(diffs)
        print(f"{seed:4d} {scenario:12s} {look:11s} {camera:8s} {len(diffs):6d} {same:9d} "
              f"{max(d['rgb_max'] for d in diffs):7g} {np.mean([d['rgb_mean'] for d in diffs]):9.3g} "
              f"{max(d['depth_max'] for d in diffs):9.3g} {min(d['seg_agree'] for d in diffs):9.6g}")
    print(f"all: {identical} / {len(rows)} frames bit-identical (rgb, depth, seg); rgb max "
          f"{max(d['rgb_max'] for d in rows):g}, mean {np.mean([d['rgb_mean'] for d in rows]):.3g}; depth max "
          f"{max(d['depth_max'] for d in rows):.3g}; seg agreement min {min(d['seg_agree'] for d in rows):.6g}")
    return identical, len(rows)


def main(argv: Optional[List[str]] = None) -> int:
    """CLI: --compare renders flight-line and random poses with both renderers over seeds, appearance presets and
    cameras; exit status 1 when any frame differs."""
    from uav_sim_bridge.world.appearance import APPEARANCES
    parser = argparse.ArgumentParser(description="the compiled TinyRenderer against pybullet's")
    parser.add_argument("--compare", action="store_true", help="compare with pybullet's TinyRenderer")
    parser.add_argument("--poses", type=int, default=30, help="poses along the flight line per combination")
    parser.add_argument("--random", type=int, default=0, help="random poses per combination (near clipping)")
    parser.add_argument("--seeds", default="0", help="comma-separated world seeds")
    parser.add_argument("--scenarios", default="scattered", help="comma-separated target layouts: scattered, "
                        "vineyard_row")
    parser.add_argument("--appearances", default="default", help=f"comma-separated presets of {', '.join(APPEARANCES)}")
    parser.add_argument("--cameras", default="frontal", help="comma-separated: frontal, downward")
    parser.add_argument("--move-targets", action="store_true", help="move and turn target 0 before each pose")
    parser.add_argument("--timing", action="store_true", help="also time both renderers, each in its own loop")
    args = parser.parse_args(argv)
    if not args.compare:
        parser.print_help()
        return 0
    identical, frames = _sweep(args)
    if args.timing:
        from uav_sim_bridge import cameras
        tiny_ms, fast_ms = time_separately(flight_line(args.poses), seed=int(_csv(args.seeds)[0]),
                                           spec=cameras.FRONTAL, appearance=_csv(args.appearances)[0])
        print(f"frontal ms/frame, each in its own loop: TinyRenderer {tiny_ms:.3f}  fast_render {fast_ms:.3f}  "
              f"ratio {tiny_ms / fast_ms:.1f}x")
    return 0 if identical == frames else 1


if __name__ == "__main__":
    sys.exit(main())
