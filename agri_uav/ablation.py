#!/usr/bin/env python3
"""`make ablation`: what each improvement of this port buys, measured on the same evaluation worlds.

Configurations (drone_ml_main.thesis_mode): ``thesis`` (thesis mode: every switch the thesis's), ``default`` (every
switch ours) and ``default-<switch>`` (the default with that one switch set to the thesis's). Each flies the same
evaluation seeds at each sigma and scenario (agri_uav/benchmark_missions.py's runs, side by side on WORKERS threads or
as Ray tasks). Writes OUT.json (default runs/ablation.json)::

    {"schema_version", "n", "seeds", "workers", "engine", "rows": [{config, scenario, sigma, missions, success_rate,
     mean_targets_reached, mean_localization_error_m, mean_reach_error_m, mean_mission_time_s, mean_reward_thesis_clock,
     mean_reward, fallbacks, switches}]}

mean_mission_time_s is over the successful runs (labelled so in the table); the rewards are the thesis's terminal
reward for reaching all five targets, 250 - 0.03 t^2 (table 5.3), with t on the thesis's clock (from the reset) and
on ours (from the end of the scan), 0 for a run that did not reach all five, averaged over all runs.

    make ablation N=3 SIGMAS=0,0.7 SCENARIOS=scattered WORKERS=2
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from drone_ml_main import thesis_mode
from drone_ml_main.atomic_io import atomic_write_json
from uav_common import seeds
from agri_uav import benchmark_missions as bench
from agri_uav import mission as mission_tool
from agri_uav import run_pool

SCHEMA_VERSION = 1
REWARD_ALL, REWARD_T2 = 250.0, -0.03  # table 5.3 reward_all_target_reached: 250 - 0.03 t^2


def configurations() -> List[Tuple[str, List[str]]]:
    """(name, mission.py arguments) of every configuration: thesis, default, default minus one switch each."""
    configs = [("thesis", ["--thesis-mode"]), ("default", [])]
    for switch in thesis_mode.SWITCHES:
        value = str(switch.thesis).lower() if isinstance(switch.thesis, bool) else str(switch.thesis)
        configs.append((f"default-{switch.name}", ["--switches", f"{switch.name}={value}"]))
    return configs


def terminal_reward(summary: Dict[str, Any], key: str) -> float:
    """250 - 0.03 t^2 with t = summary[key] (s) for a run that reached all five targets, else 0."""
    t = summary.get(key)
    return REWARD_ALL + REWARD_T2 * float(t) ** 2 if summary.get("success") and t is not None else 0.0


def row(config: str, scenario: str, sigma: float, summaries: List[Dict[str, Any]]) -> Dict[str, Any]:
    stats = bench.aggregate(summaries)
    return {"config": config, "scenario": scenario, "sigma": sigma, "missions": stats["missions"],
            "success_rate": stats["success_rate"], "mean_targets_reached": stats["mean_targets_reached"],
            "mean_localization_error_m": stats["mean_localization_error_m"],
            "mean_reach_error_m": stats["mean_reach_error_m"],
            "mean_mission_time_s": stats["mean_mission_time_s_successes_only"],
            "mean_reward_thesis_clock": round(statistics.fmean(
                terminal_reward(s, "mission_time_thesis_clock_s") for s in summaries), 2),
            "mean_reward": round(statistics.fmean(terminal_reward(s, "mission_time_s") for s in summaries), 2),
            "fallbacks": stats["fallbacks"], "failed_runs": stats["failed_runs"],
            "files_not_back": stats["files_not_back"],
            "switches": next((s["switches"] for s in summaries if s.get("switches")), None)}


def parse(argv: Optional[List[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=3, help="evaluation seeds per (config, scenario, sigma)")
    parser.add_argument("--scenarios", default="vineyard_row,scattered")
    parser.add_argument("--sigmas", default="0.0,0.7")
    parser.add_argument("--out", default="runs/ablation", help="missions under OUT/, the table in OUT.json")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--ray-address", default=None)
    args = parser.parse_args(argv)
    try:
        args.workers = run_pool.check_workers(args.workers)
        args.seeds = list(seeds.EVALUATION.seeds(args.n))
        args.sigma_list = [float(s) for s in args.sigmas.split(",")]
    except (run_pool.PoolError, ValueError) as exc:
        parser.error(str(exc))
    return args


def main(argv: Optional[List[str]] = None) -> int:
    args = parse(argv)
    cases = [(c, sc, sg) for c in configurations() for sc in args.scenarios.split(",") for sg in args.sigma_list]
    runs = []
    for (config, extra), scenario, sigma in cases:
        for seed in args.seeds:
            folder = str(Path(args.out).resolve() / f"{config}_{scenario}_s{sigma}_seed{seed}")
            argv_m = ["--scenario", scenario, "--seed", str(seed), "--sigma", str(sigma), "--no-plots",
                      "--out", folder] + extra
            mission_tool.parse(argv_m)  # bad arguments stop here
            runs.append(run_pool.Run(f"{config} {scenario} {sigma} {seed}", mission_tool.run_isolated, (argv_m,),
                                     folder))
    try:
        summaries, engine, wall = run_pool.run_all(runs, args.workers, args.ray_address, desc="ablation")
    except run_pool.PoolError as exc:
        print(f"ablation: error: {exc}", file=sys.stderr)
        return 2
    n = args.n
    rows = [row(config, scenario, sigma, summaries[i * n:(i + 1) * n])
            for i, ((config, _), scenario, sigma) in enumerate(cases)]
    doc = {"schema_version": SCHEMA_VERSION, "n": n, "seeds": [args.seeds[0], args.seeds[-1]],
           "workers": args.workers, "engine": engine, "wall_time_s": round(wall, 1),
           "rows": rows}
    report = atomic_write_json(f"{args.out}.json", doc)
    print_table(rows)
    print(f"report: {report}")
    return 0


def print_table(rows: List[Dict[str, Any]]) -> None:
    print(f"\n{'config':28s} {'scenario':13s} {'sigma':>5s} {'n':>3s} {'success':>7s} {'found':>5s} {'loc err':>7s} "
          f"{'reach':>6s} {'t(succ)':>7s} {'R thesis':>8s} {'R ours':>7s}")
    for r in rows:
        print(f"{r['config']:28s} {r['scenario']:13s} {r['sigma']:5.2f} {r['missions']:3d} {r['success_rate']:7.2f} "
              f"{str(r['mean_targets_reached']):>5s} {str(r['mean_localization_error_m']):>7s} "
              f"{str(r['mean_reach_error_m']):>6s} {str(r['mean_mission_time_s']):>7s} "
              f"{r['mean_reward_thesis_clock']:8.2f} {r['mean_reward']:7.2f}")


if __name__ == "__main__":
    sys.exit(main())
