"""Target allocation algorithm (thesis 4.2): buffer_matrix sorting, targ_LOC rules, figures 4.3 and 4.4."""
from typing import List

import numpy as np
import pytest

from drone_ml_main import params
from drone_ml_main.memory.allocation import TargetAllocator, greedy_pairs, is_under, xy_difference


# Figure 4.3 as printed: one line per coordinate (x then y of buffer row 0, x then y of row 1, ...), one column per
# slice, oldest first. Ideal case without noise, rows ordered "for representative purposes".
FIGURE_4_3 = """
 6.45  6.45  6.46  6.46  6.47  6.47  6.47  6.48  6.48  6.49
-5.70 -5.71 -5.71 -5.72 -5.71 -5.71 -5.72 -5.71 -5.72 -5.72
15.65 15.66 15.66 15.66 15.65 15.65 15.66 15.66 15.66 15.66
 3.47  3.46  3.46  3.46  3.47  3.48  3.48  3.48  3.48  3.49
 3.41  3.42  3.42  3.41  3.42  3.42  3.42  3.41  3.41  3.41
-0.14 -0.22 -0.21 -0.22 -0.20 -0.19 -0.19 -0.19 -0.19 -0.18
14.37 14.37 14.38 14.38 14.38 14.38 14.38 14.38 14.38 14.38
 6.36  6.35  6.35  6.35  6.16  6.17  6.16  6.17  6.17  6.18
-1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00
-1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00 -1.00
"""
FIGURE_4_3_TARG_LOC = [[6.47, -5.72], [15.66, 3.48], [3.42, -0.2], [14.38, 6.22], [0.0, 0.0]]

# Figure 4.4 as printed: noise on the UAV position, -1.00 in every row.
FIGURE_4_4 = """
-1.00 14.52 15.18 15.40 16.10 15.16 14.69 16.13 -1.00 17.48
-1.00 11.05 11.10 11.00 10.64 10.31 11.77 10.36 -1.00 12.31
16.22 -1.00 17.62 17.80 18.50 17.56 17.09 18.53 -1.00 -1.00
 9.86 -1.00  2.17  2.05  1.69  1.36  2.82  1.41 -1.00 -1.00
-1.00 -1.00 -1.00 10.36 11.06 10.12  9.65 11.09 -1.00 -1.00
-1.00 -1.00 -1.00  8.57  8.21  7.88  9.35  7.94 -1.00 -1.00
-1.00 -1.00 -1.00 -1.00  6.15  5.21  4.74  6.18 -1.00 -1.00
-1.00 -1.00 -1.00 -1.00 -4.08 -4.41 -2.94 -4.35 -1.00 -1.00
-1.00 -1.00 -1.00 -1.00 -1.00  2.29  1.82 -1.00 14.00 12.45
-1.00 -1.00 -1.00 -1.00 -1.00 -1.95 -0.48 -1.00 10.48  9.89
"""
FIGURE_4_4_TARG_LOC = [[15.76, 11.4], [18.18, 2.36], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]


def parse_figure(text: str) -> np.ndarray:
    """(5, 2, 10) buffer_matrix from the printed figure."""
    lines = [[float(v) for v in line.split()] for line in text.strip().splitlines()]
    return np.array(lines).reshape(5, 2, -1)


def detections_per_frame(buffer_matrix: np.ndarray) -> List[np.ndarray]:
    """The detections of each slice, i.e. what the camera delivered frame by frame (free entries left out)."""
    frames = []
    for k in range(buffer_matrix.shape[2]):
        s = buffer_matrix[:, :, k]
        frames.append(s[~((s[:, 0] == -1.0) & (s[:, 1] == -1.0))])
    return frames


# --- worked examples ---------------------------------------------------------------------------------------------

