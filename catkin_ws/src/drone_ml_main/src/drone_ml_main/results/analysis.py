"""What the figures show, computed from a :class:`~drone_ml_main.results.mission_data.MissionData`: targ_LOC
rows matched to the true cubes (:func:`target_series`, see results/plots.py's docstring for the matchings), the
located time and maximum errors, the debug fields as arrays, the position noise, figure 6.10's snapshot moments and
figure 6.28's time window.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from drone_ml_main.protocol import N_TARGETS, RESULT_REACHED, RESULT_RESET_DONE, RESULT_SCAN_DONE
from drone_ml_main.results.matching import match_rows, position_rows
from drone_ml_main.results.mission_data import MissionData, true_targets_at


@dataclass
class TargetSeries:
    """Per-frame estimates of the 5 targets under one matching."""

    t: np.ndarray                       # (K,) frame times, s
    targ_LOC: np.ndarray                # (K, 5, 2) raw rows
    truth: np.ndarray                   # (K, 5, 2) true cube positions
    rows: np.ndarray                    # (K, 5) int: row matched to target k at frame i, -1 none
    estimate: np.ndarray                # (K, 5, 2) targ_LOC[rows], nan where none
    end_rows: List[int]                 # row matched to each target at the last frame
    switches: List[Tuple[float, int, int, int]] = field(default_factory=list)  # (t, target, from row, to row)
    matching: str = "time"
    located_t: np.ndarray = field(default_factory=lambda: np.full(N_TARGETS, np.nan))  # first row per target, s

    @property
    def error(self) -> np.ndarray:
        """(K, 5, 2) estimate - truth, m."""
        return self.estimate - self.truth


def target_series(data: MissionData, matching: str = "time") -> TargetSeries:
    """targ_LOC per frame matched to the true cubes (see the module docstring for ``matching``)."""
    if matching not in ("time", "end"):
        raise ValueError(f"matching must be 'time' or 'end', got {matching!r}")
    t = data.debug_t
    loc = np.full((t.size, N_TARGETS, 2), np.nan)
    for i, d in enumerate(data.debug):
        rows = np.asarray(d.get("targ_LOC") or [], dtype=float).reshape(-1, 2)[:N_TARGETS]
        loc[i, :rows.shape[0]] = rows
    truth = true_targets_at(data, t)
    cache: Dict[bytes, List[int]] = {}
    per_time = np.full((t.size, N_TARGETS), -1, dtype=int)
    for i in range(t.size):
        key = np.nan_to_num(loc[i]).tobytes() + np.nan_to_num(truth[i], nan=1e9).tobytes()
        if key not in cache:
            cache[key] = match_rows(np.nan_to_num(loc[i]), truth[i])
        per_time[i] = cache[key]
    end_rows = [int(r) for r in per_time[-1]] if t.size else [-1] * N_TARGETS
    if matching == "end":
        rows = np.tile(np.array(end_rows, dtype=int), (t.size, 1))
        for i in range(t.size):  # a row that is empty at frame i holds no estimate then
            filled = position_rows(np.nan_to_num(loc[i]))
            rows[i] = [r if r >= 0 and filled[r] else -1 for r in rows[i]]
    else:
        rows = per_time
    estimate = np.full((t.size, N_TARGETS, 2), np.nan)
    for k in range(N_TARGETS):
        ok = rows[:, k] >= 0
        estimate[ok, k] = loc[np.flatnonzero(ok), rows[ok, k]]
    switches: List[Tuple[float, int, int, int]] = []
    located_t = np.full(N_TARGETS, np.nan)
    for k in range(N_TARGETS):
        last = -1
        for i in range(t.size):
            r = int(per_time[i, k])
            if r >= 0:
                if last >= 0 and r != last:
                    switches.append((float(t[i]), k, last, r))
                elif last < 0:
                    located_t[k] = t[i]
                last = r
    return TargetSeries(t=t, targ_LOC=loc, truth=truth, rows=rows, estimate=estimate, end_rows=end_rows,
                        switches=sorted(switches), matching=matching, located_t=located_t)


def located_time(series: TargetSeries) -> Optional[float]:
    """When the targets are located (figure 6.12's split, s): the last change of the per-frame row -> cube
    matching, a reallocation (``series.switches``) or a target's first row; None when no target was ever located."""
    times = [t for t, _, _, _ in series.switches] + [float(t) for t in series.located_t if np.isfinite(t)]
    return max(times) if times else None


def max_errors(series: TargetSeries, frames: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(5, 2) centres and (5, 2) semi-axes of the maximum-error ellipses over the ``frames`` (bool (K,)).

    A target's centre is its true position at the last of the frames (the cubes move at a reset: frames with
    another true position do not count), its semi-axes max |error x| and max |error y| over the frames with an
    estimate; nan where the target has no true position or no estimate there.
    """
    frames = np.asarray(frames, dtype=bool)
    centres = np.full((N_TARGETS, 2), np.nan)
    axes = np.full((N_TARGETS, 2), np.nan)
    for k in range(N_TARGETS):
        known = np.flatnonzero(frames & np.all(np.isfinite(series.truth[:, k]), axis=1))
        if not known.size:
            continue
        centres[k] = series.truth[known[-1], k]
        same = known[np.all(np.abs(series.truth[known, k] - centres[k]) < 1e-6, axis=1)]
        err = np.abs(series.error[same, k])
        err = err[np.all(np.isfinite(err), axis=1)]
        if err.size:
            axes[k] = err.max(axis=0)
    return centres, axes


def _debug_array(data: MissionData, key: str, width: int) -> np.ndarray:
    """(K, width) float array of a debug field; nan where it is null/missing."""
    out = np.full((len(data.debug), width), np.nan)
    for i, d in enumerate(data.debug):
        v = d.get(key)
        if v is None:
            continue
        v = np.asarray(v, dtype=float).ravel()
        n = min(width, v.size)
        out[i, :n] = v[:n]
    return out


def memory_yaw_error(data: MissionData) -> np.ndarray:
    """(K,) rad: wrap(atan2(target - uav) - yaw) on frames guided by memory (memory_yaw/forward), nan elsewhere."""
    out = np.full(len(data.debug), np.nan)
    for i, d in enumerate(data.debug):
        if d.get("mode") not in ("memory_yaw", "memory_forward"):
            continue
        k, loc, uav, yaw = d.get("target", -1), d.get("targ_LOC"), d.get("uav"), d.get("yaw")
        if k is None or k < 0 or not loc or uav is None or yaw is None or k >= len(loc):
            continue
        tx, ty = loc[k][:2]
        if not position_rows(np.array([[tx, ty]]))[0]:
            continue
        des = math.atan2(ty - uav[1], tx - uav[0])
        out[i] = (des - yaw + math.pi) % (2.0 * math.pi) - math.pi
    return out


def noise_samples(data: MissionData) -> np.ndarray:
    """(K, 2) the position-noise samples [dx, dy] (m) of the frames, as the control node logged them."""
    return _debug_array(data, "noise", 2)


def has_noise(data: MissionData) -> bool:
    n = noise_samples(data)
    return bool(np.any(np.abs(n[np.isfinite(n)]) > 0.0))


def summary_sigma(data: MissionData) -> Optional[float]:
    if not data.summary:
        return None
    try:
        s = float(data.summary.get("noise_sigma"))
    except (TypeError, ValueError):
        return None
    return s if s > 0.0 else None


def _reached_target(series: Optional[TargetSeries], t: float, row: int) -> int:
    """The target (cube index) the targ_LOC ``row`` held at time t under the series' matching; the row itself
    when there is no series (the row index is what RL_episode_status reports)."""
    if series is None or series.t.size == 0:
        return row
    i = min(int(np.searchsorted(series.t, t)), series.t.size - 1)
    hits = np.flatnonzero(series.rows[i] == row)
    return int(hits[0]) if hits.size else -1


def normal_percent(x: np.ndarray, sigma: float, bin_width: float, mu: float = 0.0) -> np.ndarray:
    """N(mu, sigma) as % of samples per bin of ``bin_width``: 100 * bin_width * pdf(x)."""
    return 100.0 * bin_width * np.exp(-0.5 * ((x - mu) / sigma) ** 2) / (sigma * math.sqrt(2.0 * math.pi))


# --- figure 6.10's moments ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Snapshot:
    """One moment of figure 6.10."""

    t: float                            # s
    event: str                          # "start", "target 3 reached"
    reached: Tuple[int, ...]            # cubes (indices) reached so far in this episode, in order


def snapshots(data: MissionData, series: TargetSeries) -> List[Snapshot]:
    """Figure 6.10's moments: the start of the test and each "reached" status.

    The start is the end of the first scan (its scan_done status: the UAV is still and the targets are located,
    thesis 6.1.3 on 6.10a), the first frame when the bag has no scan_done. A reach names the cube its targ_LOC row
    held then (:func:`_reached_target`); the reached cubes start anew at each reset_done.
    """
    scans = [float(s["t"]) for s in data.status if s.get("result") == RESULT_SCAN_DONE and s.get("t") is not None]
    shots = [Snapshot(scans[0] if scans else float(data.debug_t[0]), "start", ())]
    reached: List[int] = []
    for s in data.status:
        if s.get("t") is None:
            continue
        if s.get("result") == RESULT_RESET_DONE:
            reached = []
        elif s.get("result") == RESULT_REACHED:
            row = s.get("target", -1)
            k = _reached_target(series, float(s["t"]), row) if isinstance(row, int) and row >= 0 else -1
            if k >= 0 and k not in reached:
                reached.append(k)
            shots.append(Snapshot(float(s["t"]), f"target {k + 1} reached" if k >= 0 else "target reached",
                                  tuple(reached)))
    return sorted(shots, key=lambda shot: shot.t)


def panel_names(n: int) -> List[str]:
    """The panels' names a, b, c, ... (then 27, 28, ... past z)."""
    return [chr(ord("a") + j) if j < 26 else str(j + 1) for j in range(n)]


def _frame_at(t: np.ndarray, when: float) -> int:
    """The last frame at or before ``when`` (the first frame when none is)."""
    return int(np.clip(np.searchsorted(t, when, side="right") - 1, 0, max(t.size - 1, 0)))


def _uav_at(data: MissionData, i: int, when: float) -> Tuple[float, float, Optional[float]]:
    """UAV x, y (m: the true pose at ``when``, else the debug frame's) and yaw (rad, the frame's; None unknown)."""
    d = data.debug[i]
    yaw = d.get("yaw")
    if data.truth_t.size and data.truth_t[0] <= when:
        j = int(np.searchsorted(data.truth_t, when, side="right") - 1)
        x, y = data.truth_xyz[j, :2]
    else:
        x, y = (d.get("uav") or [np.nan, np.nan])[:2]
    return float(x), float(y), (float(yaw) if yaw is not None else None)


# --- figure 6.28's time window -------------------------------------------------------------------------------


def parse_window(text: str) -> Tuple[float, float]:
    """``"T0,T1"`` (s) as (T0, T1); ValueError unless two finite numbers with T1 > T0."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 2 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"window {text!r}: expected T0,T1, two numbers of seconds, e.g. 100,120")
    return check_order(values[0], values[1])


def check_order(t0: float, t1: float) -> Tuple[float, float]:
    """(t0, t1), or ValueError when t1 is not after t0."""
    if not t1 > t0:
        raise ValueError(f"window {t0:g},{t1:g}: T1 must be after T0")
    return float(t0), float(t1)


def check_window(window: Sequence[float], data: MissionData) -> Tuple[float, float]:
    """``window`` (T0, T1 s) when it lies within the run's frames and holds two of them; ValueError otherwise."""
    t0, t1 = check_order(*window)
    t = data.debug_t
    if t0 < t[0] or t1 > t[-1]:
        raise ValueError(f"window {t0:g},{t1:g} s is outside the run: its frames span {t[0]:.1f} s to {t[-1]:.1f} s")
    if np.count_nonzero((t >= t0) & (t <= t1)) < 2:
        raise ValueError(f"window {t0:g},{t1:g} s holds fewer than two frames")
    return t0, t1


def window_data(data: MissionData, t0: float, t1: float) -> MissionData:
    """The mission's debug frames and statuses from t0 to t1 (s, both included)."""
    return replace(data, debug=[d for d in data.debug if t0 <= float(d["t"]) <= t1],
                   status=[s for s in data.status if s.get("t") is not None and t0 <= float(s["t"]) <= t1])
