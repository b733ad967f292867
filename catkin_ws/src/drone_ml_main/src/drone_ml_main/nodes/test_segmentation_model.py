"""Node ``test_segmentation_model`` (scripts/test_segmentation_model.py): live U-Net target segmentation (thesis 3.3.1).

Every frontal camera frame goes through the trained U-Net on the CPU; the mask (probability x 255) and the contoured
image of thesis 4.1.3 are published for rviz, next to the camera image. The node never falls behind the 10 Hz camera:
TestSegm.cam_callback only stores the newest frame (LatestFrameBuffer), and a worker thread segments the newest one
whenever it is free, so a frame that a newer one replaces before the worker takes it is dropped, not queued. Drops
are counted, published and logged.

Parameters:
    ~model (str, default small): U-Net checkpoint file, or a shipped one's name: small (segmentation_model/model/
        unet_weights.pt) or thesis64 (segmentation.unet.SHIPPED_MODELS; see segmentation.train for retraining).
    ~threads (int, default 1): torch CPU threads for inference (torch.set_num_threads).
    ~threshold (int, 0..255, default 200): mask value from which a pixel is target, for the contoured image.
    ~stats_period (float, s, default 10.0): period of the log line with processed / dropped frames and latency.

Subscribed topics:
    /depth_camera_frontal/rgb/image_raw (sensor_msgs/Image, bgr8 or rgb8, 168 x 112, 10 Hz): frontal camera frames
        (queue_size 1, large buff_size so that a frame is never read in pieces).

Published topics:
    prediction_img (sensor_msgs/Image, mono8): the U-Net mask, target probability x 255 per pixel, with the header of
        the camera frame it was computed from.
    contour_img (sensor_msgs/Image, bgr8): that frame with the target borders (green) and centroids (red), same
        header.
    ~dropped_frames (std_msgs/UInt32): frames dropped so far (replaced by a newer frame before being segmented),
        published after every segmented frame.
"""
from __future__ import annotations

import threading
import time
from typing import Generic, Optional, Tuple, TypeVar

import numpy as np
import rospy
import torch
from sensor_msgs.msg import Image
from std_msgs.msg import UInt32
from torch import nn

from drone_ml_main import protocol
from drone_ml_main.perception.mask_analysis import contour_image
from drone_ml_main.segmentation.unet import (DEFAULT_MODEL_NAME, INPUT_HEIGHT, INPUT_WIDTH, TARGET_THRESHOLD,
                                             load_inference_model, predict_mask)
from uav_common.sensor_messages import bgr_image, image_to_bgr, mono8_image


# The thesis named this node test_segmentation_model; it is a node, not a test module: pytest must not collect it
# (nor its TestSegm class, the thesis's name for the node class).
__test__ = False

DROPPED_TOPIC = "~dropped_frames"
#: Subscriber buffer (bytes): far above one 168 x 112 bgr8 frame (56 kB), so rospy never splits a read.
BUFF_SIZE = 2 ** 24

T = TypeVar("T")