def test_figure_4_3_ordered_rows_update_targ_LOC_with_their_means():
    expected = parse_figure(FIGURE_4_3)
    alloc = TargetAllocator(buffer_matrix_length=10)
    frames = detections_per_frame(expected)
    for frame in frames[:-1]:
        alloc.update(frame)
        assert np.all(alloc.targ_LOC == 0.0), "targ_LOC must wait for a completely full buffer row"
    alloc.update(frames[-1])
    # Fed frame by frame, the detections land on the rows exactly as printed.
    np.testing.assert_array_equal(alloc.buffer_matrix, expected)
    np.testing.assert_allclose(alloc.targ_LOC[:4], expected[:4].mean(axis=2), atol=1e-12)
    # The 5th target was never seen: its row stays empty.
    np.testing.assert_array_equal(alloc.targ_LOC[4], [0.0, 0.0])
    # The printed targ_LOC agrees with the row means to 0.025 m (the thesis printout rounds to 2 decimals and
    # appears to come from a slightly different buffer; its largest gap is row 3 y: 6.242 vs 6.22).
    np.testing.assert_allclose(alloc.targ_LOC, FIGURE_4_3_TARG_LOC, atol=0.025)


@pytest.mark.parametrize("reverse", [False, True], ids=["camera_order", "reversed_order"])
def test_figure_4_4_noisy_slices_leave_targ_LOC_unchanged(reverse):
    expected = parse_figure(FIGURE_4_4)
    alloc = TargetAllocator(buffer_matrix_length=10)
    # Earlier: two targets seen long enough for a full line each -> targ_LOC rows 0 and 1.
    for _ in range(10):
        alloc.update([[15.76, 11.4], [18.18, 2.36]])
    np.testing.assert_allclose(alloc.targ_LOC, FIGURE_4_4_TARG_LOC)
    # Then a frame without targets and one where they come back in the other order (pixel_coord enumeration is
    # arbitrary): the first target now sits on buffer row 1, as in the figure's first column.
    alloc.update(np.zeros((0, 2)))
    alloc.update([[18.2, 2.4], [15.9, 10.9]])
    for frame in detections_per_frame(expected):
        alloc.update(frame[::-1] if reverse else frame)
        np.testing.assert_allclose(alloc.targ_LOC, FIGURE_4_4_TARG_LOC)
    np.testing.assert_array_equal(alloc.buffer_matrix, expected)
    assert not np.any(alloc.full_rows())


def test_figure_4_4_needs_the_per_axis_difference():
    # 8th column: every target moved by (1.44, 1.41) m and stayed on its row -> per-axis test, not Euclidean.
    assert xy_difference((16.13, 10.36), (14.69, 11.77)) == pytest.approx(1.44)
    assert np.hypot(1.44, 1.41) > 1.7
    # 2nd column: 16.22 - 14.52 = 1.70 m is not under buff_toll (float rounding does not decide it).
    assert not is_under(xy_difference((14.52, 11.05), (16.22, 9.86)), 1.7)


# --- buffer_matrix sorting ---------------------------------------------------------------------------------------

def test_initial_state_and_read_only_views():
    alloc = TargetAllocator()
    assert alloc.buffer_matrix.shape == (5, 2, 15)
    assert np.all(alloc.buffer_matrix == -1.0)
    np.testing.assert_array_equal(alloc.targ_LOC, np.zeros((5, 2)))
    with pytest.raises(ValueError):
        alloc.targ_LOC[0, 0] = 3.0
    with pytest.raises(ValueError):
        alloc.buffer_matrix[0, 0, 0] = 3.0


def test_from_params_reads_table_4_1():
    alloc = TargetAllocator.from_params(params.load_params())
    assert (alloc.buff_toll, alloc.targ_LOC_toll, alloc.buffer_matrix_length, alloc.n_targets) == (1.7, 2.0, 15, 5)


def test_slice_appended_at_the_end_and_oldest_dropped():
    alloc = TargetAllocator(buffer_matrix_length=3)
    alloc.update([[5.0, 1.0]])
    alloc.update([[5.1, 1.1]])
    np.testing.assert_array_equal(alloc.buffer_matrix[0, :, -1], [5.1, 1.1])
    np.testing.assert_array_equal(alloc.buffer_matrix[0, :, -2], [5.0, 1.0])
    np.testing.assert_array_equal(alloc.buffer_matrix[0, :, 0], [-1.0, -1.0])
    alloc.update([[5.2, 1.2]])
    alloc.update([[5.3, 1.3]])
    np.testing.assert_array_equal(alloc.buffer_matrix[0, 0], [5.1, 5.2, 5.3])


