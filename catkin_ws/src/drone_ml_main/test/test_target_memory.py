"""Reached-target bookkeeping and state_cam (thesis 5.1.1, 5.2.2), including the 6.1.4 target switch."""
import numpy as np
import pytest

from drone_ml_main import params
from drone_ml_main.memory.allocation import TargetAllocator
from drone_ml_main.memory.target_memory import REACHED_FLAG, TargetMemory


TARG_LOC = np.array([[5.0, 1.0], [9.0, 4.0], [15.0, -6.0], [0.0, 0.0], [0.0, 0.0]])


def test_state_cam_layout():
    memory = TargetMemory()
    state = memory.state_cam(TARG_LOC, (1.5, -0.5))
    assert state.shape == (6, 2)
    np.testing.assert_array_equal(state[:5], TARG_LOC)  # unfilled rows stay [0, 0]
    np.testing.assert_array_equal(state[5], [1.5, -0.5])
    memory.mark_reached(1, (9.05, 3.97))
    state = memory.state_cam(TARG_LOC, (9.05, 3.97))
    np.testing.assert_array_equal(state[1], [REACHED_FLAG, REACHED_FLAG])
    np.testing.assert_array_equal(state[[0, 2, 3, 4]], TARG_LOC[[0, 2, 3, 4]])
    assert memory.is_reached(1, TARG_LOC) and not memory.is_reached(0, TARG_LOC)
    assert memory.n_reached == 1 and memory.reached_row_ids == (1,)


def test_state_cam_does_not_modify_targ_LOC():
    loc = TARG_LOC.copy()
    memory = TargetMemory()
    memory.mark_reached(0, loc[0])
    memory.state_cam(loc, (0.0, 0.0))
    np.testing.assert_array_equal(loc, TARG_LOC)


def test_reset_and_duplicate_marks():
    memory = TargetMemory()
    memory.mark_reached(0, (5.0, 1.0))
    memory.mark_reached(0, (5.3, 0.9))  # the same target reached again: not a second target
    assert memory.n_reached == 1
    np.testing.assert_allclose(memory.reached_positions, [[5.3, 0.9]])
    memory.reset()
    assert memory.n_reached == 0
    assert not memory.reached_rows(TARG_LOC).any()


def test_flag_follows_the_target_when_its_row_changes():
    memory = TargetMemory()
    memory.mark_reached(1, (9.0, 4.0))
    moved = TARG_LOC.copy()
    moved[[1, 2]] = moved[[2, 1]]
    assert memory.reached_rows(moved).tolist() == [False, False, True, False, False]


def test_drifted_estimate_keeps_the_recorded_row_flagged():
    memory = TargetMemory()
    memory.mark_reached(1, (9.0, 4.0))
    drifted = TARG_LOC.copy()
    drifted[1] = [12.0, 4.0]  # 3 m off, over the tolerance: fall back to the row id so the count stays right
    assert memory.reached_rows(drifted).tolist() == [False, True, False, False, False]


def test_from_params():
    memory = TargetMemory.from_params(params.load_params())
    assert (memory.tolerance, memory.same_target_toll, memory.n_targets) == (2.0, 1.0, 5)


def test_bad_arguments():
    memory = TargetMemory()
    with pytest.raises(IndexError):
        memory.mark_reached(5, (1.0, 1.0))
    with pytest.raises(ValueError):
        memory.state_cam(np.zeros((4, 2)), (0.0, 0.0))


def test_thesis_6_1_4_target_switch_through_the_allocator():
    """Two targets closer than targ_LOC_toll swap targ_LOC rows after one was reached (thesis 6.1.4).

    A = (10, 5) and B = (11.6, 5) are 1.6 m apart. targ_LOC is pre-initialised (6.3.1) with A on row 0 and B on
    row 1, and A is reached. Three noisy estimates (errors ~1 m, as with the 6.2 position noise) then pull row 0
    around B, after which clean sightings of A and B settle on the swapped rows: row 0 = B, row 1 = A.
    """
    a, b = (10.0, 5.0), (11.6, 5.0)
    alloc = TargetAllocator(buffer_matrix_length=2)
    alloc.preinitialise([a, b])
    memory = TargetMemory()
    memory.mark_reached(0, a)
    assert memory.reached_rows(alloc.targ_LOC)[:2].tolist() == [True, False]

    def sighting(xy):
        alloc.update([])  # break the buffer lines: exactly one targ_LOC update per sighting
        alloc.update([xy])
        alloc.update([xy])

    for xy in [(10.5, 5.9), (11.4, 6.7), (12.3, 6.0), a, b]:
        sighting(xy)
    np.testing.assert_allclose(alloc.targ_LOC[:2], [b, a])  # the rows' contents swapped

    # The thesis's row-index flag (thesis mode: by_row) now marks B (row 0) as reached and offers A again...
    thesis = TargetMemory(by_row=True)
    thesis.mark_reached(0, a)
    row_index_state = thesis.state_cam(alloc.targ_LOC, (10.0, 5.0))
    np.testing.assert_array_equal(row_index_state[0], [REACHED_FLAG, REACHED_FLAG])
    np.testing.assert_allclose(row_index_state[1], a)
    assert thesis.is_reached(0, alloc.targ_LOC) and not thesis.is_reached(1, alloc.targ_LOC)
    # ...the position-based flag follows the physical target A, now on row 1, and leaves B selectable.
    state = memory.state_cam(alloc.targ_LOC, (10.0, 5.0))
    np.testing.assert_array_equal(state[1], [REACHED_FLAG, REACHED_FLAG])
    np.testing.assert_allclose(state[0], b)
    assert memory.is_reached(1, alloc.targ_LOC) and not memory.is_reached(0, alloc.targ_LOC)
