"""Simulated depth cameras (thesis 2.2, table 2.1) rendered with pybullet's TinyRenderer (or its compiled copy,
:mod:`uav_sim_bridge.fast_render`, which draws the same pictures: ``render(renderer=...)``, ``World.render``).

Pure Python, no ROS imports: the ROS node turns a :class:`CameraFrame` into Image / PointCloud2 / tf messages.

Frames (see :mod:`uav_common.frames`):
- the mount pose of each camera is given in ``base_link`` (FLU, m);
- every image quantity here is in the camera *optical* frame: x right, y down, z forward along the view.

Units: metres; angles of a :class:`CameraSpec` in degrees, as in the thesis table.

Rendering notes (measured on pybullet 3.2.7 TinyRenderer, the only renderer available headless):
- the TinyRenderer samples pixel (u, v) at viewport coordinate (u, H - 1 - v) without the usual +0.5 offset, so the
  principal point in ROS pixel coordinates (pixel centres at integers) is ``(W / 2, H / 2 - 1)``, not
  ``((W - 1) / 2, (H - 1) / 2)``; :func:`intrinsics` returns the values the renderer really uses;
- its own shadow-map pass (``shadows=True`` in :func:`render`) covers a frustum fixed on the map origin, darkens
  only the diffuse term by at most 20 % and shows self-shadowing stripes on terrain; the world therefore carries
  its own shadows (baked into the terrain texture, polygons under the targets, see :mod:`uav_sim_bridge.world`),
  and the renderer pass stays off by default.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import cv2
import numpy as np
import pybullet as p

from uav_common.frames import Quat, Vec3, camera_mount_quat, quat_multiply, quat_normalize, rotate, transform_point


# Unit vector from the scene towards the sun, map frame (ENU): elevation 50 deg, from the north-west (azimuth 120 deg
# counter-clockwise from east), so shadows fall to the south-east, sideways in a camera heading east (yaw 0).
_SUN_ELEVATION = math.radians(50.0)
_SUN_AZIMUTH = math.radians(120.0)
DEFAULT_LIGHT_DIRECTION: Vec3 = (
    math.cos(_SUN_ELEVATION) * math.cos(_SUN_AZIMUTH),
    math.cos(_SUN_ELEVATION) * math.sin(_SUN_AZIMUTH),
    math.sin(_SUN_ELEVATION),
)

# TinyRenderer lighting: colour = texel * (AMBIENT + DIFFUSE * max(0, n . light)). A surface in shadow keeps only the
# ambient part, which is how the world's baked and draped shadows are shaded; no specular highlights on grass.
LIGHT_AMBIENT = 0.45
LIGHT_DIFFUSE = 0.65
LIGHT_SPECULAR = 0.0
WHITE_LIGHT = (1.0, 1.0, 1.0)  # the renderer's default light colour

# A stand-in for getCameraImage(renderer=ER_TINY_RENDERER, shadow=0): (width, height, view, projection,
# light_direction, light_color, ambient, diffuse, specular) -> (rgba (H, W, 4) uint8, depth buffer (H, W), body ids)
Renderer = Callable[[int, int, Sequence[float], Sequence[float], Sequence[float], Sequence[float], float, float,
                     float], Tuple[np.ndarray, np.ndarray, np.ndarray]]

# Distance of the renderer's shadow-map "light camera" from the map origin when shadows=True: far enough for its
# frustum (the camera's own projection) to cover the thesis workspace around the origin, not more (texel size grows).
RENDERER_SHADOW_LIGHT_DISTANCE_M = 30.0


@dataclass(frozen=True)
class CameraSpec:
    """One simulated depth camera, thesis table 2.1.

    width/height: image size in pixels (columns, rows). hfov_deg: horizontal field of view; pixels are square, so the
    vertical field of view follows from the aspect ratio. rate_hz: publish rate the node should use.
    mount_xyz: optical-frame origin in base_link (FLU, m). mount_pitch_down_deg: rotation about base_link y,
    positive looking down (0 = straight ahead, 90 = straight down). near_m/far_m: clip distances along the optical
    axis (m); depth beyond far_m is reported as NaN, as a real depth camera reports no return.
    """

    name: str
    width: int
    height: int
    hfov_deg: float
    rate_hz: float
    mount_xyz: Vec3
    mount_pitch_down_deg: float
    near_m: float = 0.05
    far_m: float = 40.0

    def __post_init__(self) -> None:
        # a tuple keeps the spec hashable (it keys the cached projection matrices) whatever sequence was given
        object.__setattr__(self, "mount_xyz", tuple(float(v) for v in self.mount_xyz))
        if len(self.mount_xyz) != 3:
            raise ValueError(f"{self.name}: mount_xyz needs 3 values, got {self.mount_xyz}")
        if self.width < 1 or self.height < 1:
            raise ValueError(f"{self.name}: image size must be positive, got {self.width} x {self.height}")
        if not 0.0 < self.hfov_deg < 180.0:
            raise ValueError(f"{self.name}: hfov_deg must be in (0, 180), got {self.hfov_deg}")
        if not 0.0 < self.near_m < self.far_m:
            raise ValueError(f"{self.name}: need 0 < near_m < far_m, got {self.near_m}, {self.far_m}")

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view (deg) implied by hfov_deg and square pixels."""
        fx = 0.5 * self.width / math.tan(math.radians(self.hfov_deg) * 0.5)
        return math.degrees(2.0 * math.atan(0.5 * self.height / fx))