def test_detection_follows_its_row_regardless_of_order():
    alloc = TargetAllocator(buffer_matrix_length=4)
    alloc.update([[5.0, 1.0], [12.0, -4.0]])
    alloc.update([[12.3, -3.8], [5.2, 0.9]])  # same targets, swapped order
    np.testing.assert_array_equal(alloc.buffer_matrix[0, :, -1], [5.2, 0.9])
    np.testing.assert_array_equal(alloc.buffer_matrix[1, :, -1], [12.3, -3.8])


def test_buff_toll_is_strict_and_per_axis():
    alloc = TargetAllocator(buffer_matrix_length=4)
    alloc.update([[5.0, 1.0]])
    alloc.update([[6.69, 2.69]])  # 1.69 on both axes: under 1.7 -> same row
    assert alloc.buffer_matrix[0, 0, -1] == 6.69
    alloc.update([[8.39, 2.69]])  # exactly 1.70 in x: not under -> another row, row 0 gets a gap
    np.testing.assert_array_equal(alloc.buffer_matrix[0, :, -1], [-1.0, -1.0])
    np.testing.assert_array_equal(alloc.buffer_matrix[1, :, -1], [8.39, 2.69])


def test_two_detections_claiming_one_row_closest_wins():
    alloc = TargetAllocator(buffer_matrix_length=4)
    alloc.update([[5.0, 1.0]])
    alloc.update([[5.9, 1.0], [5.1, 1.0]])  # both under buff_toll of row 0; 5.1 is closer
    np.testing.assert_array_equal(alloc.buffer_matrix[0, :, -1], [5.1, 1.0])
    np.testing.assert_array_equal(alloc.buffer_matrix[1, :, -1], [5.9, 1.0])


def test_new_target_prefers_a_row_free_in_the_last_slice():
    alloc = TargetAllocator(buffer_matrix_length=4)
    alloc.update([[5.0, 1.0], [12.0, -4.0]])
    # Target on row 0 is momentarily unseen; a new far target must not continue row 0's line.
    alloc.update([[12.1, -4.0], [18.0, 9.0]])
    np.testing.assert_array_equal(alloc.buffer_matrix[0, :, -1], [-1.0, -1.0])
    np.testing.assert_array_equal(alloc.buffer_matrix[2, :, -1], [18.0, 9.0])


def test_empty_frame_appends_an_empty_slice():
    alloc = TargetAllocator(buffer_matrix_length=2)
    alloc.update([[5.0, 1.0]])
    alloc.update([[5.0, 1.0]])
    assert alloc.full_rows()[0]
    alloc.update([])
    assert not np.any(alloc.full_rows())


def test_update_rejects_bad_input():
    alloc = TargetAllocator()
    with pytest.raises(ValueError):
        alloc.update(np.zeros((6, 2)) + 5.0)
    with pytest.raises(ValueError):
        alloc.update([[5.0, np.nan]])
    with pytest.raises(ValueError):
        alloc.update([[5.0, 1.0, 2.0]])


# --- targ_LOC rules ----------------------------------------------------------------------------------------------

def fill(alloc: TargetAllocator, detections, frames: int) -> None:
    """An empty frame (breaks every buffer line), then ``frames`` identical frames: one targ_LOC update each
    after the first buffer_matrix_length of them."""
    alloc.update([])
    for _ in range(frames):
        alloc.update(detections)


def test_targ_LOC_waits_for_a_full_row_then_tracks_the_rolling_mean():
    alloc = TargetAllocator(buffer_matrix_length=3)
    alloc.update([[5.0, 1.0]])
    alloc.update([[5.3, 1.0]])
    np.testing.assert_array_equal(alloc.targ_LOC, np.zeros((5, 2)))
    alloc.update([[5.6, 1.0]])
    np.testing.assert_allclose(alloc.targ_LOC[0], [5.3, 1.0])
    alloc.update([[5.9, 1.0]])
    np.testing.assert_allclose(alloc.targ_LOC[0], [5.6, 1.0])


