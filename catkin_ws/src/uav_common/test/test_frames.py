"""Frame conventions: REP-103/105 ENU/FLU on the ROS side, NED/FRD on the PX4 side, camera optical frames."""
import math
import random

import pytest

from uav_common import frames


DEG = math.pi / 180.0


def close(a, b, tol=1e-9):
    return all(abs(x - y) <= tol for x, y in zip(a, b))


def test_euler_round_trip_random_attitudes() -> None:
    rng = random.Random(3)
    for _ in range(200):
        e = (rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi))
        assert close(frames.euler_from_quat(frames.quat_from_euler(*e)), e, 1e-9)


def test_yaw_90_maps_body_forward_to_north() -> None:
    q = frames.quat_from_euler(0.0, 0.0, 90 * DEG)
    assert close(frames.rotate(q, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0), 1e-12)
    assert close(frames.rotate_inverse(q, (0.0, 1.0, 0.0)), (1.0, 0.0, 0.0), 1e-12)


def test_positive_pitch_is_nose_down_in_flu() -> None:
    q = frames.quat_from_euler(0.0, 30 * DEG, 0.0)
    forward = frames.rotate(q, (1.0, 0.0, 0.0))
    assert forward[2] < 0.0 and forward[0] > 0.0


def test_enu_ned_swap_is_an_involution() -> None:
    v = (1.0, 2.0, 3.0)
    assert frames.enu_to_ned(v) == (2.0, 1.0, -3.0)
    assert frames.ned_to_enu(frames.enu_to_ned(v)) == v
    assert frames.frd_to_flu(frames.flu_to_frd(v)) == v


@pytest.mark.parametrize("yaw_enu_deg,yaw_ned_deg", [(0, 90), (90, 0), (180, -90), (-90, 180)])
def test_heading_conversion(yaw_enu_deg: float, yaw_ned_deg: float) -> None:
    got = frames.yaw_enu_to_ned(yaw_enu_deg * DEG)
    assert abs(frames.wrap_pi(got - yaw_ned_deg * DEG)) < 1e-12
    assert abs(frames.wrap_pi(frames.yaw_ned_to_enu(got) - yaw_enu_deg * DEG)) < 1e-12


def test_attitude_enu_flu_to_ned_frd() -> None:
    """Roll keeps its sign (right wing down in both), pitch flips (FLU nose-down vs FRD nose-up), yaw converts."""
    q_ned = frames.quat_enu_flu_to_ned_frd(frames.quat_from_euler(0.1, 0.2, 0.3))
    roll, pitch, yaw = frames.euler_from_quat(q_ned)
    assert roll == pytest.approx(0.1) and pitch == pytest.approx(-0.2)
    assert yaw == pytest.approx(frames.yaw_enu_to_ned(0.3))
    back = frames.quat_ned_frd_to_enu_flu(q_ned)
    assert close(frames.euler_from_quat(back), (0.1, 0.2, 0.3), 1e-9)


def test_camera_mount_optical_axes() -> None:
    """Frontal camera pitched 55 deg down: optical z looks forward-down, x right (-y in FLU), y down-ish."""
    q = frames.camera_mount_quat(55.0)
    z = frames.rotate(q, (0.0, 0.0, 1.0))
    assert close(z, (math.cos(55 * DEG), 0.0, -math.sin(55 * DEG)), 1e-12)
    assert close(frames.rotate(q, (1.0, 0.0, 0.0)), (0.0, -1.0, 0.0), 1e-12)
    down = frames.camera_mount_quat(90.0)
    assert close(frames.rotate(down, (0.0, 0.0, 1.0)), (0.0, 0.0, -1.0), 1e-12)


def test_camera_link_looks_along_its_x_axis_with_z_up() -> None:
    """<camera>_link (REP-103): x along the view (= the optical z), y left (= -optical x), z up-ish."""
    link = frames.camera_link_quat(55.0)
    optical = frames.camera_mount_quat(55.0)
    assert close(frames.rotate(link, (1.0, 0.0, 0.0)), frames.rotate(optical, (0.0, 0.0, 1.0)), 1e-12)
    assert close(frames.rotate(link, (0.0, 1.0, 0.0)), frames.rotate(optical, (-1.0, 0.0, 0.0)), 1e-12)
    assert close(frames.rotate(link, (0.0, 0.0, 1.0)), frames.rotate(optical, (0.0, -1.0, 0.0)), 1e-12)
    assert frames.rotate(link, (0.0, 0.0, 1.0))[2] > 0.5


