#!/usr/bin/env python3
"""Golden missions: a few fixed cases whose summaries and debug streams must not change unless meant to.

Missions are deterministic under lockstep, so each case flown again gives, to the last digit, the summary and the
control node's debug stream (``/actuate_RL_choice/debug``, every frame's phase, target, mode and setpoint) it
gave when recorded. ``tests/test_mission.py`` flies the cases and compares; ``make goldens`` records them anew
(only when behaviour is meant to change: say so in the commit).

Usage: goldens.py record [CASE ...] | check [CASE ...] | list
"""
from __future__ import annotations

import argparse
import hashlib
import json
import platform
import sys
import tempfile
from pathlib import Path
from typing import Dict, List, Optional

from drone_ml_main.names import resolve_in
from drone_ml_main.protocol import DEBUG_TOPIC, STATUS_TOPIC
from drone_ml_main.protocol_messages import debug_record
from agri_uav import ROOT

GOLDEN_DIR = ROOT / "tests" / "goldens"
# the only non-deterministic fields
WALL_CLOCK_KEYS = ("wall_time_s", "wall_time_total_s", "real_time_factor", "lockstep_wall", "cpu_ms_per_sim_s")
# agri_uav/mission.py's checks of the machine and of this run's files (free space, the bag file, the sockets the
# launch bound), not of the flight: they differ from machine to machine and folder to folder
RUN_CHECK_KEYS = ("storage", "bag_check", "sockets_beyond_loopback", "renderer")

# name -> mission.py arguments (evaluation worlds, uav_common.seeds)
CASES: Dict[str, List[str]] = {
    "vineyard_row-10000": ["--scenario", "vineyard_row", "--seed", "10000"],
    "scattered-10001": ["--scenario", "scattered", "--seed", "10001"],
    "scattered-10001-sigma0.7": ["--scenario", "scattered", "--seed", "10001", "--sigma", "0.7"],
    "scattered-10002-gps0.5": ["--scenario", "scattered", "--seed", "10002", "--gps-noise", "0.5"],
    "vineyard_row-10003-rl": ["--scenario", "vineyard_row", "--seed", "10003", "--policy", "rl"],
    # pipelined lockstep (each setpoint one gated frame late): deterministic too, and its own flight
    "vineyard_row-10000-pipeline": ["--scenario", "vineyard_row", "--seed", "10000", "--lockstep-pipeline"],
}


def debug_stream(bag_path: Path, ns: str = "") -> Dict[str, object]:
    """Count and SHA-256 of the debug stream's messages, in order, up to and without the frame of the episode's
    last status: the messages after it race the launch's shutdown (rosbag may or may not have written the last
    one), the ones before it are all in the bag. Each message counts as the JSON text of the record it carries
    (protocol_messages.debug_record), the text the node once published, so the digests stay comparable. ``ns``:
    the namespace the mission ran in (mission.launch ns), "" for the root."""
    import rosbag

    digest = hashlib.sha256()
    count = 0
    with rosbag.Bag(str(bag_path)) as bag:
        statuses = [m for _, m, _ in bag.read_messages(topics=[resolve_in(STATUS_TOPIC, ns)])]
        t_end = max((float(s.t) for s in statuses), default=float("inf"))
        for _, msg, _ in bag.read_messages(topics=[resolve_in(DEBUG_TOPIC, ns)]):
            if msg.t >= t_end - 1e-6:
                continue
            digest.update(json.dumps(debug_record(msg)).encode())
            digest.update(b"\n")
            count += 1
    return {"messages": count, "sha256": digest.hexdigest(), "until_t": t_end}


def fly(name: str, out: Path, ns: str = "") -> Optional[dict]:
    """Fly one case (in namespace ``ns``, mission.launch's, "" the root); the golden record (summary without
    wall-clock fields, debug stream), None if it failed."""
    from agri_uav import mission as tool  # rospy and the launch helpers: only when a case is flown

    extra = ["--launch-arg", f"ns:={ns}"] if ns else []
    args = tool.parse(CASES[name] + extra + ["--out", str(out), "--no-plots", "--timeout", "900"])
    summary = tool.run_mission(args)
    return None if summary is None else record(name, summary, out, ns)


def record(name: str, summary: dict, out: Path, ns: str = "") -> dict:
    """The golden record of case ``name`` flown into ``out``: its summary without wall-clock fields and its
    debug stream."""
    return {"case": name, "args": CASES[name],
            "summary": {k: v for k, v in summary.items() if k not in WALL_CLOCK_KEYS + RUN_CHECK_KEYS},
            "debug_stream": debug_stream(out / "mission.bag", ns)}


def golden_path(name: str) -> Path:
    return GOLDEN_DIR / f"{name}.json"


def load(name: str) -> dict:
    return json.loads(golden_path(name).read_text())


def differences(golden: dict, got: dict) -> List[str]:
    """Human-readable differences between a golden record and a new one (empty: identical)."""
    out = []
    gs, ns = golden["summary"], got["summary"]
    for key in sorted(set(gs) | set(ns)):
        if gs.get(key) != ns.get(key):
            out.append(f"summary[{key!r}]: golden {json.dumps(gs.get(key))} now {json.dumps(ns.get(key))}")
    if golden["debug_stream"] != got["debug_stream"]:
        out.append(f"debug stream: golden {golden['debug_stream']} now {got['debug_stream']}")
    return out


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("record", "check", "list"))
    parser.add_argument("cases", nargs="*", help=f"default: all ({', '.join(CASES)})")
    args = parser.parse_args(argv)
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        parser.exit(2, f"goldens: unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}\n")
    names = args.cases or list(CASES)
    if args.action == "list":
        print("\n".join(f"{n}: {' '.join(CASES[n])}" for n in names))
        return 0
    failed = 0
    for name in names:
        with tempfile.TemporaryDirectory(prefix=f"golden-{name}-") as tmp:
            got = fly(name, Path(tmp))
        if got is None:
            print(f"goldens: {name}: the mission wrote no summary", file=sys.stderr)
            failed += 1
            continue
        if args.action == "record":
            got["recorded_on"] = {"python": platform.python_version(), "machine": platform.machine()}
            GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
            golden_path(name).write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
            print(f"goldens: {name}: recorded ({got['debug_stream']['messages']} debug messages)")
        else:
            diff = differences(load(name), got)
            failed += bool(diff)
            print(f"goldens: {name}: " + ("identical" if not diff else "DIFFERS\n  " + "\n  ".join(diff)))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
