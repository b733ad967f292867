#!/usr/bin/env python3
"""Which recorded missions do the memory and reach rules of control/episode.py and control/guidance.py change?

Replays each mission's recorded debug stream and statuses (``OUT/<run>/mission.bag`` of ``make
benchmark-missions``) against the three rules (switches drop_reached_row, reach_confirm_frames,
workspace_detections), without flying:

- a chase frame whose followed targ_LOC row holds a target already reached (memory.target_memory, position
  flags): the control node now gives the row up (``unknown_target``, lost) instead of reaching that cube again;
- a reach with the target seen on fewer than ``--confirm`` calls since visual guidance began (PID_buffer of
  6.2.1 included): the guidance now waits for ``reach_confirm_frames`` sightings;
- a frame with a detection outside the table 5.4 workspace: it no longer goes to memory.

A run where neither happens flies the same under the rules, to the last digit (missions are deterministic under
lockstep; the goldens show it). Only runs flown with this port's default switches in the root namespace are judged
(a thesis-mode or ablation run is skipped, and counted). ``--refly DIR`` flies the runs that do change again on the
current code and writes each case's figures (benchmark_missions.aggregate) with those runs replaced, to
``DIR.json``::

    agri-uav replay-rules runs/eval_n20 runs/eval_n20_s07 --refly runs/eval_rules
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import rosbag

from drone_ml_main import protocol, thesis_mode
from drone_ml_main.atomic_io import atomic_write_json
from drone_ml_main.control.guidance import GuidanceParams
from drone_ml_main.memory.target_memory import TargetMemory
from drone_ml_main.names import mission_namespace, resolve_in
from drone_ml_main.rl.rewards import EpisodeRules, inside_workspace_xy
from agri_uav import benchmark_missions


def _seen(msg) -> bool:
    """The debug message carries the followed target's PID_state row, NaN when it is not seen."""
    return not all(np.isnan(v) for v in msg.pid_state)


def replay(bag_path: Path, confirm: int,
           pid_buffer_length: int = GuidanceParams().pid_buffer_length) -> List[Tuple[str, float, int]]:
    """(rule, sim time s, target row) for every frame of the mission where a rule would act."""
    with rosbag.Bag(str(bag_path)) as bag:
        ns = mission_namespace(bag.get_type_and_topic_info().topics)  # ValueError: no mission in the bag
        status, debug = resolve_in(protocol.STATUS_TOPIC, ns), resolve_in(protocol.DEBUG_TOPIC, ns)
        msgs = [(float(m.t), top == status, m) for top, m, _ in bag.read_messages(topics=[debug, status])]
    msgs.sort(key=lambda x: (x[0], not x[1]))  # a frame's statuses go out before its debug message
    memory = TargetMemory.from_params()
    workspace = EpisodeRules.from_params()
    hits: List[Tuple[str, float, int]] = []
    reaches: Dict[float, Any] = {}
    followed, seen_calls, held = None, 0, 0
    for t, is_status, m in msgs:
        if is_status:
            if m.result == protocol.RESULT_RESET_DONE:
                memory.reset()
            elif m.result == protocol.RESULT_REACHED:
                reaches[round(t, 4)] = m
            continue
        reach = reaches.pop(round(t, 4), None)
        if m.phase != "reset" and m.seen_xy and not inside_workspace_xy(m.seen_xy, workspace).all():
            hits.append(("detection_outside_workspace", t, int(m.target)))
        if m.phase != "chase" and reach is None:
            followed = None
            continue
        if int(m.target) != followed:  # a new choice: the guidance starts over
            followed, seen_calls, held = int(m.target), 0, 0
        # the check runs first in every chase frame, the one that ends in a reach included (marked after it)
        if memory.is_reached(followed, np.asarray(m.targ_LOC, dtype=float).reshape(-1, 2)):
            hits.append(("followed_row_reached", t, followed))
        if _seen(m):
            seen_calls, held = seen_calls + 1, 0
        elif seen_calls:
            held += 1
            if held >= pid_buffer_length:  # back to memory guidance
                seen_calls, held = 0, 0
        if reach is not None:
            if seen_calls < confirm:
                hits.append((f"reach_seen_{seen_calls}", t, followed))
            memory.mark_reached(int(reach.target), tuple(reach.target_xy))
            followed = None
    return hits


