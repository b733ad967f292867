"""Evaluation worlds are never training worlds (docs/evaluation.md, "Evaluation"): the seed ranges, the shipped U-Net's
manifest and every tool that flies missions for a figure."""
from __future__ import annotations


import pytest

from drone_ml_main.rl import evaluate as rl_evaluate
from drone_ml_main.segmentation import dataset
from drone_ml_main.segmentation.unet import SHIPPED_MODELS
from uav_common import seeds

from agri_uav import benchmark_missions, goldens, mission


def test_the_ranges_do_not_overlap_and_the_splits_lie_in_the_segmentation_range() -> None:
    for a in seeds.RANGES:
        for b in seeds.RANGES:
            assert a is b or not a.overlaps(b), (a, b)
    for split in dataset.SPLITS:
        first = dataset.scene_seed(split, 0, 0)
        last = dataset.scene_seed(split, dataset.MAX_SEED, dataset.SCENES_PER_SEED - 1)
        assert first in seeds.SEGMENTATION and last in seeds.SEGMENTATION, (split, first, last)
        assert seeds.range_of(first) == seeds.range_of(last) == "segmentation"


@pytest.mark.parametrize("name", SHIPPED_MODELS)
def test_the_shipped_weights_were_trained_on_no_evaluation_world(name: str) -> None:
    manifest = dataset.read_weights_manifest(SHIPPED_MODELS[name].path)
    assert manifest is not None, f"no manifest next to {SHIPPED_MODELS[name].path}"
    scenes = [s for split in ("train", "val") for s in manifest["scene_seeds"][split]]
    assert len(scenes) >= 10, manifest["scene_seeds"]
    assert all(s in seeds.SEGMENTATION for s in scenes), scenes
    assert not any(s in seeds.EVALUATION for s in scenes)
    assert manifest["left_out_appearance"] == dataset.LEFT_OUT_APPEARANCE
    assert dataset.LEFT_OUT_APPEARANCE not in manifest["appearances"], manifest["appearances"]


def test_missions_benchmarks_goldens_and_rl_evaluation_fly_evaluation_worlds() -> None:
    assert mission.parse([]).seed in seeds.EVALUATION
    bench = benchmark_missions.parse(["--n", "20"])
    assert all(s in seeds.EVALUATION for s in bench.seeds), bench.seeds
    for name, argv in goldens.CASES.items():
        assert int(argv[argv.index("--seed") + 1]) in seeds.EVALUATION, name
    assert rl_evaluate.DEFAULT_SEED in seeds.EVALUATION


def test_a_training_scene_seed_is_refused_before_anything_starts(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as exc:
        mission.parse(["--seed", str(dataset.scene_seed("train", 0, 3))])
    assert exc.value.code == 2
    assert "segmentation data-set scene" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        benchmark_missions.parse(["--n", "3", "--first-seed", "5"])
