"""CPU time of the processes of one launch, read with psutil, to say which process a run's wall time goes to.

Used by ``agri_uav/sim_rtf.py`` (the bridge alone) and by the mission's policy node (the summary's
``cpu_ms_per_sim_s``, over the same interval as its real-time factor).

A real-time factor on a machine with ``cores`` cores is bounded by the CPU the run needs per simulated second:
with ``total`` ms of CPU (all processes together) per simulated second, even perfectly shared cores give at most
``cores * 1000 / total`` x real time (:func:`cpu_bound_rtf`). :func:`tree_cpu` reads a process and all its descendants
(roslaunch: rosmaster, every node, and the nodes' own child processes) and names each after its ROS node
(``__name:=``), or after its parent's when it is a child process of a node (the simulator's render child).

psutil (Debian's python3-psutil, rosdep key python3-psutil) does the reading; a process that ends while we read is
left out. No ROS.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Optional

import psutil

from uav_common.listening import GONE, tree_processes

# roslaunch as its script, or as make mission runs it (python -m drone_ml_main.launch_events: roslaunch itself)
ROSLAUNCH_NAMES = ("roslaunch", "roslaunch (launch_events)")


def process_name(argv: List[str]) -> str:
    """A process's name for the table: its ROS node name (``__name:=``), else its program's file name (the script's
    for an interpreter running one)."""
    for arg in argv:
        if arg.startswith("__name:="):
            return arg.split(":=", 1)[1]
    if "drone_ml_main.launch_events" in argv:
        return ROSLAUNCH_NAMES[1]
    words = [a for a in argv if not a.startswith("-")]
    if not words:
        return "?"
    program = Path(words[0]).name
    if program.startswith("python") and len(words) > 1:
        return Path(words[1]).name
    return program


def tree_cpu(root: int) -> Dict[str, float]:
    """CPU seconds so far (user + system of each process's own threads) of process ``root`` and every live
    descendant of it, by name (:func:`process_name`). A child process (a multiprocessing worker) of a named process
    is ``"<parent> child"``; processes of one name add up."""
    read = {}
    for proc in tree_processes(root):
        try:
            with proc.oneshot():
                times = proc.cpu_times()
                read[proc.pid] = (proc.ppid(), proc.cmdline(), times.user + times.system)
        except GONE:
            continue
    names = {pid: process_name(argv) for pid, (_, argv, _) in read.items()}
    cpu: Dict[str, float] = {}
    for pid, (ppid, argv, cpu_s) in read.items():
        name = names[pid]
        if "multiprocessing" in " ".join(argv) and ppid in names:
            name = f"{names[ppid]} child"
        cpu[name] = cpu.get(name, 0.0) + cpu_s
    return cpu


def launch_root(pid: Optional[int] = None) -> Optional[int]:
    """The roslaunch process that started process ``pid`` (default: this one), i.e. its parent when that is
    roslaunch; None for a process started otherwise (rosrun, a shell), whose siblings are not its launch."""
    try:
        parent = psutil.Process(pid if pid is not None else os.getpid()).parent()
        if parent is not None and process_name(parent.cmdline()) in ROSLAUNCH_NAMES:
            return parent.pid
    except GONE:
        pass
    return None


def own_cpu_s() -> float:
    """CPU seconds so far of this process (all its threads)."""
    t = os.times()
    return t.user + t.system


def ms_per_sim_s(before: Mapping[str, float], after: Mapping[str, float], sim_s: float) -> Dict[str, float]:
    """CPU ms per simulated second of each name between two readings, largest first; a process that started between
    them counts from 0, one that ended is left out (its CPU is not known)."""
    if sim_s <= 0:
        raise ValueError(f"need a positive simulated interval, got {sim_s} s")
    share = {name: 1000.0 * (cpu - before.get(name, 0.0)) / sim_s for name, cpu in after.items()}
    return {name: round(ms, 1) for name, ms in sorted(share.items(), key=lambda kv: -kv[1])}


def cpu_bound_rtf(ms_by_name: Iterable[float], cores: int) -> float:
    """The real-time factor ``cores`` perfectly shared cores would allow for this much CPU per simulated second."""
    total = sum(ms_by_name)
    if total <= 0 or cores < 1:
        raise ValueError(f"need positive CPU ms ({total}) and cores ({cores})")
    return round(cores * 1000.0 / total, 2)
