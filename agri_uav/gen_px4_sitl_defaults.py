#!/usr/bin/env python3
"""Generate uav_sim_bridge/config/px4_sitl_defaults.json: the parameters a fresh PX4 SITL gazebo-classic Iris boots
with, where they differ from the parameter reference's defaults, each with the line of PX4's startup files that
sets it.

A fresh SITL boot (no saved parameters) runs ROMFS/px4fmu_common/init.d-posix/rcS: its SYS_AUTOSTART autoconfig
block (``param set`` SYS_AUTOSTART and the simulated sensors' calibration ids), its ``param set-default`` lines,
then the airframe (init.d-posix/airframes/<SYS_AUTOSTART>_gazebo-classic_iris, which sources
init.d/rc.mc_defaults), then init.d-posix/px4-rc.simulator and, for Gazebo Classic, px4-rc.mavlinksim. Later lines
win. Left out on purpose, because the simulator sets them at run time: the per-instance lines (MAV_SYS_ID,
UXRCE_DDS_KEY = instance + 1), the PX4_SIM_SPEED_FACTOR block (uav_sim_bridge.fcu.params.sim_speed_params),
PX4_PARAM_* environment overrides and UXRCE_DDS_DOM_ID. ``if param compare NAME V`` blocks are taken when V is the
reference default (true on a fresh boot). Only values are taken from the files, never their text.

Usage: gen_px4_sitl_defaults.py PX4_CHECKOUT [--model gazebo-classic_iris] [--out PATH] [--px4-version TEXT]
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Dict, List, Optional, Tuple
from agri_uav import ROOT
CONFIG = ROOT / "catkin_ws" / "src" / "uav_sim_bridge" / "config"
OUT = CONFIG / "px4_sitl_defaults.json"
CATALOGUE = CONFIG / "px4_parameters.json"
ROMFS = Path("ROMFS") / "px4fmu_common"
RUNTIME = frozenset({"MAV_SYS_ID", "UXRCE_DDS_KEY", "UXRCE_DDS_DOM_ID", "SYS_AUTOCONFIG"})

_SET = re.compile(r"^\s*param\s+(set-default|set)\s+(?:-s\s+)?([A-Z0-9_]+)\s+(\S+)")
_COMPARE = re.compile(r"^\s*if\s+param\s+compare\s+([A-Z0-9_]+)\s+(\S+)\s*$")
_SOURCE = re.compile(r"^\s*\.\s+\$\{R\}etc/(init\.d[^\s]*)")
Setting = Tuple[str, float, str]  # name, value, "file:line"


def _number(text: str) -> Optional[float]:
    try:
        return float(text)
    except ValueError:
        return None  # a shell variable ($...): set at run time, not a default


def scan(path: Path, romfs: Path, reference: Dict[str, float], skip_lines: range = range(0)) -> List[Setting]:
    """The literal ``param set[-default]`` lines of one startup file, following ``. ${R}etc/...`` includes."""
    out: List[Setting] = []
    skipping_until_fi = False
    rel = path.relative_to(romfs.parent.parent)
    for no, line in enumerate(path.read_text().splitlines(), start=1):
        if no in skip_lines:
            continue
        cmp_ = _COMPARE.match(line)
        if cmp_:
            default = reference.get(cmp_.group(1))
            skipping_until_fi = default is None or _number(cmp_.group(2)) != default
            continue
        if skipping_until_fi:
            skipping_until_fi = line.strip() != "fi"
            continue
        inc = _SOURCE.match(line)
        if inc:
            target = romfs / inc.group(1)
            if target.is_file():
                out += scan(target, romfs, reference)
            continue
        m = _SET.match(line)
        if m and m.group(2) not in RUNTIME:
            value = _number(m.group(3))
            if value is not None:
                out.append((m.group(2), value, f"{rel}:{no}"))
    return out


def speed_factor_block(rcs: Path) -> range:
    """Line numbers of rcS's PX4_SIM_SPEED_FACTOR block (the simulator scales those itself)."""
    lines = rcs.read_text().splitlines()
    start = next(i for i, line in enumerate(lines, start=1) if "PX4_SIM_SPEED_FACTOR" in line and "if" in line)
    end = next(i for i, line in enumerate(lines, start=1) if i > start and line.strip() == "fi")
    return range(start, end + 1)


def airframe(romfs: Path, model: str) -> Path:
    matches = sorted((romfs / "init.d-posix" / "airframes").glob(f"*_{model}"))
    if len(matches) != 1:
        raise SystemExit(f"expected one airframe file *_{model}, found {[m.name for m in matches]}")
    return matches[0]


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("px4", type=Path, help="a PX4-Autopilot checkout (its ROMFS/ is read)")
    ap.add_argument("--model", default="gazebo-classic_iris", help="PX4_SIM_MODEL (default gazebo-classic_iris)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--px4-version", default="v1.16.0")
    args = ap.parse_args(argv)
    romfs = args.px4 / ROMFS
    catalogue = {r["name"]: r for r in json.loads(CATALOGUE.read_text())["params"]}
    reference = {n: float(r["default"]) for n, r in catalogue.items()}
    rcs = romfs / "init.d-posix" / "rcS"
    frame = airframe(romfs, args.model)
    autostart = int(frame.name.split("_", 1)[0])
    set_line = next(no for no, line in enumerate(rcs.read_text().splitlines(), start=1)
                    if re.match(r"\s*param set SYS_AUTOSTART ", line))
    settings: List[Setting] = [("SYS_AUTOSTART", float(autostart),
                                f"{rcs.relative_to(args.px4)}:{set_line} (the number of {frame.name})")]
    settings += scan(rcs, romfs, reference, speed_factor_block(rcs))
    settings += scan(frame, romfs, reference)
    for extra in ("px4-rc.simulator", "px4-rc.mavlinksim"):
        settings += scan(romfs / "init.d-posix" / extra, romfs, reference)
    final: Dict[str, Setting] = {}
    for setting in settings:  # later lines win, as in the shell
        final[setting[0]] = setting
    rows, absent = [], []
    for name, value, source in sorted(final.values()):
        row = catalogue.get(name)
        if row is None:
            absent.append({"name": name, "value": value, "source": source})
            continue
        if float(row["default"]) == value:
            continue
        typed = int(value) if row["type"] == "INT32" else value
        rows.append({"name": name, "value": typed, "reference_default": row["default"], "source": source})
    doc = {"about": {"generator": "agri-uav px4-sitl-defaults (agri_uav/gen_px4_sitl_defaults.py)",
                     "px4_version": args.px4_version,
                     "model": args.model, "count": len(rows),
                     "boot_order": "rcS (autoconfig, set-default) < airframe (< rc.mc_defaults) < px4-rc.simulator "
                                   "< px4-rc.mavlinksim"},
           "params": rows, "not_in_catalogue": absent}
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"{len(rows)} SITL defaults -> {args.out} ({len(absent)} names the catalogue lacks)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
