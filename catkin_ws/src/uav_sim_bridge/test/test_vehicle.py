"""Unit tests for the Iris model (vehicle.py) and the reference rigid-body plant (dynamics.py). No ROS."""
from __future__ import annotations

import dataclasses
import math
import random

import pytest

from uav_common.frames import quat_from_euler, yaw_of
from uav_sim_bridge.dynamics import RigidBodyQuad
from uav_sim_bridge.vehicle import (GRAVITY, IRIS, IrisParams, Mixer, MotorModel, linear_drag_body, rotor_thrusts,
                                    rotor_wrench)


DT = 1.0 / 240.0


def test_iris_parameters_match_the_px4_model() -> None:
    p = IrisParams()
    assert p.mass == 1.5
    assert p.inertia == (0.029125, 0.029125, 0.055225)
    assert p.body_size == (0.47, 0.47, 0.11)
    assert p.rotor_positions == ((0.13, -0.22), (-0.13, 0.20), (0.13, 0.22), (-0.13, -0.20))
    assert p.rotor_directions == (1, 1, -1, -1)  # front-right and rear-left counter-clockwise, as the PX4 Iris
    assert p.thrust_coefficient == 5.84e-06
    assert p.max_rotor_speed == 1100.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.mass = 2.0  # type: ignore[misc]


def test_hover_thrust_balances_weight_without_torque() -> None:
    w = IRIS.hover_rotor_speed
    force, torque = rotor_wrench((w, w, w, w))
    assert force[0] == 0.0 and force[1] == 0.0
    assert force[2] == pytest.approx(IRIS.mass * GRAVITY, rel=1e-9)
    assert torque == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    # The Iris can lift roughly twice its weight.
    assert 1.8 < IRIS.max_total_thrust / (IRIS.mass * GRAVITY) < 2.0
    assert sum(rotor_thrusts((w, w, w, w))) == pytest.approx(force[2])


def test_torque_signs_follow_flu_and_spin_directions() -> None:
    w = IRIS.hover_rotor_speed
    d = 50.0
    # Clockwise pair (front-left, rear-right) faster: the drag reaction yaws the body counter-clockwise.
    _, tq = rotor_wrench((w, w, w + d, w + d))
    assert tq[2] > 0.0
    # Left rotors (y > 0) faster: positive roll about +x (left side up).
    _, tq = rotor_wrench((w, w + d, w + d, w))
    assert tq[0] > 0.0
    # Front rotors faster: nose up, a negative moment about +y (FLU).
    _, tq = rotor_wrench((w + d, w, w + d, w))
    assert tq[1] < 0.0
    # Yaw moment magnitude is 0.06 m per newton of thrust difference.
    _, tq = rotor_wrench((0.0, 0.0, w, 0.0))
    assert tq[2] == pytest.approx(0.06 * IRIS.thrust_coefficient * w * w)


def test_mixer_round_trip_reproduces_the_wrench() -> None:
    mixer = Mixer()
    rng = random.Random(7)
    for _ in range(200):
        thrust = rng.uniform(8.0, 20.0)
        tx, ty, tz = rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.05, 0.05)
        omegas = mixer.mix(thrust, tx, ty, tz)
        assert not mixer.saturated
        force, torque = rotor_wrench(omegas)
        assert force[2] == pytest.approx(thrust, rel=1e-9)
        assert torque == pytest.approx((tx, ty, tz), abs=1e-9)


def test_mixer_keeps_thrust_and_roll_pitch_before_yaw() -> None:
    mixer = Mixer()
    thrust, tx, ty = IRIS.mass * GRAVITY, 0.2, -0.1
    omegas = mixer.mix(thrust, tx, ty, 5.0)  # far more yaw than the rotors can give
    assert mixer.saturated
    force, torque = rotor_wrench(omegas)
    assert force[2] == pytest.approx(thrust, rel=1e-6)
    assert torque[0] == pytest.approx(tx, abs=1e-6)
    assert torque[1] == pytest.approx(ty, abs=1e-6)
    assert 0.0 < torque[2] < 5.0  # reduced, same sign
    for w in omegas:
        assert IRIS.idle_rotor_speed - 1e-6 <= w <= IRIS.max_rotor_speed + 1e-6


