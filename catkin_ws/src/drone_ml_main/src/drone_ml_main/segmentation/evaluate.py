"""``make eval-segmentation``: quality and speed of the shipped U-Net on held-out simulator scenes.

Quality is measured on the test split of the data set (``<data>/test``, written by segmentation.dataset from scene
seeds no training or validation frame uses). When the data set has no test split, a fresh one is rendered into a
temporary folder from the test scene seeds of ``--seed`` (dataset.scene_seed: disjoint from every training scene):
only then does the evaluation need the simulator.

Figures (a pixel is target when the thesis mask, probability x 255, is >= 200; ground truth: mask PNG >= 128):

- ``iou``: target-class IoU pooled over the split, sum |P & T| / sum |P | T| (the semantic-segmentation
  convention); ``iou_per_frame_mean``: the mean of the per-frame IoU over the frames that contain a target (small,
  far targets weigh as much as near ones, so it is the stricter of the two). Both are checked against the bar.
- ``dice``: pooled Dice (2 sum |P & T| / (sum |P| + sum |T|)); ``pixel_accuracy``: right labels / all pixels, pooled
  (thesis 3.2.4 accuracy).
- ``target_recall``: object recall pooled over the split (segmentation.count_found_objects: a true target of >= 20
  pixels is found when an external contour of the prediction covers a pixel of it or its centroid).
- ``object_precision``: predicted regions (filled external contours of >= 20 pixels) that touch a true target, over
  all such regions; ``false_target_frames``: target-free frames with such a region.
- ``ms_per_frame`` / ``p50_ms`` / ``p95_ms``: wall time of segmentation.predict_mask (preprocess, forward, mask) per
  168 x 112 frame on one CPU thread (torch.set_num_threads(1)), after a warm-up, over >= 200 calls cycling through
  the test frames. The model runs as the live node runs it (unet.prepare_for_inference: eval mode, channels-last memory
  format, which the CPU convolution and pooling kernels process markedly faster, and a frozen TorchScript graph);
  ``ms_per_frame_nchw`` is the same figure for the model exactly as segmentation.load_model returns it.
- ``latency_beside`` (with ``--beside``): ms per frame of this model and the others named, measured in turns
  (``small`` vs ``thesis64``: a ratio from one run, as this shared machine's load varies from minute to minute).

Per appearance (``presets``): the same test scenes (test scene seeds of ``--seed``) rendered under every preset of
uav_sim_bridge.world.appearance, with ``iou``, ``target_recall``, ``object_precision`` and ``ms_per_frame`` for each;
``left_out_preset`` names the preset the weights never saw in training (from their manifest, see
segmentation.train), so its row measures generalisation to a new look.

The script only reports: it exits 0 whatever the figures are and prints PASS / FAIL per bar.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import cv2
import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.segmentation.dataset import generate_dataset
from drone_ml_main.segmentation.manifest import read_manifest, read_weights_manifest
from drone_ml_main.segmentation.runtimes import RUNTIMES
from drone_ml_main.segmentation.train import DEFAULT_DATA_DIR, MASK_PNG_THRESHOLD, find_pairs
from drone_ml_main.segmentation.unet import (DEFAULT_MODEL_NAME, SHIPPED_MODELS, TARGET_THRESHOLD, binary_mask,
                                             checkpoint_name, checkpoint_path, count_found_objects, count_parameters,
                                             load_checkpoint, load_inference_model, predict_mask)
from uav_sim_bridge.world.appearance import APPEARANCES


PathLike = Union[str, os.PathLike]

DEFAULT_REPORT_PATH: Path = Path("runs") / "segmentation_eval.json"
DEFAULT_TEST_FRAMES: int = 60
MIN_LATENCY_FRAMES: int = 200
OBJECT_MIN_PIXELS: int = 20

#: (report key, bar, higher is better): the quality bars of docs/evaluation.md's segmentation section.
BARS: Tuple[Tuple[str, float, bool], ...] = (
    ("iou", 0.95, True),
    ("iou_per_frame_mean", 0.90, True),
    ("target_recall", 0.98, True),
    ("ms_per_frame", 5.0, False),
)


def default_report_path(model: PathLike) -> Path:
    """runs/segmentation_eval.json for the default U-Net, runs/segmentation_eval_NAME.json for another shipped one,
    runs/segmentation_eval_file_STEM.json for any other checkpoint file."""
    name = checkpoint_name(model)
    if name == DEFAULT_MODEL_NAME:
        return DEFAULT_REPORT_PATH
    tag = name if name in SHIPPED_MODELS else f"file_{Path(name).stem}"  # never a shipped one's report
    return DEFAULT_REPORT_PATH.with_name(f"{DEFAULT_REPORT_PATH.stem}_{tag}.json")


def load_split(split_dir: PathLike) -> Tuple[List[np.ndarray], List[np.ndarray]]:
    """BGR images and boolean masks (PNG >= 128) of a split folder (images/imageN.png, masks/maskN.png)."""
    images, masks = [], []
    for _n, image_path, mask_path in find_pairs(split_dir):
        image = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
        mask = cv2.imread(str(mask_path), cv2.IMREAD_GRAYSCALE)
        if image is None or mask is None:
            raise ValueError(f"OpenCV cannot read {image_path if image is None else mask_path}")
        images.append(image)
        masks.append(mask >= MASK_PNG_THRESHOLD)
    return images, masks


def _predicted_regions(pred: np.ndarray) -> List[np.ndarray]:
    """Filled external contours of a boolean prediction with >= OBJECT_MIN_PIXELS pixels, as boolean masks."""
    contours, _ = cv2.findContours(pred.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    regions = []
    for contour in contours:
        filled = np.zeros(pred.shape, dtype=np.uint8)
        cv2.drawContours(filled, [contour], -1, color=1, thickness=cv2.FILLED)
        region = filled.astype(bool)
        if np.count_nonzero(region) >= OBJECT_MIN_PIXELS:
            regions.append(region)
    return regions


def quality(predictions: Sequence[np.ndarray], truths: Sequence[np.ndarray]) -> Dict[str, float]:
    """The quality figures of the module doc for boolean predictions and ground truths (same order, same shapes)."""
    if len(predictions) != len(truths) or not truths:
        raise ValueError(f"need as many predictions as ground truths (> 0), got {len(predictions)}, {len(truths)}")
    inter = union = pred_sum = true_sum = correct = pixels = 0
    found = total = regions = regions_on_target = false_frames = 0
    per_frame_iou: List[float] = []
    per_frame_dice: List[float] = []
    for pred, true in zip(predictions, truths):
        i, u = int(np.count_nonzero(pred & true)), int(np.count_nonzero(pred | true))
        p, t = int(np.count_nonzero(pred)), int(np.count_nonzero(true))
        inter, union, pred_sum, true_sum = inter + i, union + u, pred_sum + p, true_sum + t
        correct += int(np.count_nonzero(pred == true))
        pixels += true.size
        if t:
            per_frame_iou.append(i / u)
            per_frame_dice.append(2.0 * i / (p + t))
        f, n = count_found_objects(pred, true, OBJECT_MIN_PIXELS)
        found, total = found + f, total + n
        frame_regions = _predicted_regions(pred)
        regions += len(frame_regions)
        regions_on_target += sum(1 for r in frame_regions if np.any(r & true))
        if not t and frame_regions:
            false_frames += 1
    nan = float("nan")
    return {
        "iou": 1.0 if union == 0 else inter / union,
        "iou_per_frame_mean": float(np.mean(per_frame_iou)) if per_frame_iou else nan,
        "iou_per_frame_min": float(np.min(per_frame_iou)) if per_frame_iou else nan,
        "dice": 1.0 if pred_sum + true_sum == 0 else 2.0 * inter / (pred_sum + true_sum),
        "dice_per_frame_mean": float(np.mean(per_frame_dice)) if per_frame_dice else nan,
        "pixel_accuracy": correct / pixels,
        "target_recall": nan if total == 0 else found / total,
        "objects_found": found,
        "objects_total": total,
        "object_precision": nan if regions == 0 else regions_on_target / regions,
        "false_target_frames": false_frames,
        "n_frames": len(truths),
        "n_frames_with_target": len(per_frame_iou),
    }


def measure_latency(model: nn.Module, frames: Sequence[np.ndarray], calls: int = MIN_LATENCY_FRAMES,
                    warmup: int = 20, threads: int = 1) -> Dict[str, float]:
    """predict_mask wall time per frame (ms) on ``threads`` torch threads: mean, p50, p95, max over ``calls``."""
    if not frames or calls < 1:
        raise ValueError("need at least one frame and one call")
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for k in range(warmup):
            predict_mask(model, frames[k % len(frames)])
        times = np.empty(calls)
        for k in range(calls):
            start = time.perf_counter()
            predict_mask(model, frames[k % len(frames)])
            times[k] = time.perf_counter() - start
    finally:
        torch.set_num_threads(before)
    ms = times * 1000.0
    return {"ms_per_frame": float(ms.mean()), "p50_ms": float(np.percentile(ms, 50)),
            "p95_ms": float(np.percentile(ms, 95)), "max_ms": float(ms.max()), "latency_calls": calls,
            "threads": threads}


def latency_beside(models: Sequence[PathLike], frames: Sequence[np.ndarray], rounds: int = 2,
                   calls: int = MIN_LATENCY_FRAMES, threads: int = 1) -> Dict[str, List[float]]:
    """Mean predict_mask ms per frame of each model (file or shipped name), the models taking turns for ``rounds``
    rounds of ``calls`` calls each, so that their figures share the machine's load and compare as ratios."""
    loaded = {checkpoint_name(m): load_inference_model(m)[0] for m in models}
    figures: Dict[str, List[float]] = {name: [] for name in loaded}
    for _round in range(rounds):
        for name, model in loaded.items():
            figures[name].append(measure_latency(model, frames, calls, threads=threads)["ms_per_frame"])
    return figures


