#!/usr/bin/env python3
"""`make benchmark`: the speed and quality figures, measured in one run so they compare on a noisy machine.

Writes runs/benchmark.json and prints a table. Keys:
  sim_rtf_bridge            real-time factor of the bridge alone, headless, rtf:=0, both cameras subscribed
  sim_rtf_mission           real-time factor of a whole mission (lockstep, U-Net, allocation, guidance)
  unet_ms_per_frame         U-Net inference per 168 x 112 frame, one CPU thread (mean, p95)
  allocation_us_per_update  buffer_matrix / targ_LOC update with 3 detections (microseconds)
  fast_env_episodes_per_s   fast RL environment, one env
  dqn_thesis_train_s        time to train dqn_thesis (600 episodes, table 5.5)
  missions                  success rate / mission time / localization error over --missions-n seeds per scenario
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np


ROOT = Path(__file__).resolve().parents[1]


def _load_tool(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def unet_ms_per_frame(frames: int = 200) -> Dict[str, float]:
    import torch

    from drone_ml_main.segmentation.unet import load_model, predict_mask
    from uav_common import frames as fr
    from uav_sim_bridge.cameras import FRONTAL
    from uav_sim_bridge.sim_core import ModelPose, SimConfig, Simulator

    torch.set_num_threads(1)
    sim = Simulator(SimConfig(seed=0))
    images = []
    for i in range(10):  # real frames along the row of cubes
        sim.set_model("iris", ModelPose((1.5 * i, 0.3 * i, 3.5), fr.quat_from_euler(0.0, 0.0, 0.4)))
        images.append(sim.render_camera(FRONTAL).bgr)
    sim.close()
    model = load_model()
    for img in images[:5]:
        predict_mask(model, img)
    times = []
    for k in range(frames):
        t0 = time.perf_counter()
        predict_mask(model, images[k % len(images)])
        times.append((time.perf_counter() - t0) * 1000.0)
    return {"mean": round(statistics.fmean(times), 2), "p95": round(float(np.percentile(times, 95)), 2)}


def allocation_us_per_update(updates: int = 20000) -> float:
    from drone_ml_main.memory.allocation import TargetAllocator

    alloc = TargetAllocator.from_params()
    rng = np.random.default_rng(0)
    base = np.array([[4.0, -6.0], [7.5, -2.0], [11.0, 2.0]])
    detections = [base + rng.normal(0.0, 0.05, base.shape) for _ in range(100)]
    t0 = time.perf_counter()
    for k in range(updates):
        alloc.update(detections[k % 100])
    return round((time.perf_counter() - t0) / updates * 1e6, 1)


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--missions-n", type=int, default=3, help="seeds per scenario for the mission figures")
    parser.add_argument("--rtf-seconds", type=float, default=20.0)
    args = parser.parse_args(argv)
    result: Dict[str, Any] = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                                          "python": platform.python_version()}}
    sim_rtf = _load_tool("sim_rtf", ROOT / "benchmark" / "sim_rtf.py")
    bridge = sim_rtf.measure(args.rtf_seconds, lockstep=False, seed=0)
    result["sim_rtf_bridge"] = bridge["rtf_clock"]
    result["sim_rtf_bridge_detail"] = bridge
    result["unet_ms_per_frame"] = unet_ms_per_frame()
    result["allocation_us_per_update"] = allocation_us_per_update()
    from drone_ml_main.rl import bench as rl_bench

    result["fast_env_episodes_per_s"] = round(rl_bench.single_env_episodes_per_s(), 1)
    result["dqn_thesis_train_s"] = round(rl_bench.dqn_thesis_train_s()["train_s"], 2)
    bm = _load_tool("benchmark_missions", ROOT / "tools" / "benchmark_missions.py")
    bm.main(["--n", str(args.missions_n), "--out", "runs/benchmark/missions"])
    missions = json.loads(Path("runs/benchmark_missions.json").read_text())["cases"]
    result["missions"] = missions
    rtfs = [c["mean_real_time_factor"] for c in missions if c.get("mean_real_time_factor")]
    result["sim_rtf_mission"] = round(statistics.fmean(rtfs), 2) if rtfs else None
    Path("runs").mkdir(exist_ok=True)
    tmp = Path("runs/benchmark.json.tmp")
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace("runs/benchmark.json")
    print("\nbenchmark (one run, this machine):")
    for key in ("sim_rtf_bridge", "sim_rtf_mission", "unet_ms_per_frame", "allocation_us_per_update",
                "fast_env_episodes_per_s", "dqn_thesis_train_s"):
        print(f"  {key:26s} {result[key]}")
    for c in missions:
        print(f"  missions {c['scenario']:13s} n={c['missions']} success {c['success_rate']} "
              f"time {c['mean_mission_time_s']} s loc.err {c['mean_localization_error_m']} m")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
