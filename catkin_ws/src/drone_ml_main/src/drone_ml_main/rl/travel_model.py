"""Travel-time model of the fast RL environment: how long the UAV takes to fly to a target and to scan.

Leg model (one target reach, thesis 5.1.2 controller): the UAV first yaws toward the target, then accelerates to the
cruise speed, and the visual guidance slows it down until it settles over the target within pos_toll_outer
(0.07 m) and vel_toll_outer (0.07 m/s). Linear in its three coefficients::

    t = t_const_s + s_per_m * d + s_per_rad * |dyaw|

    d     = |to_xy - from_xy| (m), horizontal distance,
    dyaw  = wrap(atan2(to - from) - from_yaw) (rad), the heading change toward the target (0 for d ~ 0),
    t_const_s (s)  = settle time of the visual guidance + the velocity-loop lag (the acceleration term),
    s_per_m (s/m)  = 1 / v_cruise,   s_per_rad (s/rad) = 1 / yaw_rate_eff.

After a leg the UAV is over the target heading along the leg (its yaw is the leg bearing).

Scan (action 101, thesis 6.1.1): the UAV turns right, then left, then back to its heading at yaw_rate_search
(10 deg/s): ``scan_time_s = scan_sweep_deg / scan_yaw_rate_deg_s + scan_overhead_s`` (prior: 60 deg each side,
240 deg, 24 s). The scan is not part of the episode time (it runs before the clock starts).

The constants live in config/travel_model.json. The shipped file is the prior of :func:`prior_model` (derived from
the controller parameters, ``source`` says so); ``python -m drone_ml_main.rl.travel_model fit --legs legs.jsonl``
replaces it by a least-squares fit (non-negative coefficients) of legs logged from the ROS simulation, with the fit
statistics (RMSE, MAE, R^2, 5-fold cross-validated RMSE) stored beside the constants.

Leg log (JSONL, one object per line; yaw in rad, map ENU, 0 = east, counter-clockwise positive)::

    {"from_xy": [x, y], "from_yaw": yaw, "to_xy": [x, y], "travel_time_s": t}
    {"kind": "scan", "duration_s": t}          # optional: measured scan durations
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.params import PACKAGE_DIR


PathLike = Union[str, os.PathLike]
XY = Tuple[float, float]
LegSample = Tuple[Sequence[float], float, Sequence[float], float]
"""(from_xy (m), from_yaw (rad), to_xy (m), travel_time_s (s))."""

DEFAULT_MODEL_PATH: Path = PACKAGE_DIR / "config" / "travel_model.json"
FORMAT_VERSION = 1
PRIOR_SOURCE = "prior from controller parameters, not yet fitted"
MODEL_EQUATION = "t = t_const_s + s_per_m * d + s_per_rad * |dyaw|"
MIN_LEG_DISTANCE_M = 1e-6
"""Below this leg length (m) the bearing is undefined: no heading change, the yaw is kept."""

# Controller facts behind the prior (not thesis table values; see prior_model).
HOVER_CAMERA_DISTANCE_M = 2.8
"""m, frontal-camera-to-target distance at the hover point (camera 55 deg down; see drone_ml_main.control.guidance)."""
VELOCITY_LOOP_GAIN = 1.8
"""1/s, horizontal velocity P gain of the bridge's PX4-like controller (MPC_XY_VEL_P_ACC)."""
SCAN_AMPLITUDE_DEG = 60.0
"""deg, how far the 101 scan turns to each side (actuate_RL_choice's ~scan_amplitude_deg default)."""


@dataclass(frozen=True)
class FitStats:
    """Goodness of a leg fit: errors in s over ``n_legs`` logged legs (in-sample) and 5-fold cross-validated."""

    n_legs: int
    rmse_s: float
    mae_s: float
    r2: float
    max_abs_error_s: float
    cv_rmse_s: Optional[float]


@dataclass(frozen=True)
class ScanFitStats:
    """Scan durations used for the scan overhead: count, mean and RMSE about the model (s)."""

    n_scans: int
    mean_duration_s: float
    rmse_s: float