def compare_runtimes(model: Optional[PathLike], frames: Sequence[np.ndarray], rounds: int = 2,
                     calls: int = MIN_LATENCY_FRAMES, threads: int = 1) -> Dict[str, object]:
    """The U-Net on each runtime (segmentation.runtimes) on the same frames: how its masks differ from torch's
    (target pixels, mask levels) and each runtime's predict_mask ms per frame, measured in turns for ``rounds``
    rounds so that the figures share the machine's load and compare as a ratio."""
    loaded = {runtime: load_inference_model(model, runtime=runtime)[0] for runtime in RUNTIMES}
    reference = [predict_mask(loaded["torch"], frame) for frame in frames]
    agreement: Dict[str, object] = {}
    for runtime, net in loaded.items():
        masks = [predict_mask(net, frame) for frame in frames]
        agreement[runtime] = {
            "target_pixels_differing": int(sum((binary_mask(a) != binary_mask(b)).sum()
                                               for a, b in zip(reference, masks))),
            "frames_differing": int(sum(bool((a != b).any()) for a, b in zip(reference, masks))),
            "max_mask_level_difference": int(max(np.abs(a.astype(int) - b.astype(int)).max()
                                                 for a, b in zip(reference, masks)))}
    ms: Dict[str, List[float]] = {runtime: [] for runtime in loaded}
    for _round in range(rounds):
        for runtime, net in loaded.items():
            ms[runtime].append(measure_latency(net, frames, calls, threads=threads)["ms_per_frame"])
    means = {runtime: float(np.mean(v)) for runtime, v in ms.items()}
    return {"frames": len(frames), "agreement_with_torch": agreement, "ms_per_frame": means, "ms_per_round": ms,
            "speedup_over_torch": {r: means["torch"] / m for r, m in means.items()}}


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _scene_seeds(manifest: Optional[Dict[str, object]], split: str) -> Optional[List[int]]:
    if not manifest or split not in manifest.get("splits", {}):  # type: ignore[operator]
        return None
    return [int(s) for s in manifest["splits"][split]["scene_seeds"]]  # type: ignore[index]


