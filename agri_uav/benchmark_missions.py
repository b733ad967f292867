#!/usr/bin/env python3
"""`make benchmark-missions N=20`: missions over N evaluation seeds per case, as a table and JSON.

For every (scenario, sigma, policy, gps_noise, appearance) case it runs the evaluation seeds 10000 .. 10000+N-1
(uav_common.seeds.EVALUATION: worlds no data set has used) with agri_uav/mission.py (lockstep, so each figure is
reproducible) and reports, over all runs: success rate, targets reached, episode time, localization and reach
error, real-time factor and the fallbacks (bounded waits that ran out: a reproducible run has none); the mission
time of the successful runs only is labelled as such. A run that writes no summary counts as a failure, with its
reason. Runs go side by side on WORKERS threads (default: the CPUs) or, with RAY_ADDRESS, as tasks of a Ray cluster
(agri_uav/run_pool.py); lockstep makes every figure the same whatever the engine and the number of workers.
Writes OUT.json (default runs/benchmark_missions.json) and each mission's folder under OUT/ (its legs.jsonl feeds
`make fit-travel-model BENCH=OUT`).

    make benchmark-missions N=20                                        # sigma 0, both scenarios
    make benchmark-missions N=10 SIGMAS=0.7,0.8 BENCH_OUT=runs/benchmark_noise
    make benchmark-missions N=5 SCENARIOS=scattered APPEARANCES=low_sun,camera BENCH_OUT=runs/benchmark_looks
    make benchmark-missions N=8 WORKERS=2 RAY_ADDRESS=local BENCH_OUT=runs/benchmark_ray
    make benchmark-missions N=5 UNET=thesis64 BENCH_OUT=runs/benchmark_thesis64   # the thesis's 64-map U-Net
"""
from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from drone_ml_main.atomic_io import atomic_write_json
from uav_common import seeds
from uav_sim_bridge.world.appearance import APPEARANCES
from agri_uav import run_pool
from agri_uav import mission as mission_tool

SCHEMA_VERSION = 2


def _mean(values: List[Optional[float]]) -> Optional[float]:
    vals = [v for v in values if v is not None]
    return round(statistics.fmean(vals), 3) if vals else None