@dataclass(frozen=True)
class TravelModel:
    """Leg and scan durations (s). See the module docstring for the equation and units."""

    t_const_s: float
    s_per_m: float
    s_per_rad: float
    scan_sweep_deg: float = 360.0
    scan_yaw_rate_deg_s: float = 10.0
    scan_overhead_s: float = 0.0
    source: str = PRIOR_SOURCE
    fit_stats: Optional[FitStats] = None
    scan_fit_stats: Optional[ScanFitStats] = None
    notes: Dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("t_const_s", "s_per_m", "s_per_rad", "scan_sweep_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"TravelModel.{name} must be finite and >= 0, got {value}")
        if not self.scan_yaw_rate_deg_s > 0.0:
            raise ValueError(f"scan_yaw_rate_deg_s must be > 0, got {self.scan_yaw_rate_deg_s}")

    # --- derived quantities ---------------------------------------------------------------------------------

    @property
    def v_cruise_m_s(self) -> float:
        """Effective cruise speed 1 / s_per_m (m/s; inf when distance costs nothing)."""
        return math.inf if self.s_per_m == 0.0 else 1.0 / self.s_per_m

    @property
    def yaw_rate_eff_deg_s(self) -> float:
        """Effective yaw rate 1 / s_per_rad (deg/s; inf when turning costs nothing)."""
        return math.inf if self.s_per_rad == 0.0 else math.degrees(1.0 / self.s_per_rad)

    @property
    def scan_time_s(self) -> float:
        """Duration of the 101 scan (s): sweep / yaw_rate_search + overhead, never negative."""
        return max(0.0, self.scan_sweep_deg / self.scan_yaw_rate_deg_s + self.scan_overhead_s)

    # --- legs ----------------------------------------------------------------------------------------------

    def leg_time(self, from_xy: Sequence[float], from_yaw: float, to_xy: Sequence[float]) -> float:
        """Seconds to fly from ``from_xy`` (m) heading ``from_yaw`` (rad) to a target at ``to_xy`` (m)."""
        dx, dy = float(to_xy[0]) - float(from_xy[0]), float(to_xy[1]) - float(from_xy[1])
        d = math.hypot(dx, dy)
        dyaw = abs(_wrap(math.atan2(dy, dx) - float(from_yaw))) if d > MIN_LEG_DISTANCE_M else 0.0
        return self.t_const_s + self.s_per_m * d + self.s_per_rad * dyaw

    def leg_times(self, from_xy: Any, from_yaw: Any, to_xy: Any) -> np.ndarray:
        """Vectorised :meth:`leg_time`: arrays (..., 2) m, (...) rad, (..., 2) m -> (...) s (broadcasting)."""
        return leg_features(from_xy, from_yaw, to_xy) @ self.coefficients

    @staticmethod
    def heading_after(from_xy: Sequence[float], from_yaw: float, to_xy: Sequence[float]) -> float:
        """UAV yaw (rad) over the target after the leg: the leg bearing (``from_yaw`` for a zero-length leg)."""
        dx, dy = float(to_xy[0]) - float(from_xy[0]), float(to_xy[1]) - float(from_xy[1])
        return math.atan2(dy, dx) if math.hypot(dx, dy) > MIN_LEG_DISTANCE_M else float(from_yaw)

    def tour_time(self, start_xy: Sequence[float], start_yaw: float, points: Sequence[Sequence[float]]) -> float:
        """Seconds to visit ``points`` (m) in the given order from ``start_xy`` (m) heading ``start_yaw`` (rad)."""
        xy, yaw, total = (float(start_xy[0]), float(start_xy[1])), float(start_yaw), 0.0
        for p in points:
            total += self.leg_time(xy, yaw, p)
            yaw = self.heading_after(xy, yaw, p)
            xy = (float(p[0]), float(p[1]))
        return total

    @property
    def coefficients(self) -> np.ndarray:
        """(3,) [t_const_s, s_per_m, s_per_rad], the weights of :func:`leg_features`."""
        return np.array([self.t_const_s, self.s_per_m, self.s_per_rad])

    # --- persistence --------------------------------------------------------------------------------------

    def to_json_dict(self) -> Dict[str, Any]:
        """The JSON document of config/travel_model.json (derived values included for readers)."""
        return {
            "format": FORMAT_VERSION,
            "source": self.source,
            "model": MODEL_EQUATION,
            "t_const_s": self.t_const_s,
            "s_per_m": self.s_per_m,
            "s_per_rad": self.s_per_rad,
            "derived": {"v_cruise_m_s": _finite_or_none(self.v_cruise_m_s),
                        "yaw_rate_eff_deg_s": _finite_or_none(self.yaw_rate_eff_deg_s)},
            "scan": {"sweep_deg": self.scan_sweep_deg, "yaw_rate_deg_s": self.scan_yaw_rate_deg_s,
                     "overhead_s": self.scan_overhead_s, "duration_s": self.scan_time_s},
            "fit": asdict(self.fit_stats) if self.fit_stats is not None else None,
            "scan_fit": asdict(self.scan_fit_stats) if self.scan_fit_stats is not None else None,
            "notes": dict(self.notes),
        }

    @classmethod
    def from_json_dict(cls, doc: Dict[str, Any]) -> "TravelModel":
        """Inverse of :meth:`to_json_dict`; ValueError for another format version or missing keys."""
        if doc.get("format") != FORMAT_VERSION:
            raise ValueError(f"travel model format {doc.get('format')!r}, expected {FORMAT_VERSION}")
        try:
            scan = doc["scan"]
            return cls(
                t_const_s=float(doc["t_const_s"]), s_per_m=float(doc["s_per_m"]), s_per_rad=float(doc["s_per_rad"]),
                scan_sweep_deg=float(scan["sweep_deg"]), scan_yaw_rate_deg_s=float(scan["yaw_rate_deg_s"]),
                scan_overhead_s=float(scan["overhead_s"]), source=str(doc["source"]),
                fit_stats=FitStats(**doc["fit"]) if doc.get("fit") else None,
                scan_fit_stats=ScanFitStats(**doc["scan_fit"]) if doc.get("scan_fit") else None,
                notes={str(k): str(v) for k, v in (doc.get("notes") or {}).items()},
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed travel model document: {exc}") from exc


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _finite_or_none(value: float) -> Optional[float]:
    return value if math.isfinite(value) else None


def leg_features(from_xy: Any, from_yaw: Any, to_xy: Any) -> np.ndarray:
    """Design matrix (..., 3) of the leg model: [1, d (m), |dyaw| (rad)] (see the module docstring)."""
    a = np.asarray(from_xy, dtype=np.float64)
    b = np.asarray(to_xy, dtype=np.float64)
    delta = b - a
    d = np.hypot(delta[..., 0], delta[..., 1])
    bearing = np.arctan2(delta[..., 1], delta[..., 0])
    dyaw = np.abs((bearing - np.asarray(from_yaw, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi)
    dyaw = np.where(d > MIN_LEG_DISTANCE_M, dyaw, 0.0)
    return np.stack(np.broadcast_arrays(np.ones_like(d), d, dyaw), axis=-1)


# --- prior --------------------------------------------------------------------------------------------------

def prior_model(params: Optional[Dict[str, Any]] = None) -> TravelModel:
    """Constants derived from the controller parameters (tables 5.2 and 5.4, thesis 5.1.2), before any fit.

    - cruise: memory guidance flies at forward_speed_memory = 2 m/s -> s_per_m = 0.5 s/m.
    - yaw: turning on the spot with yaw_rate = p_yaw_memory (1 1/s) * error, capped at 90 deg/s, until the error
      is within yaw_lim (15 deg); the straight line fitted to that turn time over errors 0..180 deg gives s_per_rad
      (its intercept goes into t_const_s).
    - settle: near the target the visual x command is a gain k = p_tx / 2.8 m (camera-to-target distance at the
      hover point); from where it drops below the cruise speed (error v / k) down to pos_toll_outer it takes
      ln(v / (k pos_toll_outer)) / k, minus the 1 / k the cruise would have taken.
    - acceleration: the velocity loop (gain 1.8 1/s) lags a speed step by 1 / 1.8 s.
    - scan: SCAN_AMPLITUDE_DEG (60) right, twice that left, the same back: 240 deg at yaw_rate_search (24 s).
    """
    from drone_ml_main import params as _params
    from drone_ml_main.control.guidance import GuidanceParams

    g = GuidanceParams.from_params(params)
    v = g.forward_speed_memory
    # Yaw: turn time of the capped proportional law, least-squares line over 0..pi.
    errors = np.linspace(0.0, math.pi, 721)
    turn = np.array([_proportional_turn_time(e, g.p_yaw_memory, g.yaw_rate_limit, g.yaw_lim) for e in errors])
    slope, intercept = np.polyfit(errors, turn, 1)
    # Settle: exponential approach of the visual x loop near the hover point.
    k = g.p_tx / HOVER_CAMERA_DISTANCE_M
    settle = max(0.0, (math.log(v / (k * g.pos_toll_outer)) - 1.0) / k)
    accel = 1.0 / VELOCITY_LOOP_GAIN
    t_const = settle + accel + max(0.0, float(intercept))
    notes = {
        "cruise": f"forward_speed_memory {v:g} m/s (thesis 5.1.2) -> s_per_m = {1.0 / v:.4f} s/m",
        "yaw": (f"capped P turn (p_yaw_memory {g.p_yaw_memory:g} 1/s, limit {math.degrees(g.yaw_rate_limit):g} "
                f"deg/s, yaw_lim {math.degrees(g.yaw_lim):g} deg) fitted by a line over 0..180 deg: slope "
                f"{slope:.4f} s/rad, intercept {intercept:.4f} s"),
        "settle": (f"visual x gain p_tx / {HOVER_CAMERA_DISTANCE_M} m = {k:.4f} 1/s down to pos_toll_outer "
                   f"{g.pos_toll_outer} m: {settle:.4f} s"),
        "acceleration": f"velocity-loop lag 1 / {VELOCITY_LOOP_GAIN} 1/s = {accel:.4f} s",
        "scan": (f"{SCAN_AMPLITUDE_DEG:g} deg right, {2 * SCAN_AMPLITUDE_DEG:g} deg left, {SCAN_AMPLITUDE_DEG:g} deg "
                 f"back at yaw_rate_search"),
    }
    return TravelModel(t_const_s=t_const, s_per_m=1.0 / v, s_per_rad=float(max(0.0, slope)),
                       scan_sweep_deg=4.0 * SCAN_AMPLITUDE_DEG,
                       scan_yaw_rate_deg_s=_params.get_float("yaw_rate_search", params),
                       scan_overhead_s=0.0, source=PRIOR_SOURCE, notes=notes)


def _proportional_turn_time(error: float, gain: float, rate_limit: float, tolerance: float) -> float:
    """Seconds for yaw_rate = min(gain * e, rate_limit) to bring the error ``error`` (rad) within ``tolerance``."""
    if error <= tolerance:
        return 0.0
    knee = rate_limit / gain  # above this error the rate is capped
    t = 0.0
    if error > knee:
        t += (error - knee) / rate_limit
        error = knee
    return t + math.log(error / tolerance) / gain if error > tolerance else t


# --- fit ----------------------------------------------------------------------------------------------------

def _nnls(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact non-negative least squares for a few columns: the best of the unconstrained fits on every subset."""
    n = a.shape[1]
    best, best_sse = np.zeros(n), float(b @ b)
    for k in range(1, n + 1):
        for cols in itertools.combinations(range(n), k):
            x, *_ = np.linalg.lstsq(a[:, cols], b, rcond=None)
            if np.all(x >= 0.0):
                sse = float(np.sum((a[:, cols] @ x - b) ** 2))
                if sse < best_sse:
                    best_sse = sse
                    best = np.zeros(n)
                    best[list(cols)] = x
    return best


def _leg_arrays(samples: Sequence[LegSample]) -> Tuple[np.ndarray, np.ndarray]:
    if len(samples) == 0:
        raise ValueError("no legs to fit")
    try:
        from_xy = np.array([[float(s[0][0]), float(s[0][1])] for s in samples])
        from_yaw = np.array([float(s[1]) for s in samples])
        to_xy = np.array([[float(s[2][0]), float(s[2][1])] for s in samples])
        times = np.array([float(s[3]) for s in samples])
    except (TypeError, IndexError, ValueError) as exc:
        raise ValueError(f"legs must be (from_xy, from_yaw, to_xy, travel_time_s): {exc}") from exc
    if not (np.all(np.isfinite(from_xy)) and np.all(np.isfinite(to_xy)) and np.all(np.isfinite(from_yaw))
            and np.all(np.isfinite(times)) and np.all(times >= 0.0)):
        raise ValueError("legs must hold finite positions/yaws and non-negative finite travel times")
    return leg_features(from_xy, from_yaw, to_xy), times


def fit_statistics(model: TravelModel, samples: Sequence[LegSample], folds: int = 5) -> FitStats:
    """RMSE, MAE, R^2 and max error (s) of ``model`` on ``samples``; cv_rmse_s from a ``folds``-fold refit (None
    with fewer than 2 * folds legs). Folds are interleaved (leg i in fold i % folds), so the result is deterministic."""
    x, y = _leg_arrays(samples)
    err = x @ model.coefficients - y
    sst = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(err ** 2)) / sst if sst > 0.0 else (1.0 if np.allclose(err, 0.0) else 0.0)
    cv = None
    if folds >= 2 and len(y) >= 2 * folds:
        idx = np.arange(len(y))
        sq = np.empty(len(y))
        for f in range(folds):
            test = idx % folds == f
            coef = _nnls(x[~test], y[~test])
            sq[test] = (x[test] @ coef - y[test]) ** 2
        cv = float(np.sqrt(sq.mean()))
    return FitStats(n_legs=int(len(y)), rmse_s=float(np.sqrt(np.mean(err ** 2))), mae_s=float(np.mean(np.abs(err))),
                    r2=r2, max_abs_error_s=float(np.max(np.abs(err))), cv_rmse_s=cv)


def fit(samples: Sequence[LegSample], scan_durations_s: Optional[Sequence[float]] = None,
        base: Optional[TravelModel] = None, source: Optional[str] = None) -> TravelModel:
    """Least-squares fit (coefficients >= 0) of the leg model to logged legs.

    ``samples``: [(from_xy (m), from_yaw (rad), to_xy (m), travel_time_s (s)), ...], at least 3.
    ``scan_durations_s``: measured 101 scan durations (s); their mean sets ``scan_overhead_s`` over the sweep
    time of ``base``. ``base`` (default: :func:`prior_model`) provides the scan sweep and rate and the scan
    overhead when no durations are given. Returns a model whose ``fit_stats`` hold the statistics.
    """
    if len(samples) < 3:
        raise ValueError(f"need at least 3 legs to fit 3 coefficients, got {len(samples)}")
    base = base if base is not None else prior_model()
    x, y = _leg_arrays(samples)
    coef = _nnls(x, y)
    model = replace(base, t_const_s=float(coef[0]), s_per_m=float(coef[1]), s_per_rad=float(coef[2]),
                    source=source if source is not None else f"least-squares fit of {len(y)} logged legs",
                    notes={"fit": "non-negative least squares of " + MODEL_EQUATION})
    model = replace(model, fit_stats=fit_statistics(model, samples))
    if scan_durations_s:
        durations = np.asarray([float(d) for d in scan_durations_s])
        if not (np.all(np.isfinite(durations)) and np.all(durations >= 0.0)):
            raise ValueError("scan durations must be finite and non-negative")
        sweep_time = base.scan_sweep_deg / base.scan_yaw_rate_deg_s
        overhead = float(durations.mean()) - sweep_time
        model = replace(model, scan_overhead_s=overhead,
                        scan_fit_stats=ScanFitStats(n_scans=int(durations.size),
                                                    mean_duration_s=float(durations.mean()),
                                                    rmse_s=float(np.sqrt(np.mean((durations - durations.mean())
                                                                                 ** 2)))))
    return model


# --- files --------------------------------------------------------------------------------------------------

def save(model: TravelModel, path: Optional[PathLike] = None) -> Path:
    """Write ``model`` as JSON atomically (temp file + rename) to ``path`` (default config/travel_model.json)."""
    return atomic_write_json(Path(path) if path is not None else DEFAULT_MODEL_PATH, model.to_json_dict())


def load(path: Optional[PathLike] = None) -> TravelModel:
    """Read a model written by :func:`save` (default config/travel_model.json)."""
    source = Path(path) if path is not None else DEFAULT_MODEL_PATH
    with open(source, "r", encoding="utf-8") as f:
        return TravelModel.from_json_dict(json.load(f))


def read_leg_log(path: PathLike) -> Tuple[List[LegSample], List[float]]:
    """Legs and scan durations of a JSONL log (see the module docstring). ValueError names the bad line."""
    legs: List[LegSample] = []
    scans: List[float] = []
    with open(path, "r", encoding="utf-8") as f:
        for lineno, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                if rec.get("kind", "leg") == "scan":
                    scans.append(float(rec["duration_s"]))
                else:
                    legs.append(((float(rec["from_xy"][0]), float(rec["from_xy"][1])), float(rec["from_yaw"]),
                                 (float(rec["to_xy"][0]), float(rec["to_xy"][1])), float(rec["travel_time_s"])))
            except (ValueError, KeyError, TypeError, IndexError, AttributeError) as exc:
                raise ValueError(f"{path}:{lineno}: bad leg record ({exc}): {line.strip()}") from exc
    return legs, scans


# --- CLI ----------------------------------------------------------------------------------------------------

def _summary(model: TravelModel) -> str:
    return json.dumps(model.to_json_dict(), indent=2)


def main(argv: Optional[Iterable[str]] = None) -> int:
    """``python -m drone_ml_main.rl.travel_model {fit,prior,show}``; prints the model JSON (fit: with statistics)."""
    parser = argparse.ArgumentParser(prog="python -m drone_ml_main.rl.travel_model", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_fit = sub.add_parser("fit", help="fit the leg model to a JSONL leg log and write the model JSON")
    p_fit.add_argument("--legs", required=True, nargs="+", help="JSONL leg log(s) from the ROS simulation")
    p_fit.add_argument("--out", default=str(DEFAULT_MODEL_PATH), help="model JSON to write (default: %(default)s)")
    p_prior = sub.add_parser("prior", help="write the prior derived from the controller parameters")
    p_prior.add_argument("--out", default=str(DEFAULT_MODEL_PATH), help="model JSON to write (default: %(default)s)")
    p_show = sub.add_parser("show", help="print a model JSON")
    p_show.add_argument("--model", default=str(DEFAULT_MODEL_PATH))
    args = parser.parse_args(list(argv) if argv is not None else None)

    if args.command == "fit":
        legs: List[LegSample] = []
        scans: List[float] = []
        for path in args.legs:
            l, s = read_leg_log(path)
            legs.extend(l)
            scans.extend(s)
        model = fit(legs, scans, source=f"least-squares fit of {len(legs)} legs logged in the ROS simulation ("
                                        + ", ".join(os.path.basename(p) for p in args.legs) + ")")
        out = save(model, args.out)
        stats = model.fit_stats
        assert stats is not None
        print(_summary(model))
        cv = f"{stats.cv_rmse_s:.3f}" if stats.cv_rmse_s is not None else "n/a"
        print(f"fit of {stats.n_legs} legs: RMSE {stats.rmse_s:.3f} s, MAE {stats.mae_s:.3f} s, R^2 {stats.r2:.4f}, "
              f"max |error| {stats.max_abs_error_s:.3f} s, 5-fold CV RMSE {cv} s -> {out}", file=sys.stderr)
    elif args.command == "prior":
        out = save(prior_model(), args.out)
        print(_summary(load(out)))
        print(f"prior written to {out}", file=sys.stderr)
    else:
        print(_summary(load(args.model)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
