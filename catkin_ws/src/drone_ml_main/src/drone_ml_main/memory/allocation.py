"""Target allocation algorithm (thesis 4.2): buffer_matrix filtering of target positions into targ_LOC.

Frames and units: every position here is a local-frame (``map``, ENU) horizontal position (x, y) in metres.

Messages (thesis names):

- ``buffer_matrix``: (n_targets, 2, buffer_matrix_length) float array. Row i is a buffer "line" that should hold
  successive positions of one physical target, column j is x (0) or y (1), index k is the slice (k = 0 oldest,
  k = -1 newest). A free entry is ``[-1, -1]``.
- ``buffer_matrix_slice``: (n_targets, 2), the positions of one camera frame sorted onto the buffer rows.
- ``targ_LOC``: (n_targets, 2), the memory of target positions; an empty row is ``[0, 0]``.

The two markers cannot be real positions: targets are moved to x >= x_min + x_min_lim = 3 m (table 5.4), so a row
is free/empty only when BOTH its coordinates equal the marker (y = -1 or y = 0 alone is a legal position).

Difference between two positions (:func:`xy_difference`): the per-axis maximum ``max(|dx|, |dy|)``. The thesis
updates x and y "together" and takes the row "of the minimum difference in both (x, y)"; the per-axis maximum is
that test (both |dx| and |dy| under the tolerance). It is also the metric that reproduces figure 4.4: in its
8th column every target moved by (1.44, 1.41) m from the previous slice and stayed on its row, which the per-axis
test accepts (1.44 < 1.7) and a Euclidean test (2.02 m) would reject.

"Under the tolerance" is strict (``d < toll``); a difference within 1e-9 m of the tolerance counts as equal to it
(not under), so decimal inputs such as 16.22 - 14.52 = 1.70 (figure 4.4, second column: a new row) are not
decided by float rounding.

Gap-tolerant rows (beyond the thesis, ``max_gaps`` > 0; 0, the thesis's rule, by default): the thesis 6.2.1 noise
is one draw per frame, so two successive detections of one target differ by sigma * sqrt(2) per axis, and at
sigma 0.8 m one step in four exceeds buff_toll: a row then almost never holds 15 similar values (thesis 6.2.4: the
limit of the algorithm). With ``max_gaps`` = G, a detection continues the row whose centre (the median of its
entries) it is within buff_toll of, a row keeps its place through up to G free slices, two rows that noise split
from one target (centres within buff_toll, never filled in the same slice) are joined, and a row counts as full
when at most G of its slices are free or farther than buff_toll from the centre; its mean is that of the others. The
deviation from a centre is sigma per axis instead of sigma * sqrt(2), and one stray frame costs a gap instead of
the row.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from drone_ml_main import params as _params


BUFFER_FREE: float = -1.0
"""Marker of a free buffer_matrix / buffer_matrix_slice entry (both coordinates)."""

TARG_LOC_EMPTY: float = 0.0
"""Marker of an empty targ_LOC row (both coordinates)."""

_TOL_EPS: float = 1e-9  # m, differences this close to a tolerance count as equal to it


def xy_difference(a: Sequence[float], b: Sequence[float]) -> float:
    """Difference (m) between two (x, y) positions: ``max(|ax - bx|, |ay - by|)``, see the module notes."""
    return max(abs(float(a[0]) - float(b[0])), abs(float(a[1]) - float(b[1])))


def xy_difference_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) matrix of :func:`xy_difference` between the rows of two (n, 2) arrays."""
    a2 = np.asarray(a, dtype=float).reshape(-1, 2)
    b2 = np.asarray(b, dtype=float).reshape(-1, 2)
    return np.max(np.abs(a2[:, None, :] - b2[None, :, :]), axis=2)


