"""The camera images of a mission bag at given moments: what the UAV saw at figure 6.10's snapshots.

A bag holds them when the mission was recorded with images (`make mission RECORD_IMAGES=1`, mission.launch's
``record_images``): the frontal rgb image, the U-Net mask (prediction_img, mono8 0/1) and the contour image
(contour_img, thesis 4.1.3), all stamped with the frontal frame's time. At each moment the last image of each kind
stamped at or before it is taken (no image of a kind before it: none of that kind).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import cv2
import numpy as np

from drone_ml_main.names import mission_namespace, resolve_in
from drone_ml_main.protocol import CONTOUR_TOPIC, FRONTAL_IMAGE_TOPIC, PREDICTION_TOPIC
from uav_common.sensor_messages import image_to_bgr, image_to_mono8


IMAGE_KINDS: Dict[str, str] = {"rgb": FRONTAL_IMAGE_TOPIC, "mask": PREDICTION_TOPIC, "contour": CONTOUR_TOPIC}
"""kind -> its topic, relative to the mission's namespace."""


def image_topics(ns: str = "") -> Dict[str, str]:
    """kind -> the topic of a mission flown in namespace ``ns`` ("" the root), as mission.launch records it."""
    return {kind: resolve_in(topic, ns) for kind, topic in IMAGE_KINDS.items()}


def image_topics_in(bag: Any) -> Dict[str, str]:
    """The kinds of :data:`IMAGE_KINDS` the open ``bag`` (rosbag.Bag) holds messages of, in the namespace of the
    mission it recorded (:func:`drone_ml_main.names.mission_namespace`; ValueError for a bag of none or several)."""
    held = bag.get_type_and_topic_info().topics
    return {kind: topic for kind, topic in image_topics(mission_namespace(held)).items()
            if topic in held and held[topic].message_count}


def frames_at(bag: Any, times: Sequence[float]) -> Dict[str, List[Optional[Any]]]:
    """For each kind the bag holds, per time (s) the last image message stamped at or before it, or None.

    :param bag: an open rosbag.Bag. :param times: the moments, simulated s.
    """
    topics = image_topics_in(bag)
    best: Dict[str, List[Optional[Any]]] = {kind: [None] * len(times) for kind in topics}
    best_t: Dict[str, List[float]] = {kind: [-np.inf] * len(times) for kind in topics}
    kind_of = {topic: kind for kind, topic in topics.items()}
    if not topics:
        return best
    for topic, msg, _ in bag.read_messages(topics=list(topics.values())):
        kind, stamp = kind_of[topic], msg.header.stamp.to_sec()
        for j, t in enumerate(times):
            if best_t[kind][j] <= stamp <= t:
                best[kind][j], best_t[kind][j] = msg, stamp
    return best


def image_array(kind: str, msg: Any) -> np.ndarray:
    """The image as a uint8 array to save: BGR for rgb and contour, the mask scaled to 0 / 255 (it is 0 / 1)."""
    if kind == "mask":
        mask = image_to_mono8(msg)
        return (mask > 0).astype(np.uint8) * 255
    return image_to_bgr(msg)


def save_frames(bag_path: Any, times: Sequence[float], names: Sequence[str], out_dir: Any) -> List[Path]:
    """Write ``out_dir/<name>_<kind>.png`` for each moment that has an image of that kind; the paths written.

    An older run's images in ``out_dir`` go first; a bag without images writes nothing and leaves no folder.

    :param bag_path: the mission bag. :param times: the moments (s). :param names: one file-name stem per moment.
    :param out_dir: the folder (created when there is something to write).
    """
    import rosbag  # Debian's rosbag; imported here as mission_data.load_bag does

    if len(names) != len(times):
        raise ValueError(f"{len(names)} names for {len(times)} moments")
    out = Path(out_dir)
    for kind in IMAGE_KINDS:
        for old in out.glob(f"*_{kind}.png"):
            old.unlink()
    with rosbag.Bag(str(bag_path)) as bag:
        frames = frames_at(bag, times)
    written: List[Path] = []
    for kind, msgs in frames.items():
        for name, msg in zip(names, msgs):
            if msg is None:
                continue
            out.mkdir(parents=True, exist_ok=True)
            path = out / f"{name}_{kind}.png"
            if not cv2.imwrite(str(path), image_array(kind, msg)):
                raise ValueError(f"cannot write {path}")
            written.append(path)
    if out.is_dir() and not any(out.iterdir()):
        out.rmdir()
    return written
