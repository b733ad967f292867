"""The one matcher of remembered targets (targ_LOC rows) to the true cubes: the summary, the plots and the rviz
markers all pair rows and cubes with it.

Rows are not targets: the allocation may move a target to another row (thesis 6.1.4), so a row is compared with
the cube it is matched to, one to one, by minimum total distance (map x, y, m), exhaustively (5 rows and 5 cubes:
at most 120 assignments). Ties go to the first assignment in lexicographic order (lower rows first).
"""
from __future__ import annotations

import itertools
import math
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from drone_ml_main.memory.allocation import filled_rows, free_mask
from drone_ml_main.memory.target_memory import REACHED_FLAG


_TIE_M = 1e-12  # total distances closer than this are a tie


def position_rows(rows: Any) -> np.ndarray:
    """(n,) bool over targ_LOC or state_cam target rows (n, 2): True where a row holds a position, i.e. finite,
    not empty ([0, 0]) and not the reached flag ([100, 100] of state_cam)."""
    loc = np.asarray(rows, dtype=float).reshape(-1, 2)
    finite = np.all(np.isfinite(loc), axis=1)
    safe = np.where(np.isfinite(loc), loc, 0.0)
    return finite & filled_rows(safe) & ~free_mask(safe, REACHED_FLAG)


def match_rows(targ_LOC: Any, true_xy: Any, include_empty: bool = False) -> List[int]:
    """``rows[k]``: the targ_LOC row matched to cube k, or -1 (no row left for it, or its position unknown).

    :param targ_LOC: (n, 2) rows (m). :param true_xy: (m, 2) cube positions (m); a non-finite one is unknown.
    :param include_empty: every row takes part, an empty row at its distance from the origin, so a cube that was
        never located still gets a row (and a large error: the summary's rule); otherwise only the rows holding a
        position (:func:`position_rows`; the plots and markers).
    """
    loc = np.asarray(targ_LOC, dtype=float).reshape(-1, 2)
    truth = np.asarray(true_xy, dtype=float).reshape(-1, 2)
    rows = list(range(loc.shape[0])) if include_empty else [int(r) for r in np.flatnonzero(position_rows(loc))]
    cubes = [k for k in range(truth.shape[0]) if np.all(np.isfinite(truth[k]))]
    result = [-1] * truth.shape[0]
    if not rows or not cubes:
        return result
    dist = np.hypot(loc[:, None, 0] - truth[None, :, 0], loc[:, None, 1] - truth[None, :, 1])
    best: Optional[List[tuple]] = None
    best_cost = math.inf
    if len(rows) >= len(cubes):
        candidates = (list(zip(perm, cubes)) for perm in itertools.permutations(rows, len(cubes)))
    else:
        candidates = (list(zip(rows, perm)) for perm in itertools.permutations(cubes, len(rows)))
    for pairs in candidates:
        cost = sum(dist[r, c] for r, c in pairs)
        if cost < best_cost - _TIE_M:
            best, best_cost = pairs, cost
    for r, c in best or []:
        result[c] = r
    return result


def rows_to_cubes(targ_LOC: Any, true_xy: Dict[int, Sequence[float]]) -> Dict[int, int]:
    """{row: cube index} of :func:`match_rows` for cubes given by index (a missing or None cube is unknown)."""
    n = max(true_xy, default=-1) + 1
    truth = np.full((n, 2), np.nan)
    for k, xy in true_xy.items():
        if xy is not None:
            truth[k] = (float(xy[0]), float(xy[1]))
    return {r: k for k, r in enumerate(match_rows(targ_LOC, truth)) if r >= 0}


def match_events(events_xy: Any, cubes_xy: Any, radius: float) -> List[int]:
    """``events[k]``: the event matched to cube k, or -1: one to one, only pairs closer than ``radius`` (m).

    An event (e.g. where the UAV was when it declared a target reached) counts for at most one cube and a cube
    for at most one event, however close two cubes are. Among the assignments, the one with the most pairs wins,
    then the smallest total distance (exhaustive: a mission has 5 cubes and a handful of events). A non-finite
    event or cube takes no part.
    """
    events = np.asarray(events_xy, dtype=float).reshape(-1, 2)
    cubes = np.asarray(cubes_xy, dtype=float).reshape(-1, 2)
    dist = np.hypot(events[:, None, 0] - cubes[None, :, 0], events[:, None, 1] - cubes[None, :, 1])
    near = [[e for e in range(len(events)) if np.isfinite(dist[e, c]) and dist[e, c] < radius]
            for c in range(len(cubes))]
    best: List[int] = [-1] * len(cubes)
    best_key = (0, 0.0)

    def search(c: int, used: frozenset, chosen: List[int], pairs: int, cost: float) -> None:
        nonlocal best, best_key
        if c == len(cubes):
            if (pairs, -cost) > (best_key[0], -best_key[1] + _TIE_M):
                best, best_key = list(chosen), (pairs, cost)
            return
        for e in near[c]:
            if e not in used:
                search(c + 1, used | {e}, chosen + [e], pairs + 1, cost + float(dist[e, c]))
        search(c + 1, used, chosen + [-1], pairs, cost)

    search(0, frozenset(), [], 0, 0.0)
    return best
