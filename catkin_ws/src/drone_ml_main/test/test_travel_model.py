"""Travel-time model of the fast RL environment: equation, fit on synthetic legs, persistence, prior, CLI."""
import json
import math

import numpy as np
import pytest

from drone_ml_main.rl import travel_model as tm
from drone_ml_main.rl.travel_model import TravelModel


TRUE = TravelModel(t_const_s=3.5, s_per_m=0.55, s_per_rad=1.2)


def _synthetic_legs(model: TravelModel, n: int, noise_s: float, seed: int):
    rng = np.random.default_rng(seed)
    legs = []
    for _ in range(n):
        a = rng.uniform([-2, -10], [22, 15])
        b = rng.uniform([3, -7], [19, 12])
        yaw = rng.uniform(-math.pi, math.pi)
        t = model.leg_time(a, yaw, b) + rng.normal(0.0, noise_s)
        legs.append(((float(a[0]), float(a[1])), float(yaw), (float(b[0]), float(b[1])), float(t)))
    return legs


def test_leg_time_is_settle_plus_distance_over_speed_plus_turn_over_rate():
    # 10 m due north from heading east: 90 deg turn
    assert TRUE.leg_time((0.0, 0.0), 0.0, (0.0, 10.0)) == pytest.approx(3.5 + 0.55 * 10 + 1.2 * math.pi / 2)
    # heading change wraps: from +170 deg to a target at -170 deg is a 20 deg turn
    t = TRUE.leg_time((0.0, 0.0), math.radians(170.0), (-10 * math.cos(math.radians(10)), -10 * math.sin(
        math.radians(10))))
    assert t == pytest.approx(3.5 + 5.5 + 1.2 * math.radians(20.0))
    # zero-length leg: no turn
    assert TRUE.leg_time((1.0, 1.0), 2.0, (1.0, 1.0)) == pytest.approx(3.5)
    assert TRUE.heading_after((0.0, 0.0), 0.3, (0.0, 5.0)) == pytest.approx(math.pi / 2)
    assert TRUE.heading_after((1.0, 1.0), 0.3, (1.0, 1.0)) == 0.3
    assert TRUE.v_cruise_m_s == pytest.approx(1 / 0.55)
    assert TRUE.yaw_rate_eff_deg_s == pytest.approx(math.degrees(1 / 1.2))


def test_vectorised_leg_times_and_tour_time_match_the_scalar_model():
    legs = _synthetic_legs(TRUE, 50, 0.0, 1)
    a = np.array([l[0] for l in legs])
    yaw = np.array([l[1] for l in legs])
    b = np.array([l[2] for l in legs])
    np.testing.assert_allclose(TRUE.leg_times(a, yaw, b), [l[3] for l in legs])
    pts = [(4.0, 0.0), (4.0, 4.0), (0.0, 4.0)]
    expected = (TRUE.leg_time((0, 0), 0.0, pts[0]) + TRUE.leg_time(pts[0], 0.0, pts[1])
                + TRUE.leg_time(pts[1], math.pi / 2, pts[2]))
    assert TRUE.tour_time((0.0, 0.0), 0.0, pts) == pytest.approx(expected)


def test_fit_recovers_known_parameters_from_noisy_legs():
    legs = _synthetic_legs(TRUE, 400, noise_s=0.3, seed=2)
    fitted = tm.fit(legs)
    assert fitted.t_const_s == pytest.approx(3.5, abs=0.15)
    assert fitted.s_per_m == pytest.approx(0.55, abs=0.01)
    assert fitted.s_per_rad == pytest.approx(1.2, abs=0.05)
    stats = fitted.fit_stats
    assert stats is not None and stats.n_legs == 400
    assert stats.rmse_s == pytest.approx(0.3, rel=0.15)
    assert stats.mae_s < stats.rmse_s < stats.max_abs_error_s
    assert stats.r2 > 0.95
    assert stats.cv_rmse_s is not None and stats.cv_rmse_s == pytest.approx(stats.rmse_s, rel=0.1)
    assert "fit of 400" in fitted.source and "not yet fitted" not in fitted.source


def test_fit_keeps_coefficients_non_negative():
    no_turn = TravelModel(t_const_s=2.0, s_per_m=0.5, s_per_rad=0.0)
    fitted = tm.fit(_synthetic_legs(no_turn, 200, noise_s=0.5, seed=3))
    assert fitted.s_per_rad >= 0.0 and fitted.t_const_s >= 0.0 and fitted.s_per_m > 0.0
    assert fitted.s_per_rad < 0.1
    with pytest.raises(ValueError, match="at least 3"):
        tm.fit(_synthetic_legs(TRUE, 2, 0.0, 0))
    with pytest.raises(ValueError):
        tm.fit([((0, 0), 0.0, (1, 1), -1.0)] * 3)


def test_scan_time_and_scan_fit():
    model = tm.prior_model()
    assert model.scan_time_s == pytest.approx(24.0)      # 60 + 120 + 60 deg at yaw_rate_search 10 deg/s
    fitted = tm.fit(_synthetic_legs(TRUE, 20, 0.1, 4), scan_durations_s=[26.0, 28.0, 30.0])
    assert fitted.scan_time_s == pytest.approx(28.0)
    assert fitted.scan_overhead_s == pytest.approx(4.0)
    assert fitted.scan_fit_stats is not None and fitted.scan_fit_stats.n_scans == 3


def test_save_load_round_trip(tmp_path):
    fitted = tm.fit(_synthetic_legs(TRUE, 30, 0.2, 5), scan_durations_s=[37.0])
    path = tm.save(fitted, tmp_path / "model.json")
    assert tm.load(path) == fitted
    prior = tm.prior_model()
    assert tm.load(tm.save(prior, tmp_path / "prior.json")) == prior
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.json", "prior.json"]  # no temp files left
    doc = json.loads(path.read_text())
    with pytest.raises(ValueError, match="format"):
        TravelModel.from_json_dict({**doc, "format": 99})


def test_shipped_model_is_the_controller_prior_until_fitted():
    shipped = tm.load()
    assert shipped.source in (tm.PRIOR_SOURCE,) or shipped.fit_stats is not None
    if shipped.fit_stats is None:
        assert shipped == tm.prior_model()
        assert shipped.v_cruise_m_s == pytest.approx(2.0)  # forward_speed_memory
        assert 2.0 < shipped.t_const_s < 8.0 and 0.3 < shipped.s_per_rad < 2.0


def test_fit_cli_reads_a_jsonl_log_and_overwrites_the_model(tmp_path, capsys):
    log = tmp_path / "legs.jsonl"
    lines = [json.dumps({"from_xy": list(a), "from_yaw": y, "to_xy": list(b), "travel_time_s": t})
             for a, y, b, t in _synthetic_legs(TRUE, 60, 0.2, 6)]
    lines.append(json.dumps({"kind": "scan", "duration_s": 39.0}))
    log.write_text("\n".join(lines) + "\n\n")
    out = tmp_path / "travel_model.json"
    tm.save(tm.prior_model(), out)
    assert tm.main(["fit", "--legs", str(log), "--out", str(out)]) == 0
    fitted = tm.load(out)
    assert fitted.fit_stats is not None and fitted.fit_stats.n_legs == 60
    assert "legs.jsonl" in fitted.source and fitted.scan_time_s == pytest.approx(39.0)
    assert "RMSE" in capsys.readouterr().err
    log.write_text('{"from_xy": [0, 0], "to_xy": [1, 1]}\n')
    with pytest.raises(ValueError, match=r"legs.jsonl:1"):
        tm.read_leg_log(log)
