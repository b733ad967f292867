#!/usr/bin/env python3
"""`make benchmark-missions N=20`: missions over N seeds per scenario and noise level, as a table and JSON.

For every (scenario, sigma, policy, gps_noise) case it runs seeds 1..N with tools/mission.py (lockstep, so each
figure is reproducible) and reports success rate, mean mission time, mean localization error and mean reach error.
Writes OUT.json (default runs/benchmark_missions.json) and each mission's folder under OUT/.

    make benchmark-missions N=20                                        # sigma 0, both scenarios
    make benchmark-missions N=10 SIGMAS=0.7,0.8 BENCH_OUT=runs/benchmark_noise
    make benchmark-missions N=5 SCENARIOS=scattered POLICIES=nearest,waypoint GPS_NOISES=0,0.5,1.0 \
        BENCH_OUT=runs/benchmark_gps
"""
from __future__ import annotations

import argparse
import importlib.util
import itertools
import json
import statistics
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("mission_tool", ROOT / "tools" / "mission.py")
mission_tool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mission_tool)


def _mean(values: List[Optional[float]]) -> Optional[float]:
    vals = [v for v in values if v is not None]
    return round(statistics.fmean(vals), 3) if vals else None


def aggregate(summaries: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Success rate and means over one case's missions (failed runs count as failures)."""
    n = len(summaries)
    ok = [s for s in summaries if s.get("success")]
    reach = [t["reach_error_m"] for s in summaries for t in s.get("per_target", []) if t.get("reach_error_m") is not None]
    return {
        "missions": n,
        "success_rate": round(len(ok) / n, 3) if n else None,
        "mean_mission_time_s": _mean([s.get("mission_time_s") for s in ok]),
        "mean_localization_error_m": _mean([(s.get("localization_error_m") or {}).get("mean") for s in summaries]),
        "mean_reach_error_m": _mean(reach),
        "max_reach_error_m": round(max(reach), 3) if reach else None,
        "mean_real_time_factor": _mean([s.get("real_time_factor") for s in summaries]),
    }


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=20, help="seeds per case (1..N)")
    parser.add_argument("--scenarios", default="vineyard_row,scattered")
    parser.add_argument("--sigmas", default="0.0", help="comma-separated position-noise sigmas (m)")
    parser.add_argument("--policies", default="nearest")
    parser.add_argument("--gps-noises", default="0.0", help="comma-separated GPS noise levels (m)")
    parser.add_argument("--out", default="runs/benchmark_missions",
                        help="folder of the missions; the table goes to OUT.json")
    args = parser.parse_args(argv)
    cases = list(itertools.product(args.scenarios.split(","), [float(s) for s in args.sigmas.split(",")],
                                   args.policies.split(","), [float(g) for g in args.gps_noises.split(",")]))
    results = []
    bar = tqdm(total=len(cases) * args.n, desc="missions", unit="mission")
    for scenario, sigma, policy, gps in cases:
        summaries = []
        for seed in range(1, args.n + 1):
            out = Path(args.out) / f"{scenario}_{policy}_s{sigma}_g{gps}_seed{seed}"
            margs = mission_tool.parse(["--scenario", scenario, "--policy", policy, "--seed", str(seed),
                                        "--sigma", str(sigma), "--gps-noise", str(gps), "--out", str(out),
                                        "--no-plots"])
            s = mission_tool.run_mission(margs) or {"success": False, "per_target": []}
            summaries.append(s)
            bar.update(1)
        row = {"scenario": scenario, "sigma": sigma, "policy": policy, "gps_noise": gps}
        row.update(aggregate(summaries))
        results.append(row)
    bar.close()
    print(f"\n{'scenario':13s} {'policy':9s} {'sigma':>5s} {'gps':>4s} {'n':>3s} {'success':>7s} "
          f"{'time s':>7s} {'loc err':>7s} {'reach err':>9s}")
    for r in results:
        print(f"{r['scenario']:13s} {r['policy']:9s} {r['sigma']:5.2f} {r['gps_noise']:4.1f} {r['missions']:3d} "
              f"{r['success_rate']:7.2f} {str(r['mean_mission_time_s']):>7s} "
              f"{str(r['mean_localization_error_m']):>7s} {str(r['mean_reach_error_m']):>9s}")
    report = Path(f"{args.out}.json")  # runs/benchmark_missions -> runs/benchmark_missions.json
    report.parent.mkdir(parents=True, exist_ok=True)
    tmp = report.with_name(report.name + ".tmp")
    tmp.write_text(json.dumps({"n": args.n, "cases": results}, indent=2))
    tmp.replace(report)
    print(json.dumps({"n": args.n, "cases": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
