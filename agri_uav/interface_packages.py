#!/usr/bin/env python3
"""Our interface packages (mavros_msgs, gazebo_msgs, geographic_msgs) step aside when the real ones are there.

They are wire-compatible stand-ins (identical MD5 sums). When another copy of one of them is found, a user's ROS
install (``rospack find`` / ``CMAKE_PREFIX_PATH`` outside this workspace) or a checkout elsewhere in
``catkin_ws/src`` (e.g. ``src/mavros/mavros_msgs``), ours gets a ``CATKIN_IGNORE`` file, so catkin builds against
the other copy instead of failing on two packages of one name. When the other copy goes away, the file is removed
again. Only files this tool wrote (they start with MARKER) are ever removed.

``AGRI_UAV_INTERFACES`` overrides the detection: ``auto`` (default), ``ours`` (always build ours) or ``system``
(always step aside). tools/setup.sh runs this before ``catkin build``; the exit code is 0, and the line printed per
package says what was decided and why.

Usage: interface_packages.py [--workspace catkin_ws] [--dry-run]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional
from xml.etree import ElementTree

PACKAGES = ("mavros_msgs", "gazebo_msgs", "geographic_msgs")
MARKER = "# written by agri_uav/interface_packages.py"
OLD_MARKERS = ("# written by tools/interface_packages.py",)  # where it lived before: its files are its own too
MODES = ("auto", "ours", "system")


def package_name(package_xml: Path) -> Optional[str]:
    """The <name> of a package.xml, None if it cannot be read."""
    try:
        node = ElementTree.parse(package_xml).getroot().find("name")
    except (ElementTree.ParseError, OSError):
        return None
    return node.text.strip() if node is not None and node.text else None


def workspace_copies(src: Path, name: str, ours: Path) -> List[Path]:
    """Other packages called `name` under src (catkin's own rule: a CATKIN_IGNORE hides a folder)."""
    found = []
    for root, dirs, files in os.walk(src):
        here = Path(root)
        if "CATKIN_IGNORE" in files and here != ours:
            dirs[:] = []
            continue
        if "package.xml" in files:
            dirs[:] = []  # packages do not nest
            if here != ours and package_name(here / "package.xml") == name:
                found.append(here)
    return found


def _outside(path: Path, workspace: Path) -> bool:
    try:
        path.resolve().relative_to(workspace.resolve())
    except ValueError:
        return True
    return False


def system_copy(name: str, workspace: Path, env: Dict[str, str]) -> Optional[Path]:
    """A copy of `name` the ROS environment resolves outside this workspace (rospack, then CMAKE_PREFIX_PATH)."""
    clean = dict(env)
    for var in ("ROS_PACKAGE_PATH", "CMAKE_PREFIX_PATH"):
        parts = [p for p in env.get(var, "").split(os.pathsep) if p and _outside(Path(p), workspace)]
        clean[var] = os.pathsep.join(parts)
    try:
        out = subprocess.run(["rospack", "find", name], capture_output=True, text=True, env=clean, timeout=30)
        if out.returncode == 0 and out.stdout.strip():
            path = Path(out.stdout.strip())
            if _outside(path, workspace):
                return path
    except (OSError, subprocess.TimeoutExpired):
        pass  # no rospack: fall through to the prefix search
    for prefix in clean["CMAKE_PREFIX_PATH"].split(os.pathsep):
        candidate = Path(prefix) / "share" / name
        if prefix and (candidate / "package.xml").is_file():
            return candidate
    return None


def decide(name: str, workspace: Path, env: Dict[str, str]) -> Optional[str]:
    """Why our `name` must step aside (the other copy), or None to build ours."""
    mode = env.get("AGRI_UAV_INTERFACES", "auto").strip() or "auto"
    if mode not in MODES:
        raise ValueError(f"AGRI_UAV_INTERFACES must be one of {', '.join(MODES)}, got {mode!r}")
    if mode == "ours":
        return None
    if mode == "system":
        return "AGRI_UAV_INTERFACES=system"
    ours = workspace / "src" / name
    others = workspace_copies(workspace / "src", name, ours)
    if others:
        return f"another {name} in the workspace: {others[0]}"
    system = system_copy(name, workspace, env)
    return f"another {name} on the system: {system}" if system is not None else None


def apply(workspace: Path, env: Dict[str, str], dry_run: bool = False) -> Dict[str, Optional[str]]:
    """Write or remove our CATKIN_IGNORE files; returns {package: reason it steps aside, or None}."""
    decisions = {}
    for name in PACKAGES:
        ours = workspace / "src" / name
        ignore = ours / "CATKIN_IGNORE"
        reason = decide(name, workspace, env)
        decisions[name] = reason
        mine = ignore.is_file() and ignore.read_text().startswith((MARKER, *OLD_MARKERS))
        if dry_run or not ours.is_dir():
            continue
        if reason is not None and not ignore.exists():
            ignore.write_text(f"{MARKER}: our {name} steps aside ({reason})\n")
        elif reason is None and mine:
            ignore.unlink()
    return decisions


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workspace", type=Path, default=Path(__file__).resolve().parents[1] / "catkin_ws")
    parser.add_argument("--dry-run", action="store_true", help="only print the decisions")
    args = parser.parse_args(argv)
    try:
        decisions = apply(args.workspace, dict(os.environ), args.dry_run)
    except ValueError as exc:
        print(f"[interfaces] error: {exc}", file=sys.stderr)
        return 2
    for name, reason in decisions.items():
        print(f"[interfaces] {name}: " + (f"using the other copy ({reason})" if reason else "building ours"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
