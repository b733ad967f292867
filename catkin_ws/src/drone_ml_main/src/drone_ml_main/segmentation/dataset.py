"""Simulator-labelled segmentation data set (segmentation_model/gen_sim_dataset.py; beyond thesis 3.2.1): the whole
run and its CLI.

The thesis hand-annotated 55 frontal-camera snapshots. Here the simulated UAV is teleported through varied poses in
seeded scenes, and every frontal frame is written together with its exact mask from the renderer's segmentation
buffer. The idea is in three parts:

- :mod:`drone_ml_main.segmentation.sim_dataset`: the planner (which scenes, poses, target layouts and appearances,
  every draw from the data set's seed) and the renderer (uav_sim_bridge's PyBullet simulator and frontal camera).
- :mod:`drone_ml_main.segmentation.dataset_files`: the writer (the split folders, the PNGs, the staged replacement
  of a data set); needs no simulator.
- :mod:`drone_ml_main.segmentation.manifest`: the manifest's readers, for training and evaluation; needs no
  simulator.

This module ties them together (:func:`generate_dataset`, :func:`main`) and so needs the simulator; the names of the
three modules that tests and tools import from here stay importable from here. The output is byte-identical for a
seed.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path
from typing import Dict, Optional, Sequence

from tqdm import tqdm

from drone_ml_main.segmentation.dataset_files import (DEFAULT_DATASET_DIR, SPLITS, PathLike, check_out_dir, publish,
                                                     split_summary)
# the other modules' names re-exported (noqa F401) for the older imports from here (tests, tools, evaluate)
from drone_ml_main.segmentation.manifest import (DEFAULT_APPEARANCES, LEFT_OUT_APPEARANCE,  # noqa: F401
                                                 MANIFEST_FORMAT, MANIFEST_NAME, read_manifest,
                                                 read_weights_manifest, weights_manifest, weights_manifest_path)
from drone_ml_main.segmentation.sim_dataset import (DEFAULT_COUNTS, DEFAULT_FRAMES_PER_SCENE,  # noqa: F401
                                                    KIND_SHARES, MAX_SEED, SCENES_PER_SEED, SPLIT_SEED_BASE,
                                                    TRAINING_APPEARANCES, FramePlan, RenderedFrame, dataset_header,
                                                    generate_split, kind_schedule, render_frame, scene_seed)
from uav_sim_bridge.world.appearance import appearance


DEFAULT_OUT_DIR: Path = DEFAULT_DATASET_DIR


def generate_dataset(out_dir: PathLike = DEFAULT_OUT_DIR, seed: int = 0, counts: Optional[Dict[str, int]] = None,
                     frames_per_scene: int = DEFAULT_FRAMES_PER_SCENE, force: bool = False,
                     progress: bool = True, cache_dir: Optional[PathLike] = None,
                     appearances: Sequence[str] = DEFAULT_APPEARANCES) -> Dict[str, object]:
    """Generate the splits in ``counts`` (default DEFAULT_COUNTS; a split with 0 frames is skipped) into ``out_dir``.

    Frames are rendered into a staging folder next to ``out_dir`` and moved into place when every split is done,
    the manifest last, so an interrupted run leaves no half data set behind. Raises FileExistsError when
    ``out_dir`` is not empty, unless ``force``: then its train/, val/, test/ and manifest.json are replaced
    (anything else in it is left alone). ``cache_dir``: the simulator's texture cache, ``appearances``: the presets
    the scenes cycle through (see generate_split).
    Returns the manifest (also written as ``out_dir``/manifest.json).
    """
    counts = dict(DEFAULT_COUNTS if counts is None else counts)
    unknown = set(counts) - set(SPLITS)
    if unknown:
        raise ValueError(f"unknown split(s) {sorted(unknown)}; expected {SPLITS}")
    if any(c < 0 for c in counts.values()):
        raise ValueError(f"frame counts must be >= 0, got {counts}")
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"seed must be in 0..{MAX_SEED}, got {seed}")
    appearances = tuple(appearances)
    if not appearances:
        raise ValueError("need at least one appearance")
    for name in appearances:
        appearance(name)  # ValueError naming the presets
    out = Path(out_dir)
    check_out_dir(out, force)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
    started = time.monotonic()
    try:
        manifest = dataset_header(seed, frames_per_scene, appearances)
        total = sum(counts.values())
        with tqdm(total=total, desc="frames", unit="frame", disable=not progress) as bar:
            for split in SPLITS:
                if counts.get(split, 0) == 0:
                    continue
                bar.set_postfix(split=split)
                part = generate_split(staging / split, split, counts[split], seed, frames_per_scene, cache_dir,
                                      progress=bar, appearances=appearances)
                part["summary"] = split_summary(part["frames"])  # type: ignore[arg-type]
                manifest["splits"][split] = part  # type: ignore[index]
        publish(staging, out, manifest, force)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    if progress:
        tqdm.write(f"wrote {total} frames to {out} in {time.monotonic() - started:.1f} s")
    return manifest


def main(argv: Optional[Sequence[str]] = None) -> None:
    """CLI of segmentation_model/gen_sim_dataset.py (see --help)."""
    parser = argparse.ArgumentParser(
        prog="gen_sim_dataset.py",
        description="Render a simulator-labelled segmentation data set: frontal-camera frames (imageN.png, BGR) and "
                    "exact target masks (maskN.png, 255 = target) in train/val/test splits from disjoint scenes.")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT_DIR, help="output folder (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help=f"data-set seed, 0..{MAX_SEED} (default: %(default)s)")
    for split in SPLITS:
        parser.add_argument(f"--{split}", type=int, default=DEFAULT_COUNTS[split],
                            help=f"{split} frames (default: %(default)s)")
    parser.add_argument("--frames-per-scene", type=int, default=DEFAULT_FRAMES_PER_SCENE,
                        help="frames rendered in one seeded scene before the next (default: %(default)s)")
    parser.add_argument("--appearances", default=",".join(DEFAULT_APPEARANCES),
                        help="comma-separated presets the scenes cycle through, or 'training' for those of the "
                             f"shipped weights ({','.join(TRAINING_APPEARANCES)}); default: %(default)s")
    parser.add_argument("--force", action="store_true", help="replace the splits and manifest of a non-empty --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        generate_dataset(args.out, args.seed, {s: getattr(args, s) for s in SPLITS}, args.frames_per_scene,
                         force=args.force, progress=not args.quiet,
                         appearances=(TRAINING_APPEARANCES if args.appearances == "training"
                                      else args.appearances.split(",")))
    except (FileExistsError, ValueError) as exc:
        raise SystemExit(f"gen_sim_dataset: error: {exc}") from exc