def evaluate_model(model_path: Optional[PathLike] = None, data_dir: PathLike = DEFAULT_DATA_DIR, seed: int = 0,
                   test_frames: int = DEFAULT_TEST_FRAMES, latency_calls: int = MIN_LATENCY_FRAMES,
                   threads: int = 1, progress: bool = True, beside: Sequence[PathLike] = (),
                   runtimes: bool = False) -> Dict[str, object]:
    """The evaluation report (see the module doc) of the checkpoint at ``model_path``, a file or a shipped model's
    name (default: ``small``, the shipped weights); with ``beside`` (files or names) also ``latency_beside``: the
    ms per frame of this model and those, measured in turns on the test frames (:func:`latency_beside`); with
    ``runtimes`` also ``runtimes``: torch against onnxruntime on the test frames (:func:`compare_runtimes`)."""
    model_file = checkpoint_path(model_path)
    model, meta = load_inference_model(model_file)
    data = Path(data_dir)
    test_dir = data / "test"
    with tempfile.TemporaryDirectory(prefix="seg_eval_") as tmp:
        if test_dir.is_dir() and any(test_dir.glob("images/image*.png")):
            source = str(test_dir)
            test_manifest = read_manifest(data)
        else:
            if progress:
                tqdm.write(f"no test split in {data}: rendering {test_frames} fresh test frames (seed {seed})")
            test_manifest = generate_dataset(Path(tmp) / "fresh", seed, {"test": test_frames}, progress=progress)
            test_dir = Path(tmp) / "fresh" / "test"
            source = f"generated (segmentation.dataset seed {seed}, test scenes)"
        images, truths = load_split(test_dir)
        before = torch.get_num_threads()
        torch.set_num_threads(threads)
        try:
            predictions = [binary_mask(predict_mask(model, image), TARGET_THRESHOLD)
                           for image in tqdm(images, desc="test frames", unit="frame", disable=not progress)]
        finally:
            torch.set_num_threads(before)
    report: Dict[str, object] = dict(quality(predictions, truths))
    report.update(measure_latency(model, images, max(latency_calls, MIN_LATENCY_FRAMES), threads=threads))
    # For callers that use load_model as it is (contiguous NCHW weights): reported, not the bar's figure.
    plain = measure_latency(load_checkpoint(model_file)[0], images, max(latency_calls, MIN_LATENCY_FRAMES),
                            threads=threads)
    report["ms_per_frame_nchw"] = plain["ms_per_frame"]
    if runtimes:
        report["runtimes"] = compare_runtimes(model_file, images, calls=max(latency_calls, MIN_LATENCY_FRAMES),
                                              threads=threads)
    if beside:
        report["latency_beside"] = latency_beside([model_file, *beside], images,
                                                  calls=max(latency_calls, MIN_LATENCY_FRAMES), threads=threads)

    test_seeds = _scene_seeds(test_manifest, "test")
    train_data = meta.get("data_dir")
    train_manifest = read_manifest(train_data) if isinstance(train_data, str) and Path(train_data).is_dir() else None
    train_seeds = _scene_seeds(train_manifest, "train")
    val_seeds = _scene_seeds(train_manifest, "val")
    disjoint: Optional[bool] = None
    if test_seeds is not None and train_seeds is not None:
        disjoint = not (set(test_seeds) & (set(train_seeds) | set(val_seeds or [])))
    report.update({
        "model": str(model_file), "model_name": checkpoint_name(model_file), "parameters": count_parameters(model),
        "base_channels": model.base_channels,
        "max_feature_maps": model.max_channels, "memory_format": "channels_last", "frozen_graph": True,
        "checkpoint_epoch": meta.get("epoch"), "checkpoint_val_iou": meta.get("val_iou"),
        "test_source": source, "test_scene_seeds": test_seeds, "scene_seeds_disjoint_from_training": disjoint,
        "threshold": TARGET_THRESHOLD, "object_min_pixels": OBJECT_MIN_PIXELS,
        "torch": str(torch.__version__), "cpu": _cpu_name(),
    })
    report["bars"] = _bars(report)
    return report