# Near 0.05 m: nothing of the airframe is that close to either lens; far 40 m: past the 60 m terrain's reach from
# inside the workspace at the frontal camera's grazing top rows, and a depth camera has no return beyond it anyway.
FRONTAL = CameraSpec("depth_camera_frontal", width=112, height=168, hfov_deg=90.0, rate_hz=10.0,
                     mount_xyz=(0.1, 0.0, 0.0), mount_pitch_down_deg=55.0, near_m=0.05, far_m=40.0)
DOWNWARD = CameraSpec("depth_camera_downward", width=10, height=10, hfov_deg=97.0, rate_hz=3.0,
                      mount_xyz=(0.0, 0.0, -0.04), mount_pitch_down_deg=90.0, near_m=0.05, far_m=40.0)


@dataclass
class CameraFrame:
    """One rendered frame.

    bgr: (H, W, 3) uint8, blue-green-red channel order as a ROS ``bgr8`` image.
    depth_m: (H, W) float32 z-depth along the optical axis (m), NaN where nothing was hit within far_m.
    segmentation: (H, W) int32 pybullet body unique id seen at each pixel, -1 for background.
    """

    bgr: np.ndarray
    depth_m: np.ndarray
    segmentation: np.ndarray


def intrinsics(spec: CameraSpec) -> Tuple[float, float, float, float]:
    """Pinhole (fx, fy, cx, cy) in pixels, ROS convention (pixel centres at integer coordinates).

    Consistent with :func:`projection_matrix` and the TinyRenderer's pixel sampling (principal point at
    (W / 2, H / 2 - 1), see the module notes). Square pixels: fy == fx.
    """
    fx = 0.5 * spec.width / math.tan(math.radians(spec.hfov_deg) * 0.5)
    return fx, fx, 0.5 * spec.width, 0.5 * spec.height - 1.0


@functools.lru_cache(maxsize=16)
def projection_matrix(spec: CameraSpec) -> Tuple[float, ...]:
    """OpenGL projection matrix (column-major 16-tuple) for the spec; pybullet's fov argument is the vertical one."""
    return tuple(p.computeProjectionMatrixFOV(spec.vfov_deg, spec.width / spec.height, spec.near_m, spec.far_m))


def camera_pose_in_world(spec: CameraSpec, body_position: Sequence[float],
                         body_orientation: Sequence[float]) -> Tuple[Vec3, Quat]:
    """Pose (translation m, quaternion x y z w) of the camera optical frame in map, from the base_link pose in map."""
    translation = transform_point(body_position, body_orientation, spec.mount_xyz)
    q = quat_normalize(quat_multiply(body_orientation, camera_mount_quat(spec.mount_pitch_down_deg)))
    return translation, q


def view_matrix(client: int, spec: CameraSpec, body_position: Sequence[float],
                body_orientation: Sequence[float]) -> Tuple[float, ...]:
    """OpenGL view matrix (column-major 16-tuple) of the camera for a base_link pose in map."""
    eye, q = camera_pose_in_world(spec, body_position, body_orientation)
    forward = rotate(q, (0.0, 0.0, 1.0))  # optical z
    up = rotate(q, (0.0, -1.0, 0.0))  # optical -y: the image's up direction
    target = (eye[0] + forward[0], eye[1] + forward[1], eye[2] + forward[2])
    return tuple(p.computeViewMatrix(eye, target, up, physicsClientId=client))


