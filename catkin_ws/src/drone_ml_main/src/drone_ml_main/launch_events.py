"""roslaunch with a record of which process died, from roslaunch's own ProcessListener API.

``python -m drone_ml_main.launch_events <roslaunch arguments>`` is roslaunch (the same ``roslaunch.main``), plus a
:class:`roslaunch.pmon.ProcessListener` that appends one JSON line per process that dies on its own (roslaunch does
not report the ones it stops at shutdown) to the file named by ``$AGRI_UAV_LAUNCH_EVENTS``: the roslaunch process
name, the node's name, its exit code (negative: the signal that killed it; None: unknown) and whether it was
required. ``make mission`` reads it to say which node ended a mission (:func:`first_required_death`) instead of
parsing roslaunch's coloured console output.
"""
from __future__ import annotations

import json
import os
import sys
import threading
import time
from pathlib import Path
from typing import List, Optional, Sequence

EVENTS_ENV = "AGRI_UAV_LAUNCH_EVENTS"  # where the exits go (JSON lines)


def node_of(process_name: str) -> str:
    """roslaunch names a node's process ``<node>-<n>``: the node's name."""
    head, sep, tail = process_name.rpartition("-")
    return head if sep and tail.isdigit() else process_name


class ExitRecorder:
    """A roslaunch ProcessListener writing each process death as a JSON line to ``path``.

    :param path: the events file (appended to)
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.parent = None  # the ROSLaunchParent, for its process monitor (required or not)
        self._lock = threading.Lock()

    def process_died(self, process_name: str, exit_code: Optional[int]) -> None:
        pm = getattr(self.parent, "pm", None)
        proc = pm.get_process(process_name) if pm is not None else None  # still registered while listeners run
        event = {"process": process_name, "node": node_of(process_name), "exit_code": exit_code,
                 "required": bool(getattr(proc, "required", False)), "wall_time": round(time.time(), 3)}
        with self._lock, open(self.path, "a", encoding="utf-8") as f:
            f.write(json.dumps(event) + "\n")


def _install(recorder: ExitRecorder) -> None:
    """Hand ``recorder`` to every ROSLaunchParent roslaunch.main makes (it takes process_listeners, main passes
    none)."""
    from roslaunch import parent as roslaunch_parent

    original = roslaunch_parent.ROSLaunchParent.__init__

    def __init__(self, *args, **kwargs):
        kwargs["process_listeners"] = list(kwargs.get("process_listeners") or []) + [recorder]
        original(self, *args, **kwargs)
        recorder.parent = self

    roslaunch_parent.ROSLaunchParent.__init__ = __init__


def read_exits(path: Path) -> List[dict]:
    """The recorded deaths in order; [] when the file is missing. A line cut short (roslaunch killed while
    writing) is left out."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError:
        return []
    exits = []
    for line in lines:
        try:
            exits.append(json.loads(line))
        except ValueError:
            continue
    return exits


def first_required_death(path: Path) -> Optional[dict]:
    """The first required node that died (it ended the launch), or None."""
    return next((e for e in read_exits(path) if e.get("required")), None)


def main(argv: Optional[Sequence[str]] = None) -> None:
    """roslaunch with the exit recorder when $AGRI_UAV_LAUNCH_EVENTS names a file."""
    import roslaunch

    path = os.environ.get(EVENTS_ENV)
    if path:
        _install(ExitRecorder(Path(path)))
    roslaunch.main(["roslaunch"] + list(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    main()
