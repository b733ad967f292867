"""The one row/target matcher of the summary, the plots and the markers (minimum total distance, one to one)."""
import math

import numpy as np

from drone_ml_main.results.matching import match_rows, position_rows, rows_to_cubes


TRUE = [(4.0, -6.0), (7.5, -2.0), (11.0, 2.0), (14.5, 6.0), (18.0, 10.0)]


def test_rows_holding_a_position():
    rows = [[0.0, 0.0], [100.0, 100.0], [1.0, 0.0], [0.0, -1.0], [float("nan"), 1.0], [100.0, 3.0]]
    assert position_rows(rows).tolist() == [False, False, True, True, False, True]


def test_filled_rows_matched_one_to_one_by_total_distance():
    loc = [[7.4, -2.1], [4.1, -5.9], [0.0, 0.0], [18.2, 9.9], [11.1, 2.2]]
    assert match_rows(loc, TRUE) == [1, 0, 4, -1, 3]  # row 2 empty: cube 3 (14.5, 6) unmatched
    # two rows near one cube: the nearer keeps it, the other takes the next cube
    assert match_rows([[4.0, -6.0], [4.3, -5.7]], TRUE[:2]) == [0, 1]
    rows = match_rows([[4.0, -6.0], [4.2, -5.8], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]], TRUE)
    assert rows[0] == 0 and rows.count(1) == 1 and rows.count(-1) == 3


def test_the_minimum_is_over_the_total_not_greedy():
    # greedy (nearest pair first) would give cube 0 row 0 (0.9 m) and leave cube 1 with row 1 (3.1 m): 4.0 m;
    # the total minimum crosses them: 1.1 m + 1.1 m
    truth = [(0.0, 0.0), (2.0, 0.0)]
    loc = [[0.9, 0.0], [-1.1, 0.0]]
    assert match_rows(loc, truth) == [1, 0]


def test_unknown_cubes_and_more_rows_than_cubes():
    assert match_rows([[4.0, -6.0], [50.0, 50.0]], [(4.0, -6.0)]) == [0]
    assert match_rows([[4.0, -6.0]], [(math.nan, math.nan), (4.1, -6.0)]) == [-1, 0]
    assert match_rows([], TRUE) == [-1] * 5
    assert match_rows(np.zeros((5, 2)), TRUE) == [-1] * 5


def test_include_empty_gives_every_cube_a_row_the_summary_rule():
    loc = [[4.1, -6.0], [0.0, 0.0], [11.0, 2.1], [0.0, 0.0], [0.0, 0.0]]
    rows = match_rows(loc, TRUE, include_empty=True)
    assert rows[0] == 0 and rows[2] == 2 and sorted(rows) == [0, 1, 2, 3, 4]
    assert match_rows(loc, TRUE)[1] == -1  # without: the cube never located has no row


def test_rows_to_cubes_by_cube_index():
    truth = {0: TRUE[0], 1: TRUE[1], 4: TRUE[4]}
    assert rows_to_cubes([[18.0, 10.0], [4.0, -6.0]], truth) == {0: 4, 1: 0}
    assert rows_to_cubes([[4.0, -6.0], [0.0, 0.0]], {0: TRUE[0], 1: None}) == {0: 0}
    assert rows_to_cubes([[1.0, 1.0]], {}) == {}


def test_events_match_cubes_one_to_one_within_the_radius() -> None:
    from drone_ml_main.results.matching import match_events

    cubes = [(0.0, 0.0), (0.8, 0.0), (5.0, 5.0)]
    # one event between the two close cubes: it counts for the nearer one only
    assert match_events([(0.3, 0.0)], cubes, 1.0) == [0, -1, -1]
    # two events near the pair: each cube gets its own, the far cube none; an event beyond the radius never counts
    assert match_events([(0.75, 0.1), (0.1, 0.0), (5.0, 6.5)], cubes, 1.0) == [1, 0, -1]
    # more pairs beat a smaller total distance: both close cubes matched, though event 0 is nearest to cube 1
    assert match_events([(0.7, 0.0), (1.5, 0.0)], cubes, 1.0) == [0, 1, -1]
    assert match_events([(float("nan"), 0.0)], cubes, 1.0) == [-1, -1, -1]
    assert match_events(np.zeros((0, 2)), cubes, 1.0) == [-1, -1, -1]