def render(client: int, spec: CameraSpec, body_position: Sequence[float], body_orientation: Sequence[float],
           shadows: bool = False, light_direction: Sequence[float] = DEFAULT_LIGHT_DIRECTION,
           ambient: float = LIGHT_AMBIENT, diffuse: float = LIGHT_DIFFUSE,
           light_color: Sequence[float] = WHITE_LIGHT, renderer: Optional[Renderer] = None) -> CameraFrame:
    """Render one frame of ``spec`` for the UAV base_link pose (map, m / quaternion x y z w).

    shadows: also run the TinyRenderer's own shadow-map pass (about +3 ms for the frontal camera; faint, striped on
    terrain, see the module notes). The scene's visible shadows come from the world itself and need no flag.
    light_direction: unit vector from the scene towards the light in map; pass ``World.light_direction`` so the
    shading agrees with the world's shadows. ambient, diffuse, light_color: the light (``World.render`` passes its
    appearance's).
    renderer: draws the frame instead of pybullet's TinyRenderer (``World.render`` passes its fast_render one, which
    gives the same pictures); it has no shadow pass, so ``shadows`` needs None.
    """
    view = view_matrix(client, spec, body_position, body_orientation)
    if renderer is not None:
        if shadows:
            raise ValueError("the renderer's shadow pass (shadows=True) is pybullet's only: pass renderer=None")
        rgba, depth_buffer, seg = renderer(spec.width, spec.height, view, projection_matrix(spec), light_direction,
                                           light_color, ambient, diffuse, LIGHT_SPECULAR)
        return _frame(spec, np.asarray(rgba), np.asarray(depth_buffer), np.asarray(seg))
    extra: Dict[str, object] = {"lightDistance": RENDERER_SHADOW_LIGHT_DISTANCE_M} if shadows else {}
    if tuple(light_color) != WHITE_LIGHT:
        extra["lightColor"] = list(light_color)
    _, _, rgba, depth_buffer, seg = p.getCameraImage(
        spec.width, spec.height, view, projection_matrix(spec),
        shadow=int(bool(shadows)), lightDirection=list(light_direction),
        lightAmbientCoeff=ambient, lightDiffuseCoeff=diffuse, lightSpecularCoeff=LIGHT_SPECULAR,
        renderer=p.ER_TINY_RENDERER, physicsClientId=client, **extra)
    return _frame(spec, rgba, depth_buffer, seg)


def _frame(spec: CameraSpec, rgba: object, depth_buffer: object, seg: object) -> CameraFrame:
    """The frame of getCameraImage's buffers: RGBA, OpenGL depth buffer in [0, 1], body ids (-1 background)."""
    shape = (spec.height, spec.width)
    rgba = np.asarray(rgba, dtype=np.uint8).reshape(shape + (4,))
    bgr = cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGR)  # 10x faster than a strided numpy copy
    segmentation = np.asarray(seg, dtype=np.int32).reshape(shape)
    depth_m = metric_depth(np.asarray(depth_buffer, dtype=np.float32).reshape(shape), spec)
    depth_m[segmentation < 0] = np.nan
    return CameraFrame(bgr=bgr, depth_m=depth_m, segmentation=segmentation)


def metric_depth(depth_buffer: np.ndarray, spec: CameraSpec) -> np.ndarray:
    """OpenGL depth buffer values in [0, 1] -> z-depth along the optical axis (m, float32), NaN at or beyond far.

    Inverts the perspective projection: z = far * near / (far - (far - near) * d).
    """
    near, far = np.float32(spec.near_m), np.float32(spec.far_m)
    d = depth_buffer.astype(np.float32, copy=False)
    # float32 suffices: the buffer itself is float32, and the cancellation near d = 1 costs < 5 mm at 40 m
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (far * near) / (far - (far - near) * d)
    z[(d >= 1.0) | ~np.isfinite(z) | (z >= far)] = np.nan
    return z


@functools.lru_cache(maxsize=16)
def _ray_grid(spec: CameraSpec) -> Tuple[np.ndarray, np.ndarray]:
    """Per-pixel (x/z, y/z) of the optical-frame ray through each pixel centre, float32 (H, W) each."""
    fx, fy, cx, cy = intrinsics(spec)
    u = (np.arange(spec.width, dtype=np.float64) - cx) / fx
    v = (np.arange(spec.height, dtype=np.float64) - cy) / fy
    xs, ys = (a.astype(np.float32) for a in np.meshgrid(u, v))
    xs.setflags(write=False)  # cached and shared between calls
    ys.setflags(write=False)
    return xs, ys


def organised_point_cloud(depth_m: np.ndarray, spec: CameraSpec) -> np.ndarray:
    """(H, W, 3) float32 points (m) in the camera optical frame (x right, y down, z forward), NaN where no hit.

    Row-major like the image, so point [v, u] belongs to pixel (u, v): an organised cloud (height H, width W).
    """
    if depth_m.shape != (spec.height, spec.width):
        raise ValueError(f"depth shape {depth_m.shape} does not match {spec.name} ({spec.height}, {spec.width})")
    xs, ys = _ray_grid(spec)
    z = depth_m.astype(np.float32, copy=False)
    return np.stack((xs * z, ys * z, z), axis=-1)


def target_mask(segmentation: np.ndarray, target_body_ids: Sequence[int]) -> np.ndarray:
    """uint8 (H, W) mask: 255 where a pixel shows one of the target bodies, 0 elsewhere."""
    ids: List[int] = [int(i) for i in target_body_ids]
    mask = np.isin(segmentation, ids) if ids else np.zeros(segmentation.shape, dtype=bool)
    return mask.astype(np.uint8) * np.uint8(255)
