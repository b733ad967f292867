"""The thesis's target layouts: where the five red cubes stand (table 5.4, section 6.1.2).

Pure functions of (scenario, seed); no simulator, pybullet or cv2, so the thesis package, the fast RL environment
and the simulator draw the same layouts. Frame: ``map`` (ENU, m), origin at the UAV spawn point.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np


XY = Tuple[float, float]

TARGET_EDGE_M = 1.0  # the targets are 1 m cubes (thesis 2.3)
# numpy random stream of the scattered layouts: np.random.default_rng([seed, STREAM_SCENARIO]). The world's
# heightmap, trees, textures and materials draw from streams 1-4 of the same seed.
STREAM_SCENARIO = 5


@dataclass(frozen=True)
class TargetLimits:
    """Workspace and target-placement limits of thesis table 5.4 (m, map frame).

    Targets are placed inside the workspace shrunk by the *_lim margins, i.e. x in [x_min + x_min_lim,
    x_max - x_max_lim] and y in [y_min + y_min_lim, y_max - y_max_lim], and any two targets differ by more than
    cubes_toll in x *and* in y (the thesis checks both coordinates).
    """

    x_min: float = -2.0
    x_max: float = 22.0
    y_min: float = -10.0
    y_max: float = 15.0
    x_min_lim: float = 5.0
    x_max_lim: float = 3.0
    y_min_lim: float = 3.0
    y_max_lim: float = 3.0
    cubes_toll: float = 2.5

    @property
    def target_box(self) -> Tuple[float, float, float, float]:
        """(x_lo, x_hi, y_lo, y_hi) of the area targets are placed in (m)."""
        return (self.x_min + self.x_min_lim, self.x_max - self.x_max_lim,
                self.y_min + self.y_min_lim, self.y_max - self.y_max_lim)


SCENARIOS: Tuple[str, ...] = ("scattered", "vineyard_row")
VINEYARD_ROW_START: XY = (4.0, -6.0)
VINEYARD_ROW_END: XY = (18.0, 10.0)


def scenario_positions(name: str, seed: int, limits: Optional[TargetLimits] = None, count: int = 5,
                       max_draws: int = 20000) -> List[XY]:
    """Target (x, y) positions in map (m) for a named scenario.

    ``scattered``: uniform in ``limits.target_box``, every pair more than ``cubes_toll`` apart in x and in y;
    reproducible from ``seed`` (rejection sampling, restarting when a partial layout leaves no room; raises
    RuntimeError after ``max_draws`` draws). ``vineyard_row``: ``count`` targets evenly spaced on the diagonal from
    (4, -6) to (18, 10) (thesis 6.1.2); the seed does not matter.
    """
    limits = limits if limits is not None else TargetLimits()
    if name == "scattered":
        return _scattered_positions(seed, limits, count, max_draws)
    if name == "vineyard_row":
        xs = np.linspace(VINEYARD_ROW_START[0], VINEYARD_ROW_END[0], count)
        ys = np.linspace(VINEYARD_ROW_START[1], VINEYARD_ROW_END[1], count)
        return [(float(x), float(y)) for x, y in zip(xs, ys)]
    raise ValueError(f"unknown scenario {name!r}; valid scenarios: {', '.join(SCENARIOS)}")


def _scattered_positions(seed: int, limits: TargetLimits, count: int, max_draws: int) -> List[XY]:
    x_lo, x_hi, y_lo, y_hi = limits.target_box
    if x_hi < x_lo or y_hi < y_lo:
        raise ValueError(f"empty target area {limits.target_box} from {limits}")
    rng = np.random.default_rng([check_seed(seed), STREAM_SCENARIO])
    toll = limits.cubes_toll
    placed: List[XY] = []
    fails_in_a_row = 0
    for _ in range(max_draws):
        if len(placed) == count:
            break
        x, y = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(y_lo, y_hi))
        if all(abs(x - px) > toll and abs(y - py) > toll for px, py in placed):
            placed.append((x, y))
            fails_in_a_row = 0
        else:
            fails_in_a_row += 1
            if fails_in_a_row > 200:  # the partial layout blocks the rest: start over
                placed.clear()
                fails_in_a_row = 0
    if len(placed) < count:
        raise RuntimeError(f"could not place {count} targets more than cubes_toll={toll} m apart in x and y inside "
                           f"{limits.target_box} within {max_draws} draws; relax the limits or the tolerance")
    return placed


def layout_violations(positions: Sequence[XY], limits: Optional[TargetLimits] = None) -> List[str]:
    """What is wrong with a target layout under ``limits`` (table 5.4): targets outside ``target_box``, and pairs
    not more than ``cubes_toll`` apart in x and in y; an empty list for a valid layout."""
    limits = limits if limits is not None else TargetLimits()
    x_lo, x_hi, y_lo, y_hi = limits.target_box
    problems = [f"target {i} at ({x:.2f}, {y:.2f}) is outside the target area {limits.target_box}"
                for i, (x, y) in enumerate(positions) if not (x_lo <= x <= x_hi and y_lo <= y <= y_hi)]
    for i, (xi, yi) in enumerate(positions):
        for j in range(i + 1, len(positions)):
            xj, yj = positions[j]
            if abs(xi - xj) <= limits.cubes_toll or abs(yi - yj) <= limits.cubes_toll:
                problems.append(f"targets {i} and {j} are not more than cubes_toll={limits.cubes_toll} m apart "
                                f"in x and in y")
    return problems


def check_seed(seed: int) -> int:
    """``seed`` as an int; ValueError unless it is a non-negative integer (numpy seeds must be)."""
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)
