"""Reached-target bookkeeping and the state_cam message (thesis 5.1.1, 5.2.2), robust to the 6.1.4 row switch.

The thesis flags a reached target by its targ_LOC row index. Thesis 6.1.4 shows the flaw: the allocation algorithm
can move two close targets to each other's rows after one of them was reached, and the flag then points at the
wrong physical target. Here a reached target is remembered by WHERE it was reached (local x, y), and a targ_LOC row
is flagged when its current position is the nearest one to a reached position, within ``tolerance``. ``by_row``
(thesis mode) flags the rows by index, as the thesis does, 6.1.4 swap and all.

Frames and units: local (map ENU) x, y in metres. ``state_cam``: (n_targets + 1, 2); rows 0..n-1 are targ_LOC with
reached rows replaced by ``[100, 100]`` and unfilled rows ``[0, 0]``, the last row is the UAV x, y.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from drone_ml_main import params as _params
from drone_ml_main.memory.allocation import (TARG_LOC_EMPTY, free_mask, greedy_pairs, is_under, xy_difference,
                                             xy_difference_matrix)


REACHED_FLAG: float = 100.0
"""Value written in both coordinates of a reached row of state_cam (thesis 5.2.2)."""


class TargetMemory:
    """Positions where targets were reached, matched to the current targ_LOC rows by position.

    ``tolerance`` (m, default targ_LOC_toll = 2.0): a targ_LOC row holds a reached target only if its position is
    under this difference (:func:`drone_ml_main.memory.allocation.xy_difference`) from where the target was reached; the
    allocator itself treats anything under targ_LOC_toll as the same target. Matching is one-to-one, nearest first,
    so when two rows are both under the tolerance (two targets closer than targ_LOC_toll, the 6.1.4 case) only the
    row actually holding the reached target is flagged.

    When no filled row is under the tolerance of a reached position (its estimate drifted away), the row id
    recorded by :meth:`mark_reached` is flagged if it is still free of other matches, so the number of flagged rows
    keeps equal to the number of targets reached.

    ``same_target_toll`` (m, default pos_toll_RL = 1.0): :meth:`mark_reached` at a position under this difference
    from an already reached one re-marks that target instead of adding a second one. Distinct targets are at least
    cubes_toll = 2.5 m apart, so this cannot merge two real targets.
    """

    def __init__(self, tolerance: float = 2.0, same_target_toll: float = 1.0, n_targets: int = 5,
                 by_row: bool = False) -> None:
        if tolerance <= 0.0 or same_target_toll <= 0.0:
            raise ValueError(f"tolerances must be positive, got {tolerance}, {same_target_toll}")
        if int(n_targets) < 1:
            raise ValueError(f"n_targets must be >= 1, got {n_targets}")
        self.tolerance = float(tolerance)
        self.by_row = bool(by_row)  # the thesis's flags: the row ids the targets had when reached (thesis mode)
        self.same_target_toll = float(same_target_toll)
        self.n_targets = int(n_targets)
        self._reached: List[Tuple[int, Tuple[float, float]]] = []  # (row id when reached, (x, y) where reached)

    @classmethod
    def from_params(cls, params: Optional[Dict[str, Any]] = None, by_row: bool = False) -> "TargetMemory":
        """tolerance = targ_LOC_toll, same_target_toll = pos_toll_RL, n_targets = n_actions; ``by_row`` as given."""
        return cls(tolerance=_params.get_float("targ_LOC_toll", params),
                   same_target_toll=_params.get_float("pos_toll_RL", params),
                   n_targets=_params.get_int("n_actions", params), by_row=by_row)

    # --- bookkeeping -------------------------------------------------------------------------------------------

    def reset(self) -> None:
        """Forget every reached target (new episode)."""
        self._reached.clear()

    def mark_reached(self, row: int, position_xy: Sequence[float]) -> None:
        """Record that the target followed as targ_LOC ``row`` was reached at ``position_xy`` (m, map ENU).

        Pass the UAV x, y at the moment it is on top of the target, or targ_LOC[row] at that moment.
        """
        row = self._check_row(row)
        pos = (float(position_xy[0]), float(position_xy[1]))
        if not (np.isfinite(pos[0]) and np.isfinite(pos[1])):
            raise ValueError(f"reached position must be finite, got {pos}")
        for i, (_, known) in enumerate(self._reached):
            if is_under(xy_difference(known, pos), self.same_target_toll):
                self._reached[i] = (row, pos)
                return
        self._reached.append((row, pos))

    @property
    def n_reached(self) -> int:
        """Number of distinct targets reached since the last reset."""
        return len(self._reached)

    @property
    def reached_positions(self) -> np.ndarray:
        """(n_reached, 2) positions (m, map ENU) where targets were reached, in the order they were reached."""
        if not self._reached:
            return np.zeros((0, 2))
        return np.array([pos for _, pos in self._reached], dtype=float)

    @property
    def reached_row_ids(self) -> Tuple[int, ...]:
        """targ_LOC row ids the reached targets had when they were reached (what the thesis flags)."""
        return tuple(row for row, _ in self._reached)

    # --- matching against the current targ_LOC -----------------------------------------------------------------

    def reached_rows(self, targ_LOC: Any) -> np.ndarray:
        """(n_targets,) bool: True for the targ_LOC rows (n_targets, 2) that currently hold a reached target."""
        loc = self._check_targ_LOC(targ_LOC)
        flags = np.zeros(self.n_targets, dtype=bool)
        if not self._reached:
            return flags
        if self.by_row:  # thesis 5.2.2: the row is flagged, whichever target the allocation moved into it since
            flags[list(self.reached_row_ids)] = True
            return flags
        filled_rows = np.flatnonzero(~free_mask(loc, TARG_LOC_EMPTY))
        matched_reached: set = set()
        if filled_rows.size:
            diff = xy_difference_matrix(self.reached_positions, loc[filled_rows])
            for r, c in greedy_pairs(diff, self.tolerance):
                flags[filled_rows[c]] = True
                matched_reached.add(r)
        for r, (row, _) in enumerate(self._reached):
            if r not in matched_reached and not flags[row] and row in filled_rows:
                flags[row] = True
        return flags

    def is_reached(self, row: int, targ_LOC: Any) -> bool:
        """True when targ_LOC ``row`` currently holds a reached target (see :meth:`reached_rows`)."""
        return bool(self.reached_rows(targ_LOC)[self._check_row(row)])

    def state_cam(self, targ_LOC: Any, uav_xy: Sequence[float]) -> np.ndarray:
        """state_cam (n_targets + 1, 2): targ_LOC with reached rows ``[100, 100]``, last row the UAV x, y (m)."""
        loc = self._check_targ_LOC(targ_LOC)
        state = np.zeros((self.n_targets + 1, 2))
        state[: self.n_targets] = loc
        state[: self.n_targets][self.reached_rows(loc)] = REACHED_FLAG
        state[self.n_targets] = (float(uav_xy[0]), float(uav_xy[1]))
        return state

    # --- validation --------------------------------------------------------------------------------------------

    def _check_row(self, row: int) -> int:
        r = int(row)
        if not 0 <= r < self.n_targets:
            raise IndexError(f"targ_LOC row {row} out of range 0..{self.n_targets - 1}")
        return r

    def _check_targ_LOC(self, targ_LOC: Any) -> np.ndarray:
        loc = np.asarray(targ_LOC, dtype=float)
        if loc.shape != (self.n_targets, 2):
            raise ValueError(f"targ_LOC must have shape ({self.n_targets}, 2), got {loc.shape}")
        return loc