def test_mixer_saturates_inside_rotor_limits() -> None:
    mixer = Mixer()
    for thrust, tx, ty, tz in ((40.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (15.0, 3.0, 0.0, 0.0),
                               (27.0, 0.5, 0.5, 0.1), (1.0, -0.4, 0.2, -0.1)):
        omegas = mixer.mix(thrust, tx, ty, tz)
        for w in omegas:
            assert IRIS.idle_rotor_speed - 1e-6 <= w <= IRIS.max_rotor_speed + 1e-6
    # A roll demand beyond the rotors' reach keeps its sign at full authority.
    _, torque = rotor_wrench(mixer.mix(15.0, 3.0, 0.0, 0.0))
    assert torque[0] > 0.5
    # More thrust than available: all rotors at maximum.
    assert mixer.mix(40.0, 0.0, 0.0, 0.0) == pytest.approx((IRIS.max_rotor_speed,) * 4)


def test_motor_model_first_order_lag_and_clamp() -> None:
    motor = MotorModel()
    tau = IRIS.motor_time_constant
    n = int(round(tau / 0.0005))
    for _ in range(n):
        motor.step((1000.0, 1000.0, 1000.0, 1000.0), 0.0005)
    assert motor.speeds[0] == pytest.approx(1000.0 * (1.0 - math.exp(-1.0)), rel=1e-3)
    for _ in range(2000):
        motor.step((5000.0, -10.0, 500.0, 0.0), DT)
    assert motor.speeds == pytest.approx((IRIS.max_rotor_speed, 0.0, 500.0, 0.0))


def test_linear_drag_opposes_body_velocity() -> None:
    f = linear_drag_body((2.0, -1.0, 0.5))
    cx, cy, cz = IRIS.linear_drag
    assert f == pytest.approx((-2.0 * cx, 1.0 * cy, -0.5 * cz))


def test_quad_hovers_at_hover_speed() -> None:
    quad = RigidBodyQuad(position=(0.0, 0.0, 5.0))
    quad.motors.reset((IRIS.hover_rotor_speed,) * 4)
    w = (IRIS.hover_rotor_speed,) * 4
    for _ in range(480):
        quad.step(DT, w)
    assert quad.position == pytest.approx((0.0, 0.0, 5.0), abs=1e-6)
    assert quad.angular_velocity == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_quad_free_fall_lands_and_sits_level() -> None:
    quad = RigidBodyQuad(position=(0.0, 0.0, 3.0))
    quad.step(DT, (0.0, 0.0, 0.0, 0.0))
    assert (quad.velocity[2] / DT) == pytest.approx(-GRAVITY, rel=1e-6)
    for _ in range(480):
        quad.step(DT, (0.0, 0.0, 0.0, 0.0))
    assert quad.in_contact
    assert quad.position[2] == pytest.approx(IRIS.rest_height)
    assert quad.velocity == (0.0, 0.0, 0.0)


def test_quad_on_callable_ground_rests_at_terrain_height() -> None:
    quad = RigidBodyQuad(ground=lambda x, y: 1.0 + 0.1 * x, position=(2.0, 0.0, 3.0), yaw=0.7)
    for _ in range(720):
        quad.step(DT, (IRIS.idle_rotor_speed,) * 4)  # idle thrust is far below the weight
    assert quad.position[2] == pytest.approx(1.2 + IRIS.rest_height)
    assert yaw_of(quad.orientation) == pytest.approx(0.7)
    assert quad.ground_height_here() == pytest.approx(1.2)


def test_quad_yaws_counter_clockwise_with_clockwise_rotors_faster() -> None:
    quad = RigidBodyQuad(position=(0.0, 0.0, 5.0))
    w = IRIS.hover_rotor_speed
    cmd = (w - 20.0, w - 20.0, w + 20.0, w + 20.0)
    for _ in range(120):
        quad.step(DT, cmd)
    assert quad.angular_velocity[2] > 0.1
    assert yaw_of(quad.orientation) > 0.0


def test_quad_drag_and_tilt_accelerate_along_the_tilt() -> None:
    quad = RigidBodyQuad(position=(0.0, 0.0, 50.0))
    quad.orientation = quat_from_euler(0.0, 0.2, 0.0)  # nose down: thrust has a +x component
    w = IRIS.hover_rotor_speed
    quad.motors.reset((w,) * 4)
    for _ in range(240):
        quad.step(DT, (w,) * 4)
    assert quad.velocity[0] > 1.0


def test_quad_is_deterministic() -> None:
    def run() -> tuple:
        quad = RigidBodyQuad(position=(0.0, 0.0, 1.0))
        rng = random.Random(3)
        for _ in range(500):
            quad.step(DT, tuple(rng.uniform(700.0, 900.0) for _ in range(4)))
        return quad.position + quad.velocity + quad.orientation + quad.angular_velocity

    assert run() == run()