class LatestFrameBuffer(Generic[T]):
    """A one-slot mailbox in which the newest item wins.

    ``put`` (producer, e.g. a ROS callback) stores an item and never blocks; an item still in the slot is replaced
    and counted in ``dropped``. ``take`` (consumer) waits for an item and empties the slot. So the consumer always
    gets the newest item and never works through a backlog. Thread-safe.
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._item: Optional[T] = None
        self._full = False
        self._closed = False
        self.received = 0
        self.dropped = 0

    def put(self, item: T) -> bool:
        """Store ``item`` as the newest; True when it replaced one that was never taken (a drop)."""
        with self._cond:
            replaced = self._full
            if replaced:
                self.dropped += 1
            self._item, self._full = item, True
            self.received += 1
            self._cond.notify()
            return replaced

    def take(self, timeout: Optional[float] = None) -> Optional[T]:
        """The newest item, waiting up to ``timeout`` s (None: forever) for one; None on timeout or after close()."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._full or self._closed, timeout):
                return None
            if not self._full:
                return None
            item, self._item, self._full = self._item, None, False
            return item

    def close(self) -> None:
        """Wake every waiting take() (which then returns None unless an item is still in the slot)."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def closed(self) -> bool:
        """Whether close() was called."""
        return self._closed


def segment_message(model: nn.Module, msg: Image, threshold: int = TARGET_THRESHOLD) -> Tuple[Image, Image]:
    """(prediction_img mono8 mask, contour_img bgr8) of one camera Image, both carrying ``msg.header``.

    Raises ValueError for an encoding other than bgr8 / rgb8 or a frame size the U-Net cannot take.
    """
    bgr = image_to_bgr(msg)
    mask = predict_mask(model, bgr)
    contoured = contour_image(bgr, mask, threshold=threshold)
    mask_msg = mono8_image(mask, 0.0, msg.header.frame_id)
    contour_msg = bgr_image(contoured, 0.0, msg.header.frame_id)
    mask_msg.header = msg.header  # the very header of the frame: stamp, frame_id and seq
    contour_msg.header = msg.header
    return mask_msg, contour_msg


class TestSegm:
    """The thesis's TestSegm: camera callback, inference worker and publishers (see the module doc)."""

    def __init__(self, model: nn.Module, threshold: int = TARGET_THRESHOLD, stats_period_s: float = 10.0) -> None:
        self.model = model
        self.threshold = int(threshold)
        self.stats_period_s = float(stats_period_s)
        self.frames: LatestFrameBuffer[Image] = LatestFrameBuffer()
        self.processed = 0
        self._busy_s = 0.0
        self.prediction_pub = rospy.Publisher(protocol.PREDICTION_TOPIC, Image, queue_size=1)
        self.contour_pub = rospy.Publisher(protocol.CONTOUR_TOPIC, Image, queue_size=1)
        self.dropped_pub = rospy.Publisher(DROPPED_TOPIC, UInt32, queue_size=1, latch=True)
        self._worker = threading.Thread(target=self._work, name="segmentation_worker", daemon=True)
        self.subscriber = rospy.Subscriber(protocol.FRONTAL_IMAGE_TOPIC, Image, self.cam_callback, queue_size=1,
                                           buff_size=BUFF_SIZE)

    def cam_callback(self, msg: Image) -> None:
        """Keep the newest frame only; the worker segments it when free (a frame it never took is dropped)."""
        self.frames.put(msg)

    def start(self) -> None:
        """Start the inference worker."""
        self._worker.start()

    def stop(self) -> None:
        """Stop the worker after the frame in progress."""
        self.frames.close()
        self._worker.join(timeout=5.0)

    def _work(self) -> None:
        last_log = time.monotonic()
        while not rospy.is_shutdown() and not self.frames.closed:
            msg = self.frames.take(timeout=0.5)
            if msg is not None:
                start = time.perf_counter()
                try:
                    mask_msg, contour_msg = segment_message(self.model, msg, self.threshold)
                except ValueError as exc:
                    rospy.logerr_throttle(5.0, f"test_segmentation_model: frame skipped: {exc}")
                else:
                    self.prediction_pub.publish(mask_msg)
                    self.contour_pub.publish(contour_msg)
                    self.processed += 1
                    self._busy_s += time.perf_counter() - start
                    self.dropped_pub.publish(UInt32(data=self.frames.dropped))
            now = time.monotonic()
            if now - last_log >= self.stats_period_s:
                last_log = now
                mean_ms = 1000.0 * self._busy_s / self.processed if self.processed else float("nan")
                rospy.loginfo(f"test_segmentation_model: {self.processed} frames segmented "
                              f"({mean_ms:.1f} ms each), {self.frames.dropped} dropped of {self.frames.received}")


def main() -> None:
    """Start the ``test_segmentation_model`` node."""
    rospy.init_node("test_segmentation_model")
    model_path = str(rospy.get_param("~model", DEFAULT_MODEL_NAME))
    threads = int(rospy.get_param("~threads", 1))
    threshold = int(rospy.get_param("~threshold", TARGET_THRESHOLD))
    stats_period = float(rospy.get_param("~stats_period", 10.0))
    if threads < 1 or not 0 <= threshold <= 255 or stats_period <= 0.0:
        rospy.logfatal(f"test_segmentation_model: need ~threads >= 1, 0 <= ~threshold <= 255 and ~stats_period > 0; "
                       f"got {threads}, {threshold}, {stats_period}")
        raise SystemExit(2)
    torch.set_num_threads(threads)
    try:
        model, meta = load_inference_model(model_path)
    except (FileNotFoundError, ValueError) as exc:
        rospy.logfatal(f"test_segmentation_model: {exc}")
        raise SystemExit(1) from exc
    # One untimed pass: the first call allocates the convolution primitives (tens of ms).
    predict_mask(model, np.zeros((INPUT_HEIGHT, INPUT_WIDTH, 3), dtype=np.uint8))
    node = TestSegm(model, threshold, stats_period)
    node.start()
    rospy.loginfo(f"test_segmentation_model: {model_path} (epoch {meta.get('epoch')}, validation IoU "
                  f"{meta.get('val_iou')}), {threads} thread(s); {protocol.FRONTAL_IMAGE_TOPIC} -> "
                  f"{protocol.PREDICTION_TOPIC}, {protocol.CONTOUR_TOPIC}")
    rospy.spin()
    node.stop()
