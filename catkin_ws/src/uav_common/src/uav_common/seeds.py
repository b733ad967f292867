"""Which world seeds are for what: the worlds a model has seen never carry a reported figure (docs/evaluation.md).

A world seed fixes the terrain, trees, textures and target layout of a simulated field (episode n of a mission
flies layout seed + n - 1). The ranges below never overlap, and a test checks them against the manifest shipped
with the U-Net weights:

- ``EVALUATION``: missions, mission benchmarks, RL evaluation in the simulator, the mission tests and goldens.
  Every figure in docs/evaluation.md comes from these worlds.
- ``SEGMENTATION``: the scenes of the segmentation data sets (train, val and test each in their own hundred
  million, see drone_ml_main.segmentation.dataset).
- ``DEVELOPMENT``: anything below the evaluation range: unit tests, examples, quick manual runs. Allowed
  everywhere, reported as such, never a result.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple


@dataclass(frozen=True)
class SeedRange:
    """Seeds ``start`` <= s < ``stop`` used for ``purpose``."""

    name: str
    start: int
    stop: int
    purpose: str

    def __contains__(self, seed: object) -> bool:
        return isinstance(seed, int) and self.start <= seed < self.stop

    def overlaps(self, other: "SeedRange") -> bool:
        return self.start < other.stop and other.start < self.stop

    def seeds(self, count: int, offset: int = 0) -> range:
        """``count`` consecutive seeds from ``start + offset``; ValueError if they leave the range."""
        first = self.start + offset
        if count < 0 or offset < 0 or first + count > self.stop:
            raise ValueError(f"{count} {self.name} seeds from offset {offset} leave {self.start}..{self.stop - 1}")
        return range(first, first + count)


DEVELOPMENT = SeedRange("development", 0, 10_000, "unit tests, examples, manual runs (never a reported figure)")
EVALUATION = SeedRange("evaluation", 10_000, 1_000_000,
                       "missions, benchmarks, RL evaluation in the simulator, mission tests, goldens")
SEGMENTATION = SeedRange("segmentation", 100_000_000, 400_000_000, "scenes of the segmentation data sets")

#: First scene seed of each data-set split (a split spans SEGMENTATION_SPLIT_SPAN seeds).
SEGMENTATION_SPLIT_BASE: Dict[str, int] = {"train": 100_000_000, "val": 200_000_000, "test": 300_000_000}
SEGMENTATION_SPLIT_SPAN = 100_000_000

RANGES: Tuple[SeedRange, ...] = (DEVELOPMENT, EVALUATION, SEGMENTATION)


def range_of(seed: int) -> str:
    """Name of the range ``seed`` lies in ("other" for one above every range)."""
    for r in RANGES:
        if seed in r:
            return r.name
    return "other"
