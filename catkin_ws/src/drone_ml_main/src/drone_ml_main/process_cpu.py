"""CPU time of the processes of one launch, read from Linux's /proc, to say which process a run's wall time goes to.

Used by ``benchmark/sim_rtf.py`` (the bridge alone) and by the mission's policy node (the summary's
``cpu_ms_per_sim_s``, over the same interval as its real-time factor).

A real-time factor on a machine with ``cores`` cores is bounded by the CPU the run needs per simulated second:
with ``total`` ms of CPU (all processes together) per simulated second, even perfectly shared cores give at most
``cores * 1000 / total`` x real time (:func:`cpu_bound_rtf`). :func:`tree_cpu` reads a process and all its descendants
(roslaunch: rosmaster, every node, and the nodes' own child processes) and names each after its ROS node
(``__name:=``), or after its parent's when it is a child process of a node (the simulator's render child).

Linux only; pure functions apart from the reads of /proc, testable on the test's own process tree. No ROS.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, NamedTuple, Optional


PROC = Path("/proc")
CLOCK_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


class ProcStat(NamedTuple):
    """The fields of /proc/<pid>/stat this module needs: CPU times in seconds (user + system, this process's own
    threads only, not its waited-for children's)."""

    pid: int
    ppid: int
    pgrp: int
    cpu_s: float


def parse_stat(text: str, ticks_per_s: float = CLOCK_TICKS_PER_S) -> ProcStat:
    """One /proc/<pid>/stat line -> :class:`ProcStat`. The command name (field 2) is in parentheses and may itself
    hold spaces and parentheses, so the fields are counted from the last ')'; ValueError for a malformed line."""
    head, sep, tail = text.rpartition(")")
    if not sep or "(" not in head:
        raise ValueError(f"not a /proc/<pid>/stat line: {text[:80]!r}")
    fields = tail.split()
    # after the name: state(3) ppid(4) pgrp(5) session(6) tty_nr(7) tpgid(8) flags(9) minflt(10) cminflt(11)
    # majflt(12) cmajflt(13) utime(14) stime(15): fields[0] is field 3
    if len(fields) < 13:
        raise ValueError(f"a /proc/<pid>/stat line with {len(fields)} fields after the name: {text[:80]!r}")
    pid = int(head.split("(", 1)[0])
    return ProcStat(pid=pid, ppid=int(fields[1]), pgrp=int(fields[2]),
                    cpu_s=(int(fields[11]) + int(fields[12])) / float(ticks_per_s))


def process_name(argv: List[str]) -> str:
    """A process's name for the table: its ROS node name (``__name:=``), else its program's file name (the script's
    for an interpreter running one)."""
    for arg in argv:
        if arg.startswith("__name:="):
            return arg.split(":=", 1)[1]
    words = [a for a in argv if not a.startswith("-")]
    if not words:
        return "?"
    program = Path(words[0]).name
    if program.startswith("python") and len(words) > 1:
        return Path(words[1]).name
    return program


def _read(pid: int) -> Optional[tuple]:
    """(ProcStat, argv) of a live process, None when it is gone or unreadable (it may end while we read)."""
    try:
        stat = parse_stat((PROC / str(pid) / "stat").read_text())
        raw = (PROC / str(pid) / "cmdline").read_bytes()
    except (OSError, ValueError):
        return None
    return stat, [a.decode(errors="replace") for a in raw.split(b"\0") if a]


def tree_cpu(root: int) -> Dict[str, float]:
    """CPU seconds so far of process ``root`` and every live descendant of it, by name (:func:`process_name`). A
    child process (a multiprocessing worker) of a named process is ``"<parent> child"``; processes of one name add
    up."""
    live = {}
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            read = _read(int(entry.name))
            if read is not None:
                live[read[0].pid] = read
    children: Dict[int, List[int]] = {}
    for pid, (stat, _) in live.items():
        children.setdefault(stat.ppid, []).append(pid)
    tree, todo = [], [root] if root in live else []
    while todo:
        pid = todo.pop()
        tree.append(pid)
        todo.extend(children.get(pid, ()))
    names = {pid: process_name(live[pid][1]) for pid in tree}
    cpu: Dict[str, float] = {}
    for pid in tree:
        stat, argv = live[pid]
        name = names[pid]
        if "multiprocessing" in " ".join(argv) and stat.ppid in names:
            name = f"{names[stat.ppid]} child"
        cpu[name] = cpu.get(name, 0.0) + stat.cpu_s
    return cpu


def launch_root(pid: Optional[int] = None) -> Optional[int]:
    """The roslaunch process that started process ``pid`` (default: this one), i.e. its parent when that is
    roslaunch; None for a process started otherwise (rosrun, a shell), whose siblings are not its launch."""
    if pid is None:
        parent: Optional[int] = os.getppid()
    else:
        own = _read(pid)
        parent = own[0].ppid if own is not None else None
    read = _read(parent) if parent else None
    return parent if read is not None and process_name(read[1]) == "roslaunch" else None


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