def _bars(figures: Dict[str, object]) -> Dict[str, Dict[str, object]]:
    return {key: {"value": figures.get(key), "bar": bar, "higher_is_better": higher,
                  "pass": bool(figures[key] >= bar if higher else figures[key] <= bar)  # type: ignore[operator]
                  if isinstance(figures.get(key), float) and math.isfinite(figures[key]) else False}  # type: ignore
            for key, bar, higher in BARS if key in figures}


def evaluate_presets(model_path: Optional[PathLike] = None, seed: int = 0, test_frames: int = DEFAULT_TEST_FRAMES,
                     presets: Sequence[str] = tuple(APPEARANCES), threads: int = 1,
                     progress: bool = True) -> Dict[str, object]:
    """Figures per appearance preset on the same freshly rendered test scenes (see the module doc)."""
    model_file = checkpoint_path(model_path)
    model, _meta = load_inference_model(model_file)
    manifest = read_weights_manifest(model_file)
    rows: Dict[str, Dict[str, object]] = {}
    with tempfile.TemporaryDirectory(prefix="seg_eval_presets_") as tmp:
        for name in presets:
            generated = generate_dataset(Path(tmp) / name, seed, {"test": test_frames}, progress=False,
                                         appearances=(name,))
            images, truths = load_split(Path(tmp) / name / "test")
            with _threads(threads):
                predictions = [binary_mask(predict_mask(model, image), TARGET_THRESHOLD)
                               for image in tqdm(images, desc=name, unit="frame", disable=not progress)]
            figures = quality(predictions, truths)
            latency = measure_latency(model, images, MIN_LATENCY_FRAMES, threads=threads)
            rows[name] = {"iou": figures["iou"], "iou_per_frame_mean": figures["iou_per_frame_mean"],
                          "target_recall": figures["target_recall"], "object_precision": figures["object_precision"],
                          "ms_per_frame": latency["ms_per_frame"], "n_frames": figures["n_frames"]}
            rows[name]["bars"] = _bars(rows[name])
            test_seeds = _scene_seeds(generated, "test")
    trained_on = (manifest or {}).get("appearances")
    return {"presets": rows, "preset_test_scene_seeds": test_seeds,
            "trained_on_presets": trained_on, "left_out_preset": (manifest or {}).get("left_out_appearance")}


