"""z control of thesis 5.1.2: h_avg from the downward cloud and the p_alt / d_alt controller."""
import math

import numpy as np
import pytest

from drone_ml_main import params
from drone_ml_main.control.altitude_control import AltitudePID, h_avg_from_cloud


def test_h_avg_level_is_the_mean_range():
    z = np.full((10, 10), 3.5)
    z[0, :5] = 3.0
    assert h_avg_from_cloud(z, 0.0, 0.0) == pytest.approx((95 * 3.5 + 5 * 3.0) / 100)


def test_h_avg_tilted_is_corrected_by_cos_roll_cos_pitch():
    roll, pitch = math.radians(10.0), math.radians(-15.0)
    h = 3.2
    z = np.full((10, 10), h / (math.cos(roll) * math.cos(pitch)))  # longer ranges when tilted
    assert h_avg_from_cloud(z, roll, pitch) == pytest.approx(h)


def test_h_avg_ignores_missing_returns_and_none_when_all_missing():
    z = np.full((10, 10), np.nan)
    assert h_avg_from_cloud(z, 0.0, 0.0) is None
    z[3, 3], z[4, 4], z[5, 5] = 3.0, 4.0, np.inf
    assert h_avg_from_cloud(z, 0.0, 0.0) == pytest.approx(3.5)
    cloud = np.zeros((10, 10, 3))
    cloud[..., 2] = 2.0
    assert h_avg_from_cloud(cloud[..., 2], 0.0, 0.0) == pytest.approx(2.0)


def test_too_low_climbs_too_high_descends():
    pid = AltitudePID()
    assert pid.command(3.0, 0.0) == pytest.approx(1.5)  # p_alt * 0.5 m
    assert pid.command(3.2, 0.0) == pytest.approx(0.9)
    assert pid.command(3.8, 0.0) == pytest.approx(-0.9)
    assert pid.command(3.5, 0.0) == 0.0


def test_derivative_term_opposes_the_measured_vz():
    pid = AltitudePID()
    assert pid.command(3.5, 1.0) == pytest.approx(-0.7)
    assert pid.command(3.5, -1.0) == pytest.approx(0.7)
    # Climbing toward the set point already: the d term brakes the climb.
    assert pid.command(3.3, 0.5) < pid.command(3.3, 0.0)


def test_command_is_limited():
    pid = AltitudePID(vz_limit=1.0)
    assert pid.command(0.5, 0.0) == 1.0
    assert pid.command(9.0, 0.0) == -1.0
    with pytest.raises(ValueError):
        pid.command(float("nan"), 0.0)
    with pytest.raises(ValueError):
        AltitudePID(vz_limit=0.0)


def test_from_params_reads_table_5_2():
    pid = AltitudePID.from_params(params.load_params())
    assert (pid.h_avg_des, pid.p_alt, pid.d_alt) == (3.5, 3.0, 0.7)