def test_partial_targ_LOC_under_tolerance_updates_over_tolerance_new_row():
    alloc = TargetAllocator(buffer_matrix_length=2)
    fill(alloc, [[5.0, 1.0]], 2)
    fill(alloc, [[6.9, 2.9]], 2)  # 1.9 < targ_LOC_toll on both axes: same target, updated
    np.testing.assert_allclose(alloc.targ_LOC[0], [6.9, 2.9])
    assert not np.any(alloc.targ_LOC_filled()[1:])
    fill(alloc, [[8.9, 2.9]], 2)  # exactly 2.0 in x: not under -> new row
    np.testing.assert_allclose(alloc.targ_LOC[:2], [[6.9, 2.9], [8.9, 2.9]])


def test_full_targ_LOC_updates_the_nearest_row_whatever_the_difference():
    alloc = TargetAllocator(buffer_matrix_length=2)
    known = [[4.0, -6.0], [8.0, 0.0], [12.0, 6.0], [16.0, -3.0], [19.0, 10.0]]
    alloc.preinitialise(known)
    fill(alloc, [[12.5, 9.5]], 2)  # 3.5 m from row 2, over targ_LOC_toll: no free row, so row 2 takes it
    expected = np.array(known)
    expected[2] = [12.5, 9.5]
    np.testing.assert_allclose(alloc.targ_LOC, expected)


def test_same_target_on_two_buffer_rows_is_not_duplicated():
    alloc = TargetAllocator(buffer_matrix_length=2)
    # A split mask: two detections 1.8 m apart, far from any row in the last slice both times.
    fill(alloc, [[5.0, 1.0], [6.8, 1.0]], 1)
    alloc.update([[5.0, 1.0], [6.8, 1.0]])
    assert alloc.full_rows()[:2].all()
    np.testing.assert_allclose(alloc.targ_LOC[0], [5.0, 1.0])  # the first mean creates the row...
    assert not np.any(alloc.targ_LOC_filled()[1:])             # ...the second, under 2 m of it, is dropped


def test_zero_y_is_a_position_not_an_empty_row():
    alloc = TargetAllocator(buffer_matrix_length=2)
    fill(alloc, [[5.0, 0.0]], 2)
    fill(alloc, [[10.0, -1.0]], 2)
    np.testing.assert_allclose(alloc.targ_LOC[:2], [[5.0, 0.0], [10.0, -1.0]])
    assert alloc.targ_LOC_filled().tolist() == [True, True, False, False, False]


# --- reset / preinitialise ---------------------------------------------------------------------------------------

def test_reset_empties_everything():
    alloc = TargetAllocator(buffer_matrix_length=2)
    fill(alloc, [[5.0, 1.0], [9.0, 4.0]], 3)
    assert alloc.targ_LOC_filled().sum() == 2
    alloc.reset()
    assert np.all(alloc.buffer_matrix == -1.0)
    assert np.all(alloc.targ_LOC == 0.0)


def test_preinitialise_sets_rows_and_allocation_keeps_updating():
    alloc = TargetAllocator(buffer_matrix_length=2)
    fill(alloc, [[20.0, 14.0]], 2)
    alloc.preinitialise([[5.0, 1.0], [9.0, 4.0], [15.0, -6.0]])
    assert np.all(alloc.buffer_matrix == -1.0)
    np.testing.assert_allclose(alloc.targ_LOC, [[5.0, 1.0], [9.0, 4.0], [15.0, -6.0], [0, 0], [0, 0]])
    fill(alloc, [[9.4, 4.2]], 2)
    np.testing.assert_allclose(alloc.targ_LOC[1], [9.4, 4.2])


def test_preinitialise_rejects_the_empty_marker_and_too_many_rows():
    alloc = TargetAllocator()
    with pytest.raises(ValueError):
        alloc.preinitialise([[0.0, 0.0]])
    with pytest.raises(ValueError):
        alloc.preinitialise(np.full((6, 2), 5.0))


def test_greedy_pairs_resolves_conflicts_and_ties_deterministically():
    diff = np.array([[0.5, 0.4], [0.1, 3.0]])
    assert sorted(greedy_pairs(diff, 1.0)) == [(0, 1), (1, 0)]
    assert greedy_pairs(np.array([[0.2, 0.2]]), 1.0) == [(0, 0)]
    assert greedy_pairs(np.array([[1.0]]), 1.0) == []


