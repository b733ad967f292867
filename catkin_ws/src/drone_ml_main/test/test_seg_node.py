"""Live segmentation node (nodes.test_segmentation_model) without a ROS master: latest-frame-wins buffer, messages."""
import copy
import threading
import time
from typing import List

import numpy as np
import pytest
import rospy
import torch
from sensor_msgs.msg import Image

from drone_ml_main.nodes.test_segmentation_model import LatestFrameBuffer, segment_message
from drone_ml_main.segmentation.unet import (INPUT_HEIGHT, INPUT_WIDTH, UNet, predict_mask, prepare_for_inference,
                                             preprocess)
from uav_common.sensor_messages import bgr_image, image_to_bgr


def test_newest_item_wins_and_drops_are_counted() -> None:
    buffer: LatestFrameBuffer[int] = LatestFrameBuffer()
    assert buffer.take(timeout=0.0) is None
    assert buffer.put(1) is False
    assert buffer.put(2) is True  # 1 was never taken: dropped
    assert buffer.put(3) is True
    assert buffer.take(timeout=0.0) == 3
    assert buffer.take(timeout=0.01) is None  # taken items are gone: nothing is processed twice
    assert (buffer.received, buffer.dropped) == (3, 2)
    buffer.put(4)
    assert buffer.take() == 4
    assert (buffer.received, buffer.dropped) == (4, 2)


def test_slow_consumer_never_falls_behind() -> None:
    """A 10 Hz-like producer and a consumer 3 x slower: the consumer always gets the newest frame, never a backlog."""
    buffer: LatestFrameBuffer[int] = LatestFrameBuffer()
    lock = threading.Lock()  # makes "take" and "what was the newest frame then" one observation
    taken: List[int] = []
    lag: List[int] = []
    newest = [-1]

    def consume() -> None:
        while True:
            with lock:
                item = buffer.take(timeout=0.0)
                if item is not None:
                    lag.append(newest[0] - item)  # newer frames that existed when this one was taken
            if item is None:
                if buffer.closed:
                    return
                time.sleep(0.0005)
                continue
            taken.append(item)
            time.sleep(0.006)  # "inference"

    worker = threading.Thread(target=consume)
    worker.start()
    for n in range(60):
        with lock:
            newest[0] = n
            buffer.put(n)
        time.sleep(0.002)
    buffer.close()
    worker.join(timeout=5.0)
    assert not worker.is_alive()
    assert taken == sorted(taken) and len(set(taken)) == len(taken)  # in order, none twice
    assert taken[-1] == 59  # the last frame is processed
    assert max(lag) == 0  # every frame taken was the newest at that moment
    assert buffer.dropped > 0 and len(taken) + buffer.dropped == 60  # every frame processed or counted


def test_close_wakes_a_waiting_consumer() -> None:
    buffer: LatestFrameBuffer[str] = LatestFrameBuffer()
    results: List[object] = []
    worker = threading.Thread(target=lambda: results.append(buffer.take()))
    worker.start()
    time.sleep(0.05)
    buffer.close()
    worker.join(timeout=2.0)
    assert not worker.is_alive() and results == [None] and buffer.closed


@pytest.fixture(scope="module")
def model() -> UNet:
    torch.manual_seed(0)
    return prepare_for_inference(UNet(base_channels=2))


def test_segment_message_keeps_the_header(model: UNet) -> None:
    bgr = np.random.default_rng(0).integers(0, 256, (INPUT_HEIGHT, INPUT_WIDTH, 3), dtype=np.uint8)
    msg = bgr_image(bgr, 0.0, frame_id="depth_camera_frontal_optical")
    msg.header.stamp = rospy.Time(12, 345)
    msg.header.seq = 7
    mask_msg, contour_msg = segment_message(model, msg)
    for out in (mask_msg, contour_msg):
        assert out.header.stamp == rospy.Time(12, 345) and out.header.seq == 7
        assert out.header.frame_id == "depth_camera_frontal_optical"
        assert (out.height, out.width) == (INPUT_HEIGHT, INPUT_WIDTH)
    assert mask_msg.encoding == "mono8" and mask_msg.step == INPUT_WIDTH
    mask = np.frombuffer(mask_msg.data, dtype=np.uint8).reshape(INPUT_HEIGHT, INPUT_WIDTH)
    np.testing.assert_array_equal(mask, predict_mask(model, bgr))
    assert contour_msg.encoding == "bgr8" and image_to_bgr(contour_msg).shape == bgr.shape


def test_channels_last_gives_the_same_mask() -> None:
    torch.manual_seed(1)
    plain = UNet(base_channels=2).eval()
    fast = prepare_for_inference(copy.deepcopy(plain))
    bgr = np.random.default_rng(1).integers(0, 256, (INPUT_HEIGHT, INPUT_WIDTH, 3), dtype=np.uint8)
    assert np.abs(predict_mask(plain, bgr).astype(int) - predict_mask(fast, bgr).astype(int)).max() <= 1


def test_frozen_graph_gives_the_eager_networks_probabilities_bit_for_bit() -> None:
    torch.manual_seed(2)
    eager = UNet(base_channels=3).eval().to(memory_format=torch.channels_last)
    frozen = prepare_for_inference(copy.deepcopy(eager))
    rng = np.random.default_rng(2)
    for height, width in ((INPUT_HEIGHT, INPUT_WIDTH), (64, 48), (INPUT_HEIGHT, INPUT_WIDTH)):
        x = preprocess(rng.integers(0, 256, (height, width, 3), dtype=np.uint8))
        with torch.inference_mode():
            assert torch.equal(frozen(x), eager(x)), (height, width)
    assert sorted(frozen._graphs) == [(1, 3, 64, 48), (1, 3, INPUT_HEIGHT, INPUT_WIDTH)]  # one trace per shape
    assert (frozen.base_channels, frozen.max_channels) == (3, 24)
    with pytest.raises(ValueError, match="multiples of 8"):
        frozen(torch.zeros(1, 3, 60, 48))


def test_segment_message_rejects_other_encodings(model: UNet) -> None:
    msg = Image(height=INPUT_HEIGHT, width=INPUT_WIDTH, encoding="mono8", step=INPUT_WIDTH,
                data=bytes(INPUT_HEIGHT * INPUT_WIDTH))
    with pytest.raises(ValueError, match="encoding"):
        segment_message(model, msg)
