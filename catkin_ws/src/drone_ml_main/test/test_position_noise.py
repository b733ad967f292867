"""PositionNoise (thesis 6.2.1): N(0, sigma) on local x and y."""
import numpy as np
import pytest
import rospy
from geometry_msgs.msg import PoseStamped

from drone_ml_main.control.drone_state import PositionNoise


def _pose(x, y, z, stamp=12.5):
    pose = PoseStamped()
    pose.header.stamp = rospy.Time.from_sec(stamp)
    pose.header.frame_id = "map"
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
    pose.pose.orientation.w = 1.0
    return pose


def test_sigma_zero_is_exact_passthrough():
    noise = PositionNoise(0.0, seed=3)
    for xyz in [(0.0, 0.0, 0.0), (1.2345678901234, -9.87654321, 3.5), (1e-300, -0.0, 7.0)]:
        assert noise.apply(*xyz, stamp_s=4.2) == xyz
    pose = _pose(1.1, 2.2, 3.3)
    assert noise.apply_to_pose(pose) is pose
    assert noise.at(4.2) == (0.0, 0.0)


def test_statistics_sigma_07():
    sigma = 0.7
    noise = PositionNoise(sigma, seed=42)
    samples = np.array([noise.apply(1.0, -2.0, 3.0, stamp_s=0.004 * k) for k in range(20000)])
    dx, dy = samples[:, 0] - 1.0, samples[:, 1] + 2.0
    for d in (dx, dy):
        assert abs(d.mean()) < 0.02
        assert abs(d.std() - sigma) < 0.03 * sigma
    # x and y draws are independent of each other
    assert abs(np.corrcoef(dx, dy)[0, 1]) < 0.03
    assert np.all(samples[:, 2] == 3.0)


def test_reproducible_per_seed_and_stamp():
    a = PositionNoise(0.7, seed=7)
    b = PositionNoise(0.7, seed=7)
    c = PositionNoise(0.7, seed=8)
    stamps = [0.1 * k for k in range(50)]
    seq_a = [a.at(t) for t in stamps]
    assert seq_a == [b.at(t) for t in reversed(stamps)][::-1]  # the order of the draws does not matter
    assert seq_a != [c.at(t) for t in stamps]
    assert len(set(seq_a)) == len(seq_a)  # every stamp its own draw
    assert a.at(3.000001) != a.at(3.000002)  # keyed to the microsecond


def test_the_draw_is_the_one_of_the_stamp():
    noise = PositionNoise(0.7, seed=3)
    dx, dy = noise.at(12.5)
    rng = np.random.default_rng([3, 12_500_000])
    assert (dx, dy) == tuple(rng.normal(0.0, 0.7, 2))
    noisy = noise.apply_to_pose(_pose(1.0, 2.0, 3.0, stamp=12.5))
    assert (noisy.pose.position.x, noisy.pose.position.y) == (1.0 + dx, 2.0 + dy)


def test_pose_copy_keeps_z_orientation_header():
    noise = PositionNoise(0.5, seed=1)
    pose = _pose(1.0, 2.0, 3.0)
    noisy = noise.apply_to_pose(pose)
    assert noisy is not pose
    assert (pose.pose.position.x, pose.pose.position.y, pose.pose.position.z) == (1.0, 2.0, 3.0)
    assert noisy.pose.position.z == 3.0
    assert noisy.pose.position.x != 1.0 and noisy.pose.position.y != 2.0
    assert noisy.pose.orientation == pose.pose.orientation
    assert noisy.header.frame_id == "map"


@pytest.mark.parametrize("sigma", [-0.1, -1e-12, float("nan"), float("inf")])
def test_invalid_sigma_rejected(sigma):
    with pytest.raises(ValueError, match="sigma"):
        PositionNoise(sigma, seed=0)


@pytest.mark.parametrize("seed", [-1, 1.5])
def test_invalid_seed_rejected(seed):
    with pytest.raises(ValueError, match="seed"):
        PositionNoise(0.5, seed=seed)