def refly(changed: List[Tuple[Tuple, Dict[str, Any]]], out: Path, workers: Optional[int]) -> List[Dict[str, Any]]:
    """Fly the (case, summary) runs again on the current code, each into a fresh folder under ``out``, as make
    benchmark-missions flies them; their new summaries (a failure record where a run wrote none)."""
    runs = [benchmark_missions.mission_run(case, s["seed"], out) for case, s in changed]
    for run in runs:
        shutil.rmtree(out / run.name, ignore_errors=True)
    results, _, _ = benchmark_missions.run_pool.run_all(runs, workers, None, desc="refly")
    for (_, old), new in zip(changed, results):
        new.setdefault("seed", old["seed"])
    return results


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("folders", nargs="+", type=Path, help="make benchmark-missions BENCH_OUT folders")
    parser.add_argument("--confirm", type=int, default=thesis_mode.BY_NAME["reach_confirm_frames"].ours,
                        help="reach_confirm_frames (default: the switch's)")
    parser.add_argument("--refly", type=Path, help="fly the changed runs again under DIR/, figures to DIR.json")
    parser.add_argument("--workers", type=int, help="re-flown missions side by side (default: the CPUs)")
    args = parser.parse_args(argv)
    cases: Dict[Tuple, List[Dict[str, Any]]] = {}  # benchmark_missions' case -> its summaries
    changed: List[Tuple[Tuple, Dict[str, Any]]] = []
    total = skipped = 0
    defaults = thesis_mode.effective()
    for folder in args.folders:
        for bag in sorted(folder.glob("*/mission.bag")):
            total += 1
            summary = json.loads((bag.parent / "summary.json").read_text())
            ran = summary.get("switches") or {}
            if summary.get("thesis_mode") or any(defaults[k] != v for k, v in ran.items() if k in defaults):
                skipped += 1
                print(f"{bag.parent.name}: skipped (not the default switches)")
                continue
            case = (summary["scenario"], summary["noise_sigma"], summary["policy"], summary["gps_noise_sigma"],
                    summary["appearance"])
            try:
                hits = replay(bag, args.confirm)
            except ValueError as exc:  # no control node's stream (a GPS-only mission, one that died at its start)
                print(f"{bag.parent.name}: not replayed, kept as flown ({exc})")
                hits = []
            if hits:
                changed.append((case, summary))
                print(f"{bag.parent.name}: {'success' if summary['success'] else 'FAILED'} before; "
                      f"{len(hits)} frames, first {hits[0]}")
            cases.setdefault(case, []).append(summary)
    print(f"{len(changed)} of {total - skipped} runs change under the rules ({skipped} skipped)")
    if args.refly:
        for (case, old), new in zip(changed, refly(changed, args.refly, args.workers)):
            print(f"{case} seed {old['seed']} now: success={new['success']} "
                  f"targets_reached={new.get('targets_reached')} episode_time_s={new.get('episode_time_s')}")
            cases[case][cases[case].index(old)] = new
        rows = [dict(zip(("scenario", "sigma", "policy", "gps_noise", "appearance"), case),
                     seeds=[min(s["seed"] for s in runs), max(s["seed"] for s in runs)],
                     **benchmark_missions.aggregate(runs)) for case, runs in sorted(cases.items())]
        atomic_write_json(args.refly.with_suffix(".json"),
                          {"changed_runs": len(changed), "runs": total, "cases": rows})
        benchmark_missions.print_table(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
