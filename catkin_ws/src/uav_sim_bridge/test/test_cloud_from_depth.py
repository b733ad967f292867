"""A subscriber of the depth image and camera_info rebuilds the simulator's organised cloud bit for bit
(uav_common.pinhole), for both cameras, NaN returns included."""
import numpy as np
import pytest

from uav_common import pinhole
from uav_common.sensor_messages import cloud_to_array, depth_image, organised_cloud
from uav_sim_bridge.cameras import DOWNWARD, FRONTAL, intrinsics, organised_point_cloud
from uav_sim_bridge.ros_messages import camera_info


@pytest.mark.parametrize("spec", [FRONTAL, DOWNWARD], ids=lambda s: s.name)
def test_depth_and_camera_info_give_the_published_cloud_bit_for_bit(spec) -> None:
    rng = np.random.default_rng(3)
    depth = rng.uniform(0.05, 40.0, (spec.height, spec.width)).astype(np.float32)
    depth[rng.random(depth.shape) < 0.2] = np.nan  # sky
    published = cloud_to_array(organised_cloud(organised_point_cloud(depth, spec), 1.0, spec.name))
    info = camera_info(spec, 1.0, spec.name)
    assert pinhole.intrinsics_from_k(info.K) == intrinsics(spec)
    received = np.frombuffer(depth_image(depth, 1.0, spec.name).data, dtype="<f4").reshape(spec.height, spec.width)
    rebuilt = pinhole.organised_points(received, pinhole.intrinsics_from_k(info.K))
    assert rebuilt.tobytes() == published.tobytes()


def test_a_depth_image_reads_back_as_it_was_written_and_bad_ones_are_refused() -> None:
    from uav_common.sensor_messages import image_to_depth

    depth = np.arange(12, dtype=np.float32).reshape(3, 4)
    depth[1, 1] = np.nan
    back = image_to_depth(depth_image(depth, 1.0, "cam"))
    assert back.dtype == np.float32 and back.tobytes() == depth.tobytes()
    msg = depth_image(depth, 1.0, "cam")
    msg.encoding = "16UC1"
    with pytest.raises(ValueError, match="expected 32FC1"):
        image_to_depth(msg)
    msg = depth_image(depth, 1.0, "cam")
    msg.data = msg.data[:20]
    with pytest.raises(ValueError):
        image_to_depth(msg)
