"""numpy arrays <-> sensor_msgs Image and PointCloud2 (no master needed; unit-tested directly).

Built with numpy, not cv_bridge: Debian's cv_bridge is compiled against its own numpy and OpenCV, and the bytes
of a bgr8 image are just the array's buffer. Point clouds are organised (height x width) x/y/z float32, the
layout Gazebo's depth camera plugin and the simulator publish (extra fields after z, such as rgb, are skipped).
"""
from __future__ import annotations

import numpy as np
import rospy
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import Header


_XYZ_FIELDS = [
    PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
    PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
    PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
]


def header(stamp_s: float, frame_id: str) -> Header:
    """A Header stamped with simulated time (s)."""
    return Header(stamp=rospy.Time.from_sec(max(0.0, stamp_s)), frame_id=frame_id)


def bgr_image(bgr: np.ndarray, stamp_s: float, frame_id: str) -> Image:
    """sensor_msgs/Image (bgr8) from an HxWx3 uint8 array."""
    if bgr.dtype != np.uint8 or bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError(f"expected HxWx3 uint8, got {bgr.dtype} {bgr.shape}")
    h, w, _ = bgr.shape
    return Image(header=header(stamp_s, frame_id), height=h, width=w, encoding="bgr8", is_bigendian=0,
                 step=w * 3, data=np.ascontiguousarray(bgr).tobytes())


def image_to_bgr(msg: Image) -> np.ndarray:
    """A bgr8 / rgb8 Image as a new H x W x 3 uint8 BGR array (rows padded to ``step`` bytes are fine, data as bytes
    or as a list of ints); ValueError for other encodings or inconsistent sizes."""
    if msg.encoding not in ("bgr8", "rgb8"):
        raise ValueError(f"unsupported image encoding {msg.encoding!r} (expected bgr8 or rgb8)")
    pixels = _pixels(msg, 3).reshape(int(msg.height), int(msg.width), 3)
    if msg.encoding == "rgb8":
        pixels = pixels[:, :, ::-1]
    return np.ascontiguousarray(pixels)


def image_to_mono8(msg: Image) -> np.ndarray:
    """A mono8 Image (e.g. the U-Net mask) as a new H x W uint8 array; ValueError for other encodings or
    inconsistent sizes (the rules of :func:`image_to_bgr`)."""
    if msg.encoding != "mono8":
        raise ValueError(f"unsupported image encoding {msg.encoding!r} (expected mono8)")
    return np.ascontiguousarray(_pixels(msg, 1))


def image_to_depth(msg: Image) -> np.ndarray:
    """A 32FC1 depth Image (m, NaN = no return; :func:`depth_image` writes them) as a new H x W float32 array;
    ValueError for other encodings or inconsistent sizes (the rules of :func:`image_to_bgr`)."""
    if msg.encoding != "32FC1":
        raise ValueError(f"unsupported depth encoding {msg.encoding!r} (expected 32FC1)")
    rows = _pixels(msg, 4)  # 4 bytes a pixel
    dtype = ">f4" if msg.is_bigendian else "<f4"
    return np.ascontiguousarray(rows).view(dtype).astype(np.float32).reshape(int(msg.height), int(msg.width))


def _pixels(msg: Image, channels: int) -> np.ndarray:
    """(H, W * channels) uint8 bytes of the image's rows, row padding dropped."""
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise ValueError(f"empty image {w} x {h}")
    if step < channels * w:
        raise ValueError(f"image step {step} B is shorter than a {w}-pixel {msg.encoding} row ({channels * w} B)")
    data = msg.data
    buf = (np.frombuffer(data, dtype=np.uint8) if isinstance(data, (bytes, bytearray))
           else np.asarray(data, dtype=np.uint8))
    if buf.size < step * h:
        raise ValueError(f"image data has {buf.size} B, {w} x {h} {msg.encoding} with step {step} needs {step * h}")
    return buf[:step * h].reshape(h, step)[:, :channels * w]


def mono8_image(mask: np.ndarray, stamp_s: float, frame_id: str) -> Image:
    """sensor_msgs/Image (mono8) from an HxW uint8 array."""
    if mask.dtype != np.uint8 or mask.ndim != 2:
        raise ValueError(f"expected HxW uint8, got {mask.dtype} {mask.shape}")
    h, w = mask.shape
    return Image(header=header(stamp_s, frame_id), height=h, width=w, encoding="mono8", is_bigendian=0, step=w,
                 data=np.ascontiguousarray(mask).tobytes())


def depth_image(depth_m: np.ndarray, stamp_s: float, frame_id: str) -> Image:
    """sensor_msgs/Image (32FC1, metres, NaN = no return) from an HxW float array."""
    d = np.ascontiguousarray(depth_m, dtype="<f4")
    h, w = d.shape
    return Image(header=header(stamp_s, frame_id), height=h, width=w, encoding="32FC1", is_bigendian=0, step=w * 4,
                 data=d.tobytes())


def organised_cloud(points: np.ndarray, stamp_s: float, frame_id: str) -> PointCloud2:
    """Organised sensor_msgs/PointCloud2 (x, y, z float32; NaN = no return) from an HxWx3 array."""
    if points.ndim != 3 or points.shape[2] != 3:
        raise ValueError(f"expected HxWx3 points, got {points.shape}")
    h, w, _ = points.shape
    data = np.ascontiguousarray(points, dtype="<f4").tobytes()
    return PointCloud2(header=header(stamp_s, frame_id), height=h, width=w, fields=_XYZ_FIELDS, is_bigendian=False,
                       point_step=12, row_step=12 * w, data=data, is_dense=False)


def cloud_to_array(msg: PointCloud2) -> np.ndarray:
    """HxWx3 float32 array from an organised x/y/z float32 PointCloud2 (as :func:`organised_cloud` writes)."""
    offsets = {f.name: f.offset for f in msg.fields}
    if any(offsets.get(n) != o for n, o in (("x", 0), ("y", 4), ("z", 8))):
        raise ValueError(f"unsupported point layout {offsets}")
    raw = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.row_step)[:, : msg.width * msg.point_step]
    pts = raw.reshape(msg.height, msg.width, msg.point_step)[:, :, :12].copy().view("<f4")
    return pts.reshape(msg.height, msg.width, 3)