def test_merge_duplicates_joins_a_noise_split_target() -> None:
    """Beyond the thesis: two rows within targ_LOC_toll in x and y are one cube (cubes are > 2.5 m apart)."""
    alloc = TargetAllocator(buffer_matrix_length=3, merge_duplicates=True)
    alloc.preinitialise(np.array([[18.5, -2.7], [18.1, -1.9], [8.0, 1.8]]))
    merged = alloc.merge_duplicate_rows()
    assert merged == [(0, 1)]
    np.testing.assert_allclose(alloc.targ_LOC[0], [18.3, -2.3])
    np.testing.assert_array_equal(alloc.targ_LOC[1], [0.0, 0.0])
    np.testing.assert_array_equal(alloc.targ_LOC[2], [8.0, 1.8])
    # rows 2.5 m apart in one axis are two cubes
    alloc.preinitialise(np.array([[10.0, 0.0], [10.5, 2.5]]))
    assert alloc.merge_duplicate_rows() == []


def test_forget_empties_the_row_and_its_buffer() -> None:
    alloc = TargetAllocator(buffer_matrix_length=3)
    for _ in range(3):
        alloc.update(np.array([[5.0, 5.0], [9.0, -3.0]]))
    row = int(np.flatnonzero(np.all(np.isclose(alloc.targ_LOC, [9.0, -3.0]), axis=1))[0])
    alloc.forget(row)
    np.testing.assert_array_equal(alloc.targ_LOC[row], [0.0, 0.0])
    assert np.all(alloc.buffer_matrix[row] == -1.0)


def test_a_row_that_changes_target_without_a_gap_is_not_averaged() -> None:
    """Thesis 6.2.3: only "a full line of similar values, within buff_toll" is averaged into targ_LOC.

    Every row is taken in the last slice (five detections, one per row), then target A (row 0) leaves the view
    and a new target B appears 10 m away: B continues row 0 (no free row is left). The row has no gap, but its
    A-to-B step is far over buff_toll: it must not be averaged into a position between A and B.
    """
    alloc = TargetAllocator(buffer_matrix_length=4)
    others = [[20.0, 10.0], [20.0, -5.0], [3.0, 12.0], [3.0, -8.0]]
    a_xy, b_xy = [6.0, -3.0], [16.0, 0.5]
    for _ in range(3):
        alloc.update(np.array([a_xy] + others))
    for k in range(3):
        alloc.update(np.array([b_xy] + others))
        assert not alloc.full_rows()[0], f"slice {k}: row 0 counted full while mixing A and B"
        loc = np.array(alloc.targ_LOC)
        between = np.all(np.abs(loc - [11.0, -1.25]) < 4.0, axis=1)
        assert not np.any(between), f"a position between A and B reached targ_LOC: {loc.tolist()}"
    alloc.update(np.array([b_xy] + others))  # four similar slices of B: now it is one target
    assert alloc.full_rows()[0]
    assert any(np.allclose(row, b_xy) for row in np.array(alloc.targ_LOC)), alloc.targ_LOC.tolist()


def test_steps_under_buff_toll_keep_a_row_full() -> None:
    """Noise steps just under buff_toll between slices of one target still make one full row (and its mean)."""
    alloc = TargetAllocator(buffer_matrix_length=3)
    alloc.update(np.array([[5.0, 5.0]]))
    alloc.update(np.array([[5.0, 6.69]]))  # 1.69 m: same row, similar
    alloc.update(np.array([[5.0, 5.0]]))
    assert alloc.full_rows()[0]
    np.testing.assert_allclose(alloc.targ_LOC[0], [5.0, (5.0 + 6.69 + 5.0) / 3])


def test_last_merges_names_the_rows_merged_by_an_update() -> None:
    alloc = TargetAllocator(buffer_matrix_length=1, merge_duplicates=True)
    alloc.update(np.array([[10.0, 0.0], [30.0, 0.0]]))
    assert alloc.last_merges == []
    alloc.preinitialise(np.array([[10.0, 0.0], [10.8, 0.6]]))
    alloc.update(np.zeros((0, 2)))
    assert alloc.last_merges == [(0, 1)]
    np.testing.assert_allclose(alloc.targ_LOC[0], [10.4, 0.3])