def row_medians(slices: np.ndarray) -> np.ndarray:
    """(k, 2) median over axis 1 of (k, length, 2) entries, NaN entries left out (each row holds at least one):
    np.nanmedian's result bit for bit (the middle entry, or the two middle ones' mean), several times faster on
    these small arrays (it runs at every frame)."""
    ordered = np.sort(slices, axis=1)  # NaN last
    n = np.sum(~np.isnan(slices), axis=1)
    low = np.take_along_axis(ordered, ((n - 1) // 2)[:, None, :], axis=1)[:, 0, :]
    high = np.take_along_axis(ordered, (n // 2)[:, None, :], axis=1)[:, 0, :]
    return (low + high) / 2.0


def is_under(difference: float, tolerance: float) -> bool:
    """True when ``difference`` is strictly under ``tolerance`` (beyond float rounding), see the module notes."""
    return difference < tolerance - _TOL_EPS


def free_mask(xy: np.ndarray, marker: float) -> np.ndarray:
    """Boolean mask over the leading axes of ``xy`` (..., 2): True where both coordinates equal ``marker``."""
    arr = np.asarray(xy, dtype=float)
    return np.logical_and(arr[..., 0] == marker, arr[..., 1] == marker)


def filled_rows(targ_LOC: Any) -> np.ndarray:
    """(n,) bool over the rows of a targ_LOC (n, 2): True for the rows that hold a position (not ``[0, 0]``)."""
    return ~free_mask(np.asarray(targ_LOC, dtype=float).reshape(-1, 2), TARG_LOC_EMPTY)


def greedy_pairs(difference: np.ndarray, tolerance: float) -> List[Tuple[int, int]]:
    """One-to-one (row, column) pairs of a difference matrix, smallest difference first, each under ``tolerance``.

    Resolves two candidates claiming the same partner: the closer pair wins and the other candidate may still take
    its next-best partner if that one is under the tolerance. Ties go to the lower row, then the lower column
    (a stable sort of the row-major order), so the result is deterministic.
    """
    diff = np.asarray(difference, dtype=float)
    if diff.size == 0:
        return []
    order = np.argsort(diff, axis=None, kind="stable")
    used_rows: set = set()
    used_cols: set = set()
    pairs: List[Tuple[int, int]] = []
    for flat in order:
        r, c = divmod(int(flat), diff.shape[1])
        if not is_under(float(diff[r, c]), tolerance):
            break  # sorted: every later pair is at least as far
        if r in used_rows or c in used_cols:
            continue
        used_rows.add(r)
        used_cols.add(c)
        pairs.append((r, c))
    return pairs


def _as_xy_array(values: Any, name: str, max_rows: int) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (k, 2), got {arr.shape}")
    if arr.shape[0] > max_rows:
        raise ValueError(f"{name} has {arr.shape[0]} rows, at most {max_rows} targets are handled")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values: {arr.tolist()}")
    return arr


def _read_only(arr: np.ndarray) -> np.ndarray:
    view = arr.view()
    view.setflags(write=False)
    return view


class TargetAllocator:
    """buffer_matrix and targ_LOC of thesis 4.2.1, updated once per frontal-camera frame by :meth:`update`.

    Parameters (table 4.1): ``buff_toll`` (m) sorts a slice onto the buffer rows, ``targ_LOC_toll`` (m) decides
    whether a buffer mean updates a known target or creates a new one, ``buffer_matrix_length`` slices (one per
    camera frame, so 15 slices = 1.5 s at 10 Hz), ``n_targets`` rows.
    """

    def __init__(self, buff_toll: float = 1.7, targ_LOC_toll: float = 2.0, buffer_matrix_length: int = 15,
                 n_targets: int = 5, merge_duplicates: bool = False, max_gaps: int = 0) -> None:
        if buff_toll <= 0.0 or targ_LOC_toll <= 0.0:
            raise ValueError(f"tolerances must be positive, got buff_toll={buff_toll}, targ_LOC_toll={targ_LOC_toll}")
        if int(buffer_matrix_length) < 1 or int(n_targets) < 1:
            raise ValueError(f"buffer_matrix_length and n_targets must be >= 1, got "
                             f"{buffer_matrix_length}, {n_targets}")
        self.buff_toll = float(buff_toll)
        self.targ_LOC_toll = float(targ_LOC_toll)
        self.buffer_matrix_length = int(buffer_matrix_length)
        self.n_targets = int(n_targets)
        # Beyond the thesis (off by default): two targ_LOC rows closer than targ_LOC_toll in x AND y are one
        # physical target (cubes are placed more than cubes_toll = 2.5 m apart in both axes), split by noise.
        self.merge_duplicates = bool(merge_duplicates)
        if not 0 <= int(max_gaps) < int(buffer_matrix_length):
            raise ValueError(f"max_gaps must be in 0..{int(buffer_matrix_length) - 1}, got {max_gaps}")
        self.max_gaps = int(max_gaps)  # beyond the thesis (0 = its rule), see the module notes
        # (kept, freed) targ_LOC rows merged by the last update: a controller following `freed` follows `kept`
        self.last_merges: List[Tuple[int, int]] = []
        self._buffer_matrix = np.empty((self.n_targets, 2, self.buffer_matrix_length))
        self._targ_LOC = np.empty((self.n_targets, 2))
        self.reset()

    @classmethod
    def from_params(cls, params: Optional[Dict[str, Any]] = None, merge_duplicates: bool = False,
                    max_gaps: int = 0) -> "TargetAllocator":
        """Allocator with the table 4.1 values (Iris_param.yaml / ROS parameters); n_targets = n_actions; the two
        beyond-thesis switches as given (checked like the constructor's)."""
        return cls(buff_toll=_params.get_float("buff_toll", params),
                   targ_LOC_toll=_params.get_float("targ_LOC_toll", params),
                   buffer_matrix_length=_params.get_int("buffer_matrix_length", params),
                   n_targets=_params.get_int("n_actions", params), merge_duplicates=merge_duplicates,
                   max_gaps=max_gaps)

    # --- read-only state ---------------------------------------------------------------------------------------

    @property
    def buffer_matrix(self) -> np.ndarray:
        """(n_targets, 2, buffer_matrix_length) read-only view, m, map ENU; ``[-1, -1]`` = free."""
        return _read_only(self._buffer_matrix)

    @property
    def targ_LOC(self) -> np.ndarray:
        """(n_targets, 2) read-only view, m, map ENU; ``[0, 0]`` = empty row."""
        return _read_only(self._targ_LOC)

    def targ_LOC_filled(self) -> np.ndarray:
        """(n_targets,) bool, True for the targ_LOC rows that hold a position."""
        return filled_rows(self._targ_LOC)

    def full_rows(self) -> np.ndarray:
        """(n_targets,) bool, True for the buffer rows that hold one target: "a full line of similar values".

        A row is full when no slice is ``[-1, -1]`` and every two successive slices differ by less than buff_toll
        (thesis 6.2.3: the buffer "has to wait until a full line of similar values, within the tolerance
        buff_toll, is found"). The second condition matters when every row was taken in the last slice: a new
        detection then continues a row that held another target (:meth:`sort_slice`), and that row must not be
        averaged into a position between the two targets until the other target's entries have left it.
        """
        slices = np.moveaxis(self._buffer_matrix, 2, 1)  # (n_targets, length, 2)
        free = free_mask(slices, BUFFER_FREE)
        if self.max_gaps:
            inliers = self._inliers()
            return inliers.sum(axis=1) >= self.buffer_matrix_length - self.max_gaps
        steps = np.max(np.abs(np.diff(slices, axis=1)), axis=2)  # (n_targets, length - 1), xy_difference
        similar = np.all(steps < self.buff_toll - _TOL_EPS, axis=1)
        return ~np.any(free, axis=1) & similar

    def row_centres(self) -> np.ndarray:
        """(n_targets, 2) median of each buffer row's entries (m); NaN for a row without any."""
        slices = np.moveaxis(self._buffer_matrix, 2, 1).copy()
        slices[free_mask(slices, BUFFER_FREE)] = np.nan
        centres = np.full((self.n_targets, 2), np.nan)
        held = ~np.all(np.isnan(slices[:, :, 0]), axis=1)
        centres[held] = row_medians(slices[held])
        return centres

    def _inliers(self) -> np.ndarray:
        """(n_targets, length) bool: entries within buff_toll of their row's centre (gap-tolerant rows)."""
        slices = np.moveaxis(self._buffer_matrix, 2, 1)  # (n_targets, length, 2)
        centres = self.row_centres()
        with np.errstate(invalid="ignore"):
            spread = np.max(np.abs(slices - centres[:, None, :]), axis=2)  # xy_difference, NaN for an empty row
            return ~free_mask(slices, BUFFER_FREE) & (spread < self.buff_toll - _TOL_EPS)

    def _row_means(self, rows: np.ndarray) -> np.ndarray:
        """(m, 2) mean of the entries of buffer ``rows``: the thesis's x_m, y_m; with gap-tolerant rows the mean of
        the entries within buff_toll of the centre (a stray entry counts as a gap)."""
        if not self.max_gaps:
            return self._buffer_matrix[rows].mean(axis=2)
        slices = np.moveaxis(self._buffer_matrix[rows], 2, 1)
        keep = self._inliers()[rows][..., None]
        return (slices * keep).sum(axis=1) / keep.sum(axis=1)

    def _merge_split_rows(self) -> None:
        """Gap-tolerant rows: two rows whose centres are within buff_toll and which never hold an entry in the
        same slice are one target that noise split in two (a frame sees a target once): join them in the lower."""
        centres = self.row_centres()
        held = ~free_mask(np.moveaxis(self._buffer_matrix, 2, 1), BUFFER_FREE)  # (n_targets, length)
        for i in range(self.n_targets):
            for j in range(i + 1, self.n_targets):
                if not (held[i].any() and held[j].any()) or np.any(held[i] & held[j]):
                    continue
                if is_under(xy_difference(centres[i], centres[j]), self.buff_toll):
                    self._buffer_matrix[i][:, held[j]] = self._buffer_matrix[j][:, held[j]]
                    self._buffer_matrix[j] = BUFFER_FREE
                    held[i] |= held[j]
                    held[j] = False
                    centres = self.row_centres()

    # --- life cycle --------------------------------------------------------------------------------------------

    def reset(self) -> None:
        """Empty memory: buffer_matrix all ``[-1, -1]``, targ_LOC all ``[0, 0]`` (table 5.1 action 100)."""
        self._buffer_matrix.fill(BUFFER_FREE)
        self._targ_LOC.fill(TARG_LOC_EMPTY)

    def preinitialise(self, positions: Any) -> None:
        """Reset, then write the known target positions (m x 2, m <= n_targets, map ENU) into targ_LOC rows 0..m-1.

        Thesis 6.3.1: for RL training targ_LOC starts from the cube positions and the allocation algorithm keeps
        updating them. Raises ValueError for a position equal to the empty marker [0, 0].
        """
        arr = _as_xy_array(positions, "positions", self.n_targets)
        if np.any(free_mask(arr, TARG_LOC_EMPTY)):
            raise ValueError("a target position of exactly [0, 0] cannot be stored: it is the empty-row marker")
        self.reset()
        self._targ_LOC[: arr.shape[0]] = arr

    # --- the algorithm -----------------------------------------------------------------------------------------

    def update(self, targets_xy_local: Any) -> None:
        """One camera frame: sort the detections into a slice, shift it into buffer_matrix, update targ_LOC.

        ``targets_xy_local``: (k, 2) local (map ENU) x, y in m of the targets seen in this frame, k <= n_targets,
        in any order; k = 0 (nothing seen) still appends an all-free slice, so the buffer always spans the last
        ``buffer_matrix_length`` frames (the 1.5 s of thesis 4.2.3) and a target lost for a frame breaks its row.
        """
        detections = _as_xy_array(targets_xy_local, "targets_xy_local", self.n_targets)
        buffer_matrix_slice = self.sort_slice(detections)
        if self.max_gaps:  # a row no detection continued starts a new line: its old entries were another target's
            _, closed = self._row_references()
            self._buffer_matrix[closed & ~free_mask(buffer_matrix_slice, BUFFER_FREE)] = BUFFER_FREE
        # Append the slice at the end and drop slice k = 0: the dimensions never change.
        self._buffer_matrix[:, :, :-1] = self._buffer_matrix[:, :, 1:]
        self._buffer_matrix[:, :, -1] = buffer_matrix_slice
        if self.max_gaps:
            self._merge_split_rows()
        self._update_targ_LOC()
        self.last_merges = self.merge_duplicate_rows() if self.merge_duplicates else []

    def forget(self, row: int) -> None:
        """Empty one targ_LOC row and its buffer row (a remembered target that is not where it was stored)."""
        self._targ_LOC[int(row)] = TARG_LOC_EMPTY
        self._buffer_matrix[int(row)] = BUFFER_FREE

    def merge_duplicate_rows(self) -> List[Tuple[int, int]]:
        """Merge filled targ_LOC rows closer than targ_LOC_toll in both x and y; returns the (kept, freed) pairs.

        The two rows' positions are averaged into the lower row index and the other row is emptied ([0, 0]),
        so a noise-split target cannot be chased twice or at a phantom position.
        """
        merged: List[Tuple[int, int]] = []
        filled = list(np.flatnonzero(~free_mask(self._targ_LOC, TARG_LOC_EMPTY)))
        for a_i, a in enumerate(filled):
            for b in filled[a_i + 1:]:
                if free_mask(self._targ_LOC[a], TARG_LOC_EMPTY) or free_mask(self._targ_LOC[b], TARG_LOC_EMPTY):
                    continue
                if is_under(xy_difference(self._targ_LOC[a], self._targ_LOC[b]), self.targ_LOC_toll):
                    self._targ_LOC[a] = 0.5 * (self._targ_LOC[a] + self._targ_LOC[b])
                    self._targ_LOC[b] = TARG_LOC_EMPTY
                    merged.append((int(a), int(b)))
        return merged

    def sort_slice(self, detections: Any) -> np.ndarray:
        """buffer_matrix_slice (n_targets, 2) for one frame's detections (k, 2), without changing any state.

        Each detection goes to the buffer row whose entry in the LAST slice has the minimum difference, if that
        difference is under buff_toll (free last-slice entries are no candidates). Two detections claiming the
        same row are resolved by :func:`greedy_pairs` (closest first). The others go, in input order, to a free row
        of the new slice, preferring rows that were also free in the last slice: a row still tracking a target that
        is momentarily unseen then gets a [-1, -1] gap instead of a different target's position appended to it
        (such a row could otherwise fill up with two targets mixed and produce a wrong mean). Figure 4.4 shows this
        choice: its 9th-column detection went to the only row free in both slices (the last one).
        """
        det = _as_xy_array(detections, "detections", self.n_targets)
        buffer_matrix_slice = np.full((self.n_targets, 2), BUFFER_FREE)
        last, last_free = self._row_references()
        candidate_rows = np.flatnonzero(~last_free)
        assigned = np.zeros(det.shape[0], dtype=bool)
        if det.shape[0] and candidate_rows.size:
            diff = xy_difference_matrix(det, last[candidate_rows])
            for i, c in greedy_pairs(diff, self.buff_toll):
                buffer_matrix_slice[candidate_rows[c]] = det[i]
                assigned[i] = True
        for i in np.flatnonzero(~assigned):
            slice_free = free_mask(buffer_matrix_slice, BUFFER_FREE)
            preferred = np.flatnonzero(slice_free & last_free)
            row = int(preferred[0]) if preferred.size else int(np.flatnonzero(slice_free)[0])
            buffer_matrix_slice[row] = det[i]
        return buffer_matrix_slice

    def _row_references(self) -> Tuple[np.ndarray, np.ndarray]:
        """(n_targets, 2) what a detection is compared with, per row, and (n_targets,) True for a row no detection
        continues: the last slice (thesis), or, with gaps allowed, the centre of a row with an entry in its last
        max_gaps + 1 slices."""
        if not self.max_gaps:
            last = self._buffer_matrix[:, :, -1]
            return last, free_mask(last, BUFFER_FREE)
        recent = self._buffer_matrix[:, :, -(self.max_gaps + 1):]
        open_rows = ~np.all(free_mask(np.moveaxis(recent, 2, 1), BUFFER_FREE), axis=1)
        centres = self.row_centres()
        return np.where(open_rows[:, None], np.nan_to_num(centres, nan=BUFFER_FREE), BUFFER_FREE), ~open_rows

    def _update_targ_LOC(self) -> None:
        """Allocate the mean (x_m, y_m) of every full buffer row to targ_LOC by the rules of thesis 4.2.1.

        - targ_LOC full (no [0, 0] row): the row with the minimum difference is updated, whatever the difference;
        - targ_LOC empty or partially full: that row is updated if the difference is under targ_LOC_toll, otherwise
          the mean is written to the first empty row.

        Means are handled closest-to-memory first (ties: lower buffer row) and each targ_LOC row is written at most
        once per cycle: a later mean whose chosen row was already written this cycle is the same physical target
        seen on two buffer rows (e.g. a split mask), and is dropped instead of overwriting or duplicating it.
        """
        rows = np.flatnonzero(self.full_rows())
        if rows.size == 0:
            return
        means = self._row_means(rows)  # (m, 2)
        filled = self.targ_LOC_filled()
        if np.any(filled):
            start_diff = xy_difference_matrix(means, self._targ_LOC[filled]).min(axis=1)
        else:
            start_diff = np.full(rows.size, np.inf)
        written: set = set()
        for m in np.lexsort((rows, start_diff)):
            mean = means[m]
            filled = self.targ_LOC_filled()
            if np.any(filled):
                filled_rows = np.flatnonzero(filled)
                diff = xy_difference_matrix(mean[None, :], self._targ_LOC[filled_rows])[0]
                nearest = int(filled_rows[int(np.argmin(diff))])  # argmin: ties -> lower targ_LOC row
                nearest_diff = float(diff.min())
            else:
                nearest, nearest_diff = -1, np.inf
            if bool(np.all(filled)):
                target = nearest
            elif nearest >= 0 and is_under(nearest_diff, self.targ_LOC_toll):
                target = nearest
            else:
                target = int(np.flatnonzero(~filled)[0])
            if target in written:
                continue
            self._targ_LOC[target] = mean
            written.add(target)
