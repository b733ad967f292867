"""Node ``take_snapshots`` (scripts/take_snapshots.py): frontal camera snapshots for the segmentation data set
(thesis 3.2: image0.png, image1.png, ..., which the thesis kept in segmentation_model/samples/images).

Each request saves the latest frame as imageN.png with N one past the highest existing index, so an existing
image is never overwritten (the file is created exclusively).

Parameters:
    ~images_dir (str, default $ROS_HOME/drone_ml_main/snapshots, i.e. ~/.ros/drone_ml_main/snapshots): output
        folder, created if missing (``~`` is expanded). Not under the package: an installed package's share folder
        is read-only, and snapshots are the user's data.
    ~read_terminal (bool, default: true when stdin is a terminal): also take a snapshot on every Enter.

Subscribed topics:
    /depth_camera_frontal/rgb/image_raw (sensor_msgs/Image, bgr8 or rgb8): frontal camera frames.
    /take_snapshot (std_msgs/Empty): snapshot request.
"""
from __future__ import annotations

import os
import re
import sys
import threading
from pathlib import Path
from typing import Optional, Union

import cv2
import numpy as np
import rospkg
import rospy
from sensor_msgs.msg import Image
from std_msgs.msg import Empty

from drone_ml_main import protocol
from drone_ml_main.params import PACKAGE_NAME
from uav_common.sensor_messages import image_to_bgr


PathLike = Union[str, os.PathLike]

REQUEST_TOPIC = "/take_snapshot"
_IMAGE_NAME = re.compile(r"^image(\d+)\.png$")


def default_images_dir() -> Path:
    """$ROS_HOME/drone_ml_main/snapshots (ROS_HOME defaults to ~/.ros), where ROS keeps a user's run data."""
    return Path(rospkg.get_ros_home()) / PACKAGE_NAME / "snapshots"


def images_dir_param(value: Optional[str]) -> Path:
    """The output folder from the ``~images_dir`` value: ``~`` expanded, the default when unset or empty.

    :param value: the parameter's value, or None when it is not set.
    """
    return Path(os.path.expanduser(value)) if value else default_images_dir()


def next_free_index(directory: PathLike) -> int:
    """One past the highest N of the imageN.png files in ``directory`` (0 when there is none or no folder)."""
    path = Path(directory)
    if not path.is_dir():
        return 0
    indices = [int(m.group(1)) for m in (_IMAGE_NAME.match(p.name) for p in path.iterdir()) if m]
    return max(indices) + 1 if indices else 0


def save_snapshot(bgr: np.ndarray, directory: PathLike) -> Path:
    """Write ``bgr`` as the next imageN.png in ``directory`` (created if needed) and return its path.

    The file is opened exclusively, so even a concurrent writer cannot make it overwrite an image.
    """
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    ok, encoded = cv2.imencode(".png", bgr)
    if not ok:
        raise ValueError(f"OpenCV could not encode a {bgr.dtype} {bgr.shape} image as PNG")
    index = next_free_index(folder)
    while True:
        target = folder / f"image{index}.png"
        try:
            with open(target, "xb") as f:
                f.write(encoded.tobytes())
            return target
        except FileExistsError:  # taken since the scan: try the next number
            index += 1


class SnapshotNode:
    """Keeps the latest frontal frame and saves it on request."""

    def __init__(self, images_dir: PathLike) -> None:
        self._images_dir = Path(images_dir)
        self._lock = threading.Lock()
        self._latest: Optional[Image] = None

    @property
    def images_dir(self) -> Path:
        """Output folder."""
        return self._images_dir

    def on_image(self, msg: Image) -> None:
        """Store the latest frame (converted only when a snapshot is taken)."""
        with self._lock:
            self._latest = msg

    def take(self) -> Optional[Path]:
        """Save the latest frame; None (and a warning) when there is none or it cannot be converted."""
        with self._lock:
            msg = self._latest
        if msg is None:
            rospy.logwarn("no frame received on %s yet: snapshot skipped", protocol.FRONTAL_IMAGE_TOPIC)
            return None
        try:
            path = save_snapshot(image_to_bgr(msg), self._images_dir)
        except (ValueError, OSError) as exc:
            rospy.logerr("snapshot failed: %s", exc)
            return None
        rospy.loginfo("saved %s", path)
        return path

    def on_request(self, _msg: Empty) -> None:
        """/take_snapshot callback."""
        self.take()

    def read_terminal(self) -> None:
        """Take a snapshot on every Enter until stdin closes or ROS shuts down (runs on its own thread)."""
        for _line in sys.stdin:
            if rospy.is_shutdown():
                return
            self.take()


def main() -> None:
    """Start the ``take_snapshots`` node."""
    rospy.init_node("take_snapshots")
    node = SnapshotNode(images_dir_param(rospy.get_param("~images_dir", None)))
    rospy.Subscriber(protocol.FRONTAL_IMAGE_TOPIC, Image, node.on_image, queue_size=1, buff_size=2 ** 24)
    rospy.Subscriber(REQUEST_TOPIC, Empty, node.on_request, queue_size=10)
    if rospy.get_param("~read_terminal", sys.stdin is not None and sys.stdin.isatty()):
        threading.Thread(target=node.read_terminal, name="snapshot-terminal", daemon=True).start()
        rospy.loginfo("press Enter (or publish on %s) to save a snapshot in %s", REQUEST_TOPIC, node.images_dir)
    else:
        rospy.loginfo("publish on %s to save a snapshot in %s", REQUEST_TOPIC, node.images_dir)
    rospy.spin()