class _threads:
    """torch.set_num_threads(n) for a with-block."""

    def __init__(self, n: int) -> None:
        self.n, self.before = n, torch.get_num_threads()

    def __enter__(self) -> None:
        torch.set_num_threads(self.n)

    def __exit__(self, *exc: object) -> None:
        torch.set_num_threads(self.before)


def format_table(report: Dict[str, object]) -> str:
    """Human-readable table of the report, with PASS / FAIL per bar."""
    bars: Dict[str, Dict[str, object]] = report["bars"]  # type: ignore[assignment]
    rows = [
        ("iou (pooled over the split)", "iou", "{:.4f}"),
        ("iou (mean over frames with a target)", "iou_per_frame_mean", "{:.4f}"),
        ("iou (worst frame with a target)", "iou_per_frame_min", "{:.4f}"),
        ("dice (pooled)", "dice", "{:.4f}"),
        ("pixel accuracy (pooled)", "pixel_accuracy", "{:.5f}"),
        ("target recall (objects >= 20 px)", "target_recall", "{:.4f}"),
        ("object precision", "object_precision", "{:.4f}"),
        ("target-free frames with a false target", "false_target_frames", "{}"),
        ("ms per frame (mean, 1 thread)", "ms_per_frame", "{:.2f}"),
        ("ms per frame (p95, 1 thread)", "p95_ms", "{:.2f}"),
        ("ms per frame (mean, plain NCHW load_model)", "ms_per_frame_nchw", "{:.2f}"),
    ]
    lines = [f"U-Net {report['model']} ({report['parameters']} parameters, max {report['max_feature_maps']} "
             f"feature maps)",
             f"test frames: {report['n_frames']} ({report['n_frames_with_target']} with a target, "
             f"{report['objects_total']} objects), source: {report['test_source']}",
             f"{'figure':<42} {'value':>9}  {'bar':>8}  result", "-" * 72]
    for label, key, fmt in rows:
        value = report[key]
        text = fmt.format(value) if isinstance(value, (int, float)) and not (
            isinstance(value, float) and math.isnan(value)) else "n/a"
        bar = bars.get(key)
        if bar is None:
            lines.append(f"{label:<42} {text:>9}")
        else:
            sign = ">=" if bar["higher_is_better"] else "<="
            limit = f"{bar['bar']:.2f}" if bar["bar"] < 1 else f"{bar['bar']:g}"
            lines.append(f"{label:<42} {text:>9}  {sign}{limit:>6}  {'PASS' if bar['pass'] else 'FAIL'}")
    lines.append(f"latency: {report['latency_calls']} predict_mask calls on {report['threads']} thread(s), "
                 f"{report['cpu']}")
    beside: Dict[str, List[float]] = report.get("latency_beside") or {}  # type: ignore[assignment]
    if beside:
        turns = "; ".join(f"{name} " + " / ".join(f"{v:.2f}" for v in values) for name, values in beside.items())
        lines.append(f"ms per frame measured in turns ({len(next(iter(beside.values())))} rounds): {turns}")
    runtimes: Dict[str, Any] = report.get("runtimes") or {}  # type: ignore[assignment]
    for name, ms in runtimes.get("ms_per_frame", {}).items():
        agree = runtimes["agreement_with_torch"][name]
        lines.append(f"runtime {name:<12} {ms:6.2f} ms/frame ({runtimes['speedup_over_torch'][name]:.2f}x torch, in "
                     f"turns); against torch on {runtimes['frames']} frames: {agree['target_pixels_differing']} target "
                     f"pixels differ, masks at most {agree['max_mask_level_difference']} level(s) apart")
    if report["scene_seeds_disjoint_from_training"] is False:
        lines.append("WARNING: test scenes overlap the training / validation scenes")
    presets: Dict[str, Dict[str, object]] = report.get("presets") or {}  # type: ignore[assignment]
    if presets:
        lines += ["", f"per appearance preset (same {len(report.get('preset_test_scene_seeds') or [])} test scenes; "
                      f"left out of training: {report.get('left_out_preset')}):",
                  f"{'preset':<12} {'iou':>7} {'recall':>7} {'precision':>9} {'ms/frame':>8}  bars"]
        for name, row in presets.items():
            ok = all(b["pass"] for b in row["bars"].values())  # type: ignore[union-attr]
            mark = " (left out)" if name == report.get("left_out_preset") else ""
            lines.append(f"{name:<12} {row['iou']:7.4f} {row['target_recall']:7.4f} {row['object_precision']:9.4f} "
                         f"{row['ms_per_frame']:8.2f}  {'PASS' if ok else 'FAIL'}{mark}")
    return "\n".join(lines)


