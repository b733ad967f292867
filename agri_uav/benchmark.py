#!/usr/bin/env python3
"""`make benchmark`: the speed and quality figures, measured in one run so they compare on a noisy machine.

Writes OUT (default runs/benchmark.json) and prints a table; ``--smoke`` runs every part briefly (what the test
suite checks: the command works on a clean clone), its figures are not results. Keys:
  sim_rtf_bridge            real-time factor of the bridge alone, headless, rtf:=0, both cameras subscribed
  sim_rtf_bridge_cpu_bound  the factor the machine's cores would allow for the CPU that run took per simulated
                            second, all its processes together (their shares: sim_rtf_bridge_detail.cpu_ms_per_sim_s)
  sim_rtf_mission           real-time factor of a whole mission (lockstep, U-Net, allocation, guidance)
  sim_rtf_mission_pipelined the same missions under pipelined lockstep (setpoints one gated frame late), and
                            pipeline_speedup: its ratio to sim_rtf_mission (same seeds, same run)
  unet_ms_per_frame         U-Net inference per 168 x 112 frame, one CPU thread (mean, p95)
  allocation_us_per_update  buffer_matrix / targ_LOC update with 3 detections (microseconds)
  flight_controller_us_per_update  FlightController.update() in OFFBOARD position hold (microseconds, 240 Hz loop)
  fast_env_episodes_per_s   fast RL environment, one env
  dqn_thesis_train_s        time to train dqn_thesis (600 episodes, table 5.5)
  missions                  agri_uav/benchmark_missions.py over --missions-n evaluation seeds per scenario (its cases)
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from types import ModuleType
from typing import Any, Dict, List, Optional, Tuple

import numpy as np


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


def flight_controller_us_per_update(updates: int = 4800) -> float:
    """FlightController.update() against the reference plant in OFFBOARD position hold at 2 m (microseconds)."""
    from uav_sim_bridge.dynamics import RigidBodyQuad
    from uav_sim_bridge.fcu.controller import FlightController
    from uav_sim_bridge.fcu.setpoints import Setpoint

    dt = 1.0 / 240.0
    fc, quad = FlightController(), RigidBodyQuad()
    hover = Setpoint(position=(0.0, 0.0, 2.0))
    fc.set_setpoint(hover, 0.0)
    fc.set_mode("OFFBOARD", 0.0)
    fc.arm(0.0)
    spent = 0.0
    for k in range(updates):
        t = k * dt
        if k % 12 == 0:  # a 20 Hz setpoint stream, as the thesis's
            fc.set_setpoint(hover, t)
        state, ground = quad.vehicle_state(), quad.ground_height_here()
        t0 = time.perf_counter()
        command = fc.update(t, state, ground)
        spent += time.perf_counter() - t0
        quad.step(dt, command)
    return round(spent / updates * 1e6, 1)


def mission_rtf(bm: ModuleType, folder: Path, args: argparse.Namespace,
                pipelined: bool = False) -> Tuple[List[dict], Optional[float]]:
    """agri_uav/benchmark_missions.py (``bm``, loaded) into ``folder`` (one worker: the real-time factor of one mission
    alone on the machine), pipelined lockstep or not: its cases and their mean real-time factor."""
    bm.main(["--n", "1" if args.smoke else str(args.missions_n), "--out", str(folder), "--workers", "1"]
            + (["--scenarios", "scattered"] if args.smoke else []) + (["--lockstep-pipeline"] if pipelined else []))
    cases = json.loads(Path(f"{folder}.json").read_text())["cases"]
    rtfs = [c["mean_real_time_factor"] for c in cases if c.get("mean_real_time_factor")]
    return cases, (round(statistics.fmean(rtfs), 2) if rtfs else None)


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--missions-n", type=int, default=3, help="evaluation seeds per scenario for the missions")
    parser.add_argument("--rtf-seconds", type=float, default=20.0)
    parser.add_argument("--out", default="runs/benchmark.json", help="the JSON report (default: %(default)s)")
    parser.add_argument("--smoke", action="store_true",
                        help="every part briefly (one scattered mission, short loops): checks the command, "
                             "not a result")
    args = parser.parse_args(argv)
    if args.missions_n < 1 or args.rtf_seconds <= 0:
        parser.error("--missions-n must be >= 1 and --rtf-seconds > 0")
    out = Path(args.out)
    scale = 0.05 if args.smoke else 1.0
    result: Dict[str, Any] = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                                          "python": platform.python_version()}}
    from agri_uav import sim_rtf

    bridge = sim_rtf.measure(2.0 if args.smoke else args.rtf_seconds, lockstep=False, seed=0)
    result["sim_rtf_bridge"] = bridge["rtf_clock"]
    result["sim_rtf_bridge_cpu_bound"] = bridge["rtf_cpu_bound"]
    result["sim_rtf_bridge_detail"] = bridge
    result["smoke"] = args.smoke
    result["unet_ms_per_frame"] = unet_ms_per_frame(int(200 * scale))
    result["allocation_us_per_update"] = allocation_us_per_update(int(20000 * scale))
    result["flight_controller_us_per_update"] = flight_controller_us_per_update(int(4800 * scale))
    from drone_ml_main.rl import bench as rl_bench

    result["fast_env_episodes_per_s"] = round(rl_bench.single_env_episodes_per_s(
        **({"episodes": 5} if args.smoke else {})), 1)
    result["dqn_thesis_train_s"] = (None if args.smoke else round(rl_bench.dqn_thesis_train_s()["train_s"], 2))
    from agri_uav import benchmark_missions as bm

    missions, result["sim_rtf_mission"] = mission_rtf(bm, out.with_name(out.stem + "_missions"), args)
    result["missions"] = missions
    result["missions_pipelined"], result["sim_rtf_mission_pipelined"] = mission_rtf(
        bm, out.with_name(out.stem + "_missions_pipelined"), args, pipelined=True)
    result["pipeline_speedup"] = (round(result["sim_rtf_mission_pipelined"] / result["sim_rtf_mission"], 2)
                                  if result["sim_rtf_mission"] and result["sim_rtf_mission_pipelined"] else None)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(out)
    print(f"\nbenchmark (one run, this machine{', SMOKE: not a result' if args.smoke else ''}): {out}")
    for key in ("sim_rtf_bridge", "sim_rtf_bridge_cpu_bound", "sim_rtf_mission", "sim_rtf_mission_pipelined",
                "pipeline_speedup", "unet_ms_per_frame", "allocation_us_per_update", "flight_controller_us_per_update",
                "fast_env_episodes_per_s", "dqn_thesis_train_s"):
        print(f"  {key:26s} {result[key]}")
    for c in missions:
        print(f"  missions {c['scenario']:13s} n={c['missions']} success {c['success_rate']} "
              f"episode time (all runs) {c['mean_episode_time_s_all_runs']} s "
              f"loc.err {c['mean_localization_error_m']} m")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
