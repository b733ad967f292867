"""The thesis's target layouts (table 5.4, section 6.1.2): limits, reproducibility, the vineyard row."""
from __future__ import annotations

from typing import Sequence, Tuple

import numpy as np
import pytest

from uav_common.scenarios import SCENARIOS, TargetLimits, layout_violations, scenario_positions


def _assert_valid_layout(positions: Sequence[Tuple[float, float]], limits: TargetLimits) -> None:
    assert len(positions) == 5
    assert layout_violations(positions, limits) == []


def test_layout_violations_names_targets_outside_and_pairs_too_close() -> None:
    limits = TargetLimits()
    assert layout_violations([(5.0, 0.0), (9.0, 4.0)], limits) == []
    problems = layout_violations([(5.0, 0.0), (7.0, 6.0), (30.0, 9.0)], limits)
    assert len(problems) == 2, problems
    assert "target 2" in problems[0] and "outside" in problems[0]
    assert "targets 0 and 1" in problems[1] and "cubes_toll=2.5" in problems[1]


def test_target_limits_are_thesis_table_5_4() -> None:
    assert TargetLimits().target_box == (3.0, 19.0, -7.0, 12.0)
    assert TargetLimits().cubes_toll == 2.5


def test_scattered_respects_limits_and_cubes_toll_and_is_reproducible() -> None:
    limits = TargetLimits()
    layouts = [scenario_positions("scattered", seed) for seed in range(30)]
    for layout in layouts:
        _assert_valid_layout(layout, limits)
    assert scenario_positions("scattered", 4) == layouts[4]
    assert len({tuple(layout) for layout in layouts}) == len(layouts)


def test_scattered_uses_the_given_limits() -> None:
    limits = TargetLimits(x_min=0.0, x_max=30.0, x_min_lim=2.0, x_max_lim=2.0, cubes_toll=4.0)
    for seed in range(10):
        _assert_valid_layout(scenario_positions("scattered", seed, limits), limits)
    with pytest.raises(RuntimeError, match="cubes_toll"):
        scenario_positions("scattered", 0, TargetLimits(cubes_toll=5.0), max_draws=3000)


def test_vineyard_row_is_evenly_spaced_on_the_diagonal() -> None:
    row = scenario_positions("vineyard_row", 0)
    assert row[0] == pytest.approx((4.0, -6.0)) and row[-1] == pytest.approx((18.0, 10.0))
    pts = np.array(row)
    steps = np.diff(pts, axis=0)
    np.testing.assert_allclose(steps, np.tile(steps[0], (4, 1)), atol=1e-12)
    assert row == scenario_positions("vineyard_row", 99)
    _assert_valid_layout(row, TargetLimits())


def test_unknown_scenario_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError) as info:
        scenario_positions("orchard", 0)
    for name in SCENARIOS:
        assert name in str(info.value)