def _json_ready(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value


def write_report(report: Dict[str, object], path: PathLike) -> Path:
    """Write the report as JSON (NaN -> null), atomically."""
    return atomic_write_json(path, _json_ready(report), indent=2, allow_nan=False)


def main(argv: Optional[Sequence[str]] = None) -> None:
    """CLI of ``make eval-segmentation`` (see --help). Always exits 0 once the report is written."""
    parser = argparse.ArgumentParser(
        prog="eval_segmentation",
        description="Evaluate the segmentation U-Net on held-out simulator scenes: IoU, Dice, pixel accuracy, "
                    "object recall, one-thread latency; prints PASS / FAIL per quality bar.")
    parser.add_argument("--model", default=DEFAULT_MODEL_NAME,
                        help=f"checkpoint file or shipped U-Net ({', '.join(SHIPPED_MODELS)}; default: %(default)s)")
    parser.add_argument("--beside", default="",
                        help="comma-separated checkpoints or shipped names whose latency is measured in turns with "
                             "--model's (e.g. small)")
    parser.add_argument("--runtimes", action="store_true",
                        help="also run the U-Net on every runtime (torch, onnxruntime): mask agreement with torch and "
                             "each one's ms/frame, measured in turns")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA_DIR,
                        help="data set whose test/ split is used (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=None,
                        help=f"JSON report (default: {DEFAULT_REPORT_PATH}, runs/segmentation_eval_NAME.json for "
                             f"another shipped U-Net)")
    parser.add_argument("--seed", type=int, default=0,
                        help="segmentation.dataset seed of a freshly rendered test split (default: %(default)s)")
    parser.add_argument("--test-frames", type=int, default=DEFAULT_TEST_FRAMES,
                        help="frames of a freshly rendered test split (default: %(default)s)")
    parser.add_argument("--latency-calls", type=int, default=MIN_LATENCY_FRAMES,
                        help=f"timed predict_mask calls, at least {MIN_LATENCY_FRAMES} (default: %(default)s)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default: %(default)s, the bar's)")
    parser.add_argument("--presets", default=",".join(APPEARANCES),
                        help="appearance presets to evaluate one by one ('' for none; default: %(default)s)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    if args.threads < 1 or args.test_frames < 1:
        parser.error("--threads and --test-frames must be >= 1")
    try:
        report = evaluate_model(args.model, args.data, args.seed, args.test_frames, args.latency_calls,
                                args.threads, progress=not args.quiet, beside=[b for b in args.beside.split(",") if b],
                                runtimes=args.runtimes)
        presets = [p for p in args.presets.split(",") if p]
        if presets:
            report.update(evaluate_presets(args.model, args.seed, args.test_frames, presets, args.threads,
                                           progress=not args.quiet))
    except (FileNotFoundError, ValueError) as exc:
        raise SystemExit(f"eval_segmentation: error: {exc}") from exc
    print(format_table(report))
    print(f"report: {write_report(report, args.out or default_report_path(args.model))}")


if __name__ == "__main__":  # python -m drone_ml_main.segmentation.evaluate (make eval-segmentation)
    main()