def test_heading_frame_round_trip() -> None:
    v = frames.heading_frame_to_enu((2.0, 0.0, 0.5), 90 * DEG)
    assert close(v, (0.0, 2.0, 0.5), 1e-12)
    assert close(frames.enu_to_heading_frame(v, 90 * DEG), (2.0, 0.0, 0.5), 1e-12)


def test_geodetic_round_trip_and_scale() -> None:
    lat0, lon0, alt0 = 47.397742, 8.545594, 488.0
    lat, lon, alt = frames.geodetic_from_enu((100.0, -50.0, 3.0), lat0, lon0, alt0)
    assert lat < lat0 and lon > lon0 and alt == pytest.approx(491.0)
    assert close(frames.enu_from_geodetic(lat, lon, alt, lat0, lon0, alt0), (100.0, -50.0, 3.0), 1e-6)
    # one degree of latitude is about 111.2 km there
    _, n, _ = frames.enu_from_geodetic(lat0 + 1e-3, lon0, alt0, lat0, lon0, alt0)
    assert n == pytest.approx(111.2, rel=0.01 / 111.2 * 1000)


def test_bad_quaternion_is_refused() -> None:
    with pytest.raises(ValueError):
        frames.quat_normalize((0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        frames.quat_normalize((math.nan, 0.0, 0.0, 1.0))


def test_transform_points_is_transform_point_bit_for_bit() -> None:
    """The vectorised form (perception transforms hundreds of cloud points per frame) changes no digit."""
    import numpy as np

    rng = np.random.default_rng(7)
    for trial in range(50):
        q = frames.quat_normalize(tuple(rng.normal(size=4)))
        t = tuple(rng.normal(size=3) * 10.0)
        pts = (rng.normal(size=(int(rng.integers(0, 40)), 3)) * 5.0).astype(np.float32 if trial % 2 else np.float64)
        expected = np.array([frames.transform_point(t, q, (float(p[0]), float(p[1]), float(p[2]))) for p in pts])
        assert np.array_equal(frames.transform_points(t, q, pts), expected.reshape(-1, 3))


def test_local_origin_is_on_the_ground_below_the_spawn_point_relative_to_the_world_origins() -> None:
    assert frames.local_origin(3.0, -2.0, 0.25, 0.75) == (3.0, -2.0, -0.5)
    assert frames.local_origin(0, 0, 0.4, 0.4) == (0.0, 0.0, 0.0)  # the default spawn: map is the world


def test_world_and_local_frame_conversions_are_inverse_translations() -> None:
    origin = (3.0, -2.0, -0.0565)
    local = (1.5, 2.5, 4.0)
    world = frames.world_from_local(local, origin)
    assert close(world, (4.5, 0.5, 3.9435))
    assert close(frames.local_from_world(world, origin), local)
    assert frames.world_from_local(local, (0.0, 0.0, 0.0)) == local


def test_relative_pose_inverts_transform_point() -> None:
    rng = random.Random(11)
    for _ in range(100):
        frame_q = frames.quat_from_euler(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3))
        q = frames.quat_from_euler(rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3))
        frame_p = tuple(rng.uniform(-50, 50) for _ in range(3))
        p = tuple(rng.uniform(-50, 50) for _ in range(3))
        rel_p, rel_q = frames.relative_pose(frame_p, frame_q, p, q)
        assert close(frames.transform_point(frame_p, frame_q, rel_p), p, 1e-9)
        assert close(frames.quat_multiply(frame_q, rel_q), q, 1e-12)


def test_relative_velocity_is_in_the_moving_frames_axes() -> None:
    yaw_90 = frames.quat_from_euler(0.0, 0.0, math.pi / 2.0)  # the frame's x points north
    v = frames.relative_velocity(yaw_90, (1.0, 0.0, 0.0), (1.0, 2.0, 0.5))  # 2 m/s north faster than the frame
    assert close(v, (2.0, 0.0, 0.5))
