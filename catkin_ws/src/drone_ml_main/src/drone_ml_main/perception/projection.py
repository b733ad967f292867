"""From target centroids to positions (thesis 4.2.1, 5.1.1): local x, y, PID_state and store_index.

Frames:

- frontal camera OPTICAL frame (thesis 2.1.4: x right, y down, z forward along the view), the frame of the
  organised point cloud (H, W, 3), NaN where the camera saw nothing;
- ``base_link`` (FLU): the camera optical frame is mounted at a :class:`CameraMount` (translation m, rotation):
  from tf2 (``/tf_static``, as Gazebo and a real drone publish it) in the control node, by default the thesis's
  table 2.1 mount (0.1, 0, 0) m pitched 55 deg down (:data:`TABLE_2_1_MOUNT`,
  :func:`uav_common.frames.camera_mount_quat`);
- ``map`` (local, ENU): the UAV pose (position m, orientation quaternion x, y, z, w of base_link in map).

The cloud is organised like the image, so the point of pixel (u, v) is ``cloud[v, u]``: no camera intrinsics are
needed, the centroid is rounded to the nearest pixel (pixel centres at integer coordinates, as pixel_coord).

PID_state (thesis 5.1.1), (k, 3): ``[y_cam_coord, x_cam_coord, total_distance]`` per seen target, in m:

- column 0 = optical y (down in the image). The thesis calls it PID_state(x): with the camera pitched 55 deg down
  the image-down axis points down and BACK in the body, so it measures how far forward the target is and drives
  the x command (camera_x_targ = 1.6 m is its value when the target is under the UAV);
- column 1 = optical x (right in the image), the thesis's PID_state(y): the target's lateral offset, body -y;
- column 2 = Euclidean range from the camera, sqrt(x^2 + y^2 + z^2).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Sequence, Tuple

import numpy as np

from drone_ml_main import params as _params
from drone_ml_main.memory.allocation import TARG_LOC_EMPTY, free_mask, greedy_pairs, xy_difference_matrix
from drone_ml_main.perception.mask_analysis import valid_pixel_rows
from uav_common import frames


PID_STATE_X: int = 0
"""PID_state column the thesis calls x: optical y coordinate (m)."""
PID_STATE_Y: int = 1
"""PID_state column the thesis calls y: optical x coordinate (m)."""
PID_STATE_DIST: int = 2
"""PID_state column of the total distance camera -> target (m)."""



@dataclass(frozen=True)
class CameraMount:
    """Pose of a camera optical frame in base_link: translation (m, FLU) and rotation (quaternion x, y, z, w)."""

    translation: Tuple[float, float, float]
    rotation: Tuple[float, float, float, float]

    @classmethod
    def pitched(cls, translation: Sequence[float], pitch_down_deg: float) -> "CameraMount":
        """A camera at ``translation`` looking ahead, pitched down by ``pitch_down_deg`` (thesis table 2.1)."""
        return cls(tuple(float(c) for c in translation), frames.camera_mount_quat(pitch_down_deg))

    @classmethod
    def from_transform(cls, transform: Any) -> "CameraMount":
        """From a geometry_msgs/Transform of the optical frame in base_link (a tf2 lookup base_link <- camera)."""
        t, q = transform.translation, transform.rotation
        return cls((t.x, t.y, t.z), frames.quat_normalize((q.x, q.y, q.z, q.w)))


TABLE_2_1_MOUNT = CameraMount.pitched(_params.get_vec3("frontal_camera_xyz"), _params.get_vec3("frontal_camera_rpy")[1])
"""The frontal camera of thesis table 2.1 (Iris_param.yaml): 0.1 m ahead of the centre of gravity, 55 deg down."""

def cloud_point_at(cloud: np.ndarray, u: float, v: float, window_px: int = 2) -> Optional[np.ndarray]:
    """Optical-frame point (3,) of pixel (u, v) of an organised (H, W, 3) cloud, or None without a return.

    Robust to holes: when the pixel has no return (NaN), the per-axis median of the valid points in the
    (2 window_px + 1)^2 window around it is used; a centroid off the image is clamped to the border pixel.
    """
    h, w = cloud.shape[:2]
    col = min(max(int(round(u)), 0), w - 1)
    row = min(max(int(round(v)), 0), h - 1)
    point = np.asarray(cloud[row, col], dtype=float)
    if np.all(np.isfinite(point)):
        return point
    r0, r1 = max(row - window_px, 0), min(row + window_px + 1, h)
    c0, c1 = max(col - window_px, 0), min(col + window_px + 1, w)
    window = np.asarray(cloud[r0:r1, c0:c1], dtype=float).reshape(-1, 3)
    valid = window[np.all(np.isfinite(window), axis=1)]
    if valid.shape[0] == 0:
        return None
    return np.median(valid, axis=0)


def optical_to_map(points_optical: np.ndarray, uav_position: Sequence[float], uav_orientation: Sequence[float],
                   mount: Optional["CameraMount"] = None) -> np.ndarray:
    """(k, 3) optical-frame points -> (k, 3) map (ENU) points: optical -> base_link (mount) -> map (UAV pose)."""
    mount = mount if mount is not None else TABLE_2_1_MOUNT
    q_mount = mount.rotation
    q_uav = frames.quat_normalize(tuple(float(c) for c in uav_orientation))
    # vectorised, bit for bit the per-point transform_point (a blob has hundreds of points, every frame)
    p_base = frames.transform_points(mount.translation, q_mount, np.asarray(points_optical).reshape(-1, 3))
    return frames.transform_points(uav_position, q_uav, p_base)


def targets_local_from_cloud(pixel_coord: Any, cloud: np.ndarray, uav_position: Sequence[float],
                             uav_orientation: Sequence[float],
                             mount: Optional["CameraMount"] = None,
                             window_px: int = 2) -> Tuple[np.ndarray, np.ndarray]:
    """Local x, y (k, 2, m, map ENU) and optical-frame points (k, 3, m) of the targets in pixel_coord.

    ``pixel_coord``: (n, 2) ``[u, v]`` centroids, free rows ``[-1, -1]``
    (:mod:`drone_ml_main.perception.mask_analysis`).
    ``cloud``: (H, W, 3) organised frontal point cloud, optical frame, NaN = no return. Targets without any valid
    point around their centroid are left out, so k <= number of valid centroids; the two outputs share the row
    order (row i of both is the same target, in pixel_coord order).
    """
    cloud_arr = np.asarray(cloud)
    if cloud_arr.ndim != 3 or cloud_arr.shape[2] != 3:
        raise ValueError(f"cloud must be an organised (H, W, 3) array, got shape {cloud_arr.shape}")
    pc = np.asarray(pixel_coord, dtype=float).reshape(-1, 2)
    points = []
    for u, v in pc[valid_pixel_rows(pc)]:
        point = cloud_point_at(cloud_arr, u, v, window_px)
        if point is not None:
            points.append(point)
    camera_points = np.array(points, dtype=float).reshape(-1, 3)
    world = optical_to_map(camera_points, uav_position, uav_orientation, mount)
    return world[:, :2].copy(), camera_points


def cube_centres_xy(pixel_coord: Any, mask: np.ndarray, cloud: np.ndarray, uav_position: Sequence[float],
                    uav_orientation: Sequence[float], half_size: float = 0.5, face_margin: float = 0.15,
                    threshold: int = 200, mount: Optional["CameraMount"] = None, window_px: int = 2) -> np.ndarray:
    """Local x, y (k, 2) of the cube CENTRES of the centroids in pixel_coord (rows as targets_local_from_cloud).

    Beyond the thesis: the centroid pixel's cloud point lies on the cube's surface, on the face toward the camera
    when seen from afar, half a cube in front of the centre; such far estimates would overwrite the good near
    ones in targ_LOC. The camera flies above the cubes, so each blob shows their top face: its points are the
    blob's highest (within ``face_margin``). When they span most of a cube along the horizontal viewing direction
    the whole top face is seen and its middle is the centre; when they are only a sliver (the near top edge,
    seen from afar) the centre is ``half_size`` behind it. Centroids without a blob keep the surface point.
    """
    import cv2

    cloud_arr = np.asarray(cloud)
    pc = np.asarray(pixel_coord, dtype=float).reshape(-1, 2)
    binary = (np.asarray(mask) >= threshold).astype(np.uint8)
    _, labels = cv2.connectedComponents(binary, connectivity=8)
    h, w = binary.shape
    camera_xyz = optical_to_map(np.zeros((1, 3)), uav_position, uav_orientation, mount)[0]
    out = []
    for u, v in pc[valid_pixel_rows(pc)]:
        point = cloud_point_at(cloud_arr, u, v, window_px)
        if point is None:
            continue
        p_map = optical_to_map(point.reshape(1, 3), uav_position, uav_orientation, mount)[0]
        col, row = min(max(int(round(u)), 0), w - 1), min(max(int(round(v)), 0), h - 1)
        label = labels[row, col]
        if label == 0:  # a concave blob's centroid can fall outside it: take the nearest blob pixel's label
            ys, xs = np.nonzero(labels)
            if ys.size:
                k = int(np.argmin((ys - row) ** 2 + (xs - col) ** 2))
                label = labels[ys[k], xs[k]]
        xy = p_map[:2].copy()
        view = p_map[:2] - camera_xyz[:2]
        norm = float(np.hypot(*view))
        if label != 0 and norm > 1e-6:
            blob = cloud_arr[labels == label].reshape(-1, 3)
            blob = blob[np.all(np.isfinite(blob), axis=1)]
            if blob.shape[0]:
                world = optical_to_map(blob, uav_position, uav_orientation, mount)
                top = world[world[:, 2] >= world[:, 2].max() - face_margin, :2]
                direction = view / norm
                along = top @ direction
                across = top @ np.array([-direction[1], direction[0]])
                extent = float(along.max() - along.min())
                if extent >= 1.2 * half_size:  # the whole top face: its middle
                    mid_along = 0.5 * (along.max() + along.min())
                else:  # its near edge only: the centre is half a cube behind
                    mid_along = float(along.min()) + half_size
                xy = mid_along * direction + float(np.mean(across)) * np.array([-direction[1], direction[0]])
        out.append(xy)
    return np.array(out, dtype=float).reshape(-1, 2)


def pid_state_from_points(camera_points: Any) -> np.ndarray:
    """PID_state (k, 3) = ``[y_cam_coord, x_cam_coord, total_distance]`` of (k, 3) optical-frame points (m)."""
    pts = np.asarray(camera_points, dtype=float).reshape(-1, 3)
    pid_state = np.empty((pts.shape[0], 3))
    pid_state[:, PID_STATE_X] = pts[:, 1]
    pid_state[:, PID_STATE_Y] = pts[:, 0]
    pid_state[:, PID_STATE_DIST] = np.linalg.norm(pts, axis=1)
    return pid_state


def store_index(targ_LOC: Any, seen_local_xy: Any, tolerance: float = 2.0) -> np.ndarray:
    """store_index (n,) int of thesis 5.1.1: for each targ_LOC row, the PID_state row showing that target, or -1.

    ``targ_LOC``: (n, 2) memory (``[0, 0]`` = empty row, always -1). ``seen_local_xy``: (k, 2) local x, y of the
    targets seen now, in PID_state row order (the first output of :func:`targets_local_from_cloud`). A seen target
    is associated with the targ_LOC row of minimum difference in both x and y
    (:func:`drone_ml_main.memory.allocation.xy_difference`) if that difference is under ``tolerance`` (default
    targ_LOC_toll); the association is one-to-one, closest pairs first.
    """
    loc = np.asarray(targ_LOC, dtype=float).reshape(-1, 2)
    seen = np.asarray(seen_local_xy, dtype=float).reshape(-1, 2)
    index = np.full(loc.shape[0], -1, dtype=int)
    filled_rows = np.flatnonzero(~free_mask(loc, TARG_LOC_EMPTY))
    if filled_rows.size == 0 or seen.shape[0] == 0:
        return index
    diff = xy_difference_matrix(loc[filled_rows], seen)
    for r, c in greedy_pairs(diff, tolerance):
        index[filled_rows[r]] = c
    return index