def aggregate(summaries: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Success rate and means over one case's missions (a run without a summary counts as a failure)."""
    n = len(summaries)
    ok = [s for s in summaries if s.get("success")]
    reach = [t["reach_error_m"] for s in summaries for t in s.get("per_target", [])
             if t.get("reach_error_m") is not None]
    fallbacks: Dict[str, int] = {}
    for s in summaries:
        for key, count in (s.get("fallbacks") or {}).items():
            fallbacks[key] = fallbacks.get(key, 0) + int(count)
    return {
        "missions": n,
        "success_rate": round(len(ok) / n, 3) if n else None,
        "failed_runs": [{"seed": s.get("seed"), "reason": s.get("failed_run") or s.get("done_reason")}
                        for s in summaries if not s.get("success")],
        "runs_without_summary": sum(1 for s in summaries if s.get("failed_run")),
        "files_not_back": [{"seed": s.get("seed"), "reason": s["files_not_back"]}  # Ray runs on other machines
                           for s in summaries if s.get("files_not_back")],
        "mean_targets_reached": _mean([s.get("targets_reached", 0) for s in summaries]),
        "mean_episode_time_s_all_runs": _mean([s.get("episode_time_s") for s in summaries]),
        "mean_mission_time_s_successes_only": _mean([s.get("mission_time_s") for s in ok]),
        "mean_localization_error_m": _mean([(s.get("localization_error_m") or {}).get("mean") for s in summaries]),
        "mean_reach_error_m": _mean(reach),
        "max_reach_error_m": round(max(reach), 3) if reach else None,
        "mean_real_time_factor": _mean([s.get("real_time_factor") for s in summaries]),
        # where a lockstep frame's wall time went (results.summary.lockstep_share), mean over the runs
        "mean_controller_ms_per_frame": _mean([(s.get("lockstep_wall") or {}).get("controller_ms_per_frame")
                                               for s in summaries]),
        "mean_simulator_ms_per_frame": _mean([(s.get("lockstep_wall") or {}).get("simulator_ms_per_frame")
                                              for s in summaries]),
        "mean_cpu_ms_per_sim_s": _mean_by_name([s.get("cpu_ms_per_sim_s") for s in summaries]),
        "fallbacks": fallbacks,
    }


def _mean_by_name(tables: Sequence[Optional[Dict[str, float]]]) -> Dict[str, float]:
    """Per process name, the mean of the runs' CPU ms per simulated second (summary cpu_ms_per_sim_s) over the runs
    that have that process, largest first."""
    values: Dict[str, List[float]] = {}
    for table in tables:
        for name, ms in (table or {}).items():
            values.setdefault(name, []).append(float(ms))
    means = {name: _mean(v) for name, v in values.items()}
    return dict(sorted(means.items(), key=lambda kv: -kv[1]))


def parse(argv: Optional[List[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=20, help="evaluation seeds per case")
    parser.add_argument("--first-seed", type=int, default=seeds.EVALUATION.start,
                        help="first world seed (default %(default)s; must be an evaluation seed)")
    parser.add_argument("--scenarios", default="vineyard_row,scattered")
    parser.add_argument("--sigmas", default="0.0", help="comma-separated position-noise sigmas (m)")
    parser.add_argument("--policies", default="nearest")
    parser.add_argument("--gps-noises", default="0.0", help="comma-separated GPS noise levels (m)")
    parser.add_argument("--appearances", default="default", help=f"comma-separated: {', '.join(APPEARANCES)}")
    parser.add_argument("--unet", default="small", help="the control node's U-Net for every mission: small (default), "
                        "thesis64 or a checkpoint file (agri_uav/mission.py --unet)")
    parser.add_argument("--out", default="runs/benchmark_missions",
                        help="folder of the missions; the table goes to OUT.json")
    parser.add_argument("--workers", type=int, default=None, help="missions side by side (default: the CPUs)")
    parser.add_argument("--lockstep-pipeline", action="store_true",
                        help="every mission with pipelined lockstep (agri_uav/mission.py --lockstep-pipeline)")
    parser.add_argument("--ray-address", default=None,
                        help="run the missions as Ray tasks: 'local', 'auto' or a cluster address (default: no Ray)")
    args = parser.parse_args(argv)
    try:
        args.workers = run_pool.check_workers(args.workers)
    except run_pool.PoolError as exc:
        parser.error(str(exc))
    try:
        args.seeds = list(seeds.EVALUATION.seeds(args.n, args.first_seed - seeds.EVALUATION.start))
        args.sigma_list = [float(s) for s in args.sigmas.split(",")]
        args.gps_list = [float(g) for g in args.gps_noises.split(",")]
    except ValueError as exc:
        parser.error(f"{exc} (first seed must be >= {seeds.EVALUATION.start}, N >= 1)")
    if args.n < 1:
        parser.error("N must be >= 1")
    unknown = [a for a in args.appearances.split(",") if a not in APPEARANCES]
    if unknown:
        parser.error(f"unknown appearance(s) {unknown} (use: {', '.join(APPEARANCES)})")
    return args


def mission_run(case: tuple, seed: int, out: Path, unet: str = "small", pipeline: bool = False) -> Any:
    """One mission of ``case`` (scenario, sigma, policy, gps, look) on world ``seed`` with the U-Net ``unet`` (and
    pipelined lockstep if ``pipeline``), in its own folder under ``out``, as a run_pool.Run."""
    scenario, sigma, policy, gps, look = case
    name = f"{scenario}_{policy}_s{sigma}_g{gps}_{look}_seed{seed}"
    folder = str(Path(out).resolve() / name)
    argv = ["--scenario", scenario, "--policy", policy, "--seed", str(seed), "--sigma", str(sigma),
            "--gps-noise", str(gps), "--appearance", look, "--out", folder, "--no-plots", "--unet", unet]
    argv += ["--lockstep-pipeline"] if pipeline else []
    mission_tool.parse(argv)  # bad arguments stop here, before anything starts
    return run_pool.Run(name, mission_tool.run_isolated, (argv,), folder)


def mission_runs(args: argparse.Namespace, case: tuple) -> List[Any]:
    """The runs of one case: one mission per seed, each in its own folder under OUT."""
    return [mission_run(case, seed, args.out, args.unet, args.lockstep_pipeline) for seed in args.seeds]


def case_row(args: argparse.Namespace, case: tuple, summaries: List[Dict[str, Any]]) -> Dict[str, Any]:
    scenario, sigma, policy, gps, look = case
    for seed, s in zip(args.seeds, summaries):
        s.setdefault("seed", seed)
    row = {"scenario": scenario, "sigma": sigma, "policy": policy, "gps_noise": gps, "appearance": look,
           "seeds": [args.seeds[0], args.seeds[-1]], "seed_range": seeds.range_of(args.seeds[0])}
    row.update(aggregate(summaries))
    return row


def print_table(results: List[Dict[str, Any]]) -> None:
    print(f"\n{'scenario':13s} {'policy':9s} {'look':10s} {'sigma':>5s} {'gps':>4s} {'n':>3s} {'success':>7s} "
          f"{'ep.time':>7s} {'t(succ)':>7s} {'loc err':>7s} {'reach err':>9s} fallbacks")
    for r in results:
        print(f"{r['scenario']:13s} {r['policy']:9s} {r['appearance']:10s} {r['sigma']:5.2f} {r['gps_noise']:4.1f} "
              f"{r['missions']:3d} {r['success_rate']:7.2f} {str(r['mean_episode_time_s_all_runs']):>7s} "
              f"{str(r['mean_mission_time_s_successes_only']):>7s} {str(r['mean_localization_error_m']):>7s} "
              f"{str(r['mean_reach_error_m']):>9s} {sum(r['fallbacks'].values())}")


def main(argv: Optional[List[str]] = None) -> int:
    args = parse(argv)
    cases = list(itertools.product(args.scenarios.split(","), args.sigma_list, args.policies.split(","),
                                   args.gps_list, args.appearances.split(",")))
    runs = [run for case in cases for run in mission_runs(args, case)]
    try:
        summaries, engine, wall = run_pool.run_all(runs, args.workers, args.ray_address, desc="missions")
    except run_pool.PoolError as exc:
        print(f"benchmark_missions: error: {exc}", file=sys.stderr)
        return 2
    results = [case_row(args, case, summaries[i * args.n:(i + 1) * args.n]) for i, case in enumerate(cases)]
    print_table(results)
    report = Path(f"{args.out}.json")  # runs/benchmark_missions -> runs/benchmark_missions.json
    doc = {"schema_version": SCHEMA_VERSION, "n": args.n, "unet": args.unet, "workers": args.workers, "engine": engine,
           "lockstep_pipeline": args.lockstep_pipeline,
           "wall_time_s": round(wall, 1), "missions_per_hour": round(len(runs) / wall * 3600.0, 1),
           "cases": results}
    atomic_write_json(report, doc)
    print(json.dumps(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