# --- gap-tolerant rows (beyond the thesis: max_gaps > 0) -------------------------------------------------------

ROW = np.array([[4.0, -6.0], [7.5, -2.0], [11.0, 2.0], [14.5, 6.0], [18.0, 10.0]])  # thesis 6.1.2 vineyard row


def _fly_over_the_row(alloc: TargetAllocator, sigma: float, seed: int, frames: int = 60) -> int:
    """The view pans along the row (3 targets at a time, 20 frames each) with the thesis 6.2.1 noise, one draw per
    frame for every target in it; returns how many targets targ_LOC holds within 0.7 m (per axis)."""
    rng = np.random.default_rng(seed)
    for f in range(frames):
        start = (f // 20) % 3
        alloc.update(ROW[start:start + 3] + rng.normal(0.0, sigma, 2))
    loc = alloc.targ_LOC
    return sum(1 for t in ROW if np.min(np.max(np.abs(loc - t), axis=1)) < 0.7)


def test_gap_tolerant_rows_locate_the_row_at_sigma_0_8_where_the_thesis_rule_breaks():
    thesis = [_fly_over_the_row(TargetAllocator(), 0.8, seed) for seed in range(20)]
    gaps = [_fly_over_the_row(TargetAllocator(max_gaps=5), 0.8, seed) for seed in range(20)]
    assert np.mean(gaps) >= 4.5 and np.mean(thesis) <= 2.0, (thesis, gaps)
    # without noise both rules give the same memory
    a, b = TargetAllocator(), TargetAllocator(max_gaps=5)
    assert _fly_over_the_row(a, 0.0, 0) == _fly_over_the_row(b, 0.0, 0) == 5
    assert np.allclose(a.targ_LOC, b.targ_LOC)


def test_a_stray_entry_is_a_gap_and_a_split_row_is_joined():
    target = np.array([10.0, 2.0])
    stray = {3, 7, 11}  # frames whose noise throws the detection 1.75 m off: the thesis rule breaks the row there
    frames = [target + (1.75 if k in stray else 0.0) for k in range(15)]
    thesis, gaps = TargetAllocator(), TargetAllocator(max_gaps=3)
    for xy in frames:
        thesis.update([xy])
        gaps.update([xy])
    assert not thesis.targ_LOC_filled().any()
    assert gaps.targ_LOC_filled().sum() == 1 and np.allclose(gaps.targ_LOC[0], target), gaps.targ_LOC
    # the first two detections 1.8 m apart open two rows; the third, between them, shows they are one target
    split = TargetAllocator(max_gaps=3)
    for xy in [target - 0.9, target + 0.9] + [target] * 13:
        split.update([xy])
    held = ~np.all(split.buffer_matrix[:, 0, :] == -1.0, axis=1)
    assert held.sum() == 1 and split.targ_LOC_filled().sum() == 1, split.buffer_matrix[:, 0, :]


def test_max_gaps_is_checked():
    with pytest.raises(ValueError, match="max_gaps"):
        TargetAllocator(max_gaps=15)
    with pytest.raises(ValueError, match="max_gaps"):
        TargetAllocator(max_gaps=-1)


def test_row_medians_is_nanmedian_bit_for_bit() -> None:
    """The fast median of the buffer rows (every frame) gives np.nanmedian's values, digit for digit."""
    from drone_ml_main.memory.allocation import row_medians

    rng = np.random.default_rng(3)
    for trial in range(500):
        k, length = int(rng.integers(1, 6)), int(rng.integers(1, 12))
        rows = rng.normal(size=(k, length, 2)) * rng.choice([0.001, 1.0, 100.0])
        if trial % 3 == 0:
            rows = np.round(rows, 1)  # ties
        rows[rng.random((k, length)) < rng.random()] = np.nan
        held = ~np.all(np.isnan(rows[:, :, 0]), axis=1)
        if held.any():
            assert np.array_equal(row_medians(rows[held]), np.nanmedian(rows[held], axis=1), equal_nan=True)
