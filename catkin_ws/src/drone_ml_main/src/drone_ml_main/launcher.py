"""Start and stop a roslaunch with its own master, for the Make targets (demo, missions, benchmarks).

Each run gets a private master on a free port, so it never collides with a user's roscore or another run, and
is stopped by the PID we started (SIGINT to its process group, then SIGTERM, then SIGKILL).
"""
from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Set

from drone_ml_main import launch_events
from uav_common import listening


# Masters listen below the kernel's ephemeral range (32768 and up on Linux), where every node's XML-RPC and TCPROS
# server takes its port: a port handed out here cannot be taken by a node of a run started meanwhile.
MASTER_PORTS = range(20000, 32000)
_handed_out: Set[int] = set()  # ports given to runs of this process (runs side by side, agri_uav/run_pool.py)
_ports_lock = threading.Lock()


def free_port() -> int:
    """A TCP port for a master: free now, below the ephemeral range, never handed out twice by this process."""
    with _ports_lock:
        start = random.randrange(len(MASTER_PORTS))
        for k in range(len(MASTER_PORTS)):
            port = MASTER_PORTS[(start + k) % len(MASTER_PORTS)]
            if port in _handed_out:
                continue
            with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    continue
            _handed_out.add(port)
            return port
    raise RuntimeError(f"no free master port in {MASTER_PORTS.start}..{MASTER_PORTS.stop - 1}")


class RosLaunch:
    """``with RosLaunch(["uav_sim_bridge", "x.launch", "rtf:=0"], log_path=...) as launch:`` then use launch.env.

    ``ros_home``: a ROS_HOME (logs under ros_home/log, roslaunch's run id files) of this launch's own, for launches
    side by side; made absolute, since roslaunch starts every node in it. ``events_path``: a file where each
    process that dies on its own is recorded as a JSON line, by roslaunch's ProcessListener
    (:mod:`drone_ml_main.launch_events`, which then runs roslaunch in this interpreter).
    """

    def __init__(self, args: Sequence[str], log_path: Optional[Path] = None, port: Optional[int] = None,
                 ros_home: Optional[Path] = None, events_path: Optional[Path] = None) -> None:
        self.args = list(args)
        self.events_path = Path(events_path) if events_path is not None else None
        self.port = port or free_port()
        self.log_path = log_path
        self.env: Dict[str, str] = dict(os.environ)
        self.env["ROS_MASTER_URI"] = f"http://127.0.0.1:{self.port}"
        self.env.setdefault("ROS_HOSTNAME", "127.0.0.1")
        if ros_home is not None:
            home = Path(ros_home).resolve()
            self.env.update(ROS_HOME=str(home), ROS_LOG_DIR=str(home / "log"))
        self.process: Optional[subprocess.Popen] = None
        self._log_file = None

    def __enter__(self) -> "RosLaunch":
        cmd: List[str] = ["roslaunch", "-p", str(self.port)] + self.args
        if self.events_path is not None:  # roslaunch itself, recording which process died (launch_events)
            self.events_path.unlink(missing_ok=True)
            self.env[launch_events.EVENTS_ENV] = str(self.events_path)
            cmd = [sys.executable, "-m", "drone_ml_main.launch_events"] + cmd[1:]
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._log_file = open(self.log_path, "w")
        self.process = subprocess.Popen(cmd, env=self.env, stdout=self._log_file or subprocess.DEVNULL,
                                        stderr=subprocess.STDOUT, start_new_session=True)
        return self

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def __exit__(self, *exc) -> None:
        self.stop()

    def sockets_beyond_loopback(self) -> List[str]:
        """The sockets of this launch's processes (roslaunch, its master, every node and their children) that
        listen (TCP) or are bound (UDP) on an address other than loopback, as ``"rosout[1234] tcp 0.0.0.0:34567"``
        (uav_common.listening); ``[]`` when everything stays on this machine (docs/network.md).

        :raises RuntimeError: when the launch is not running (nothing to look at).
        """
        if not self.alive():
            raise RuntimeError("the launch is not running: its sockets cannot be read")
        return listening.sockets_beyond_loopback(self.process.pid)

    def stop(self, timeout: float = 20.0) -> None:
        """Stop roslaunch and everything it started (its own process group)."""
        if self.process is None:
            return
        pgid = self.process.pid  # start_new_session: the child leads its own group
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            if self.process.poll() is not None:
                break
            try:
                os.killpg(pgid, sig)
            except ProcessLookupError:
                break
            try:
                self.process.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                continue
        # Children that outlived roslaunch (same group) get the same end.
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.process = None
        with _ports_lock:
            _handed_out.discard(self.port)  # the master is gone: the port may serve a later run
        if self._log_file is not None:
            self._log_file.close()
            self._log_file = None


def stop_process(proc: Optional[subprocess.Popen], timeout: float = 5.0, group: bool = True) -> None:
    """SIGINT, then SIGTERM, then SIGKILL to the process (its own group when it leads one), by PID."""
    if proc is None or proc.poll() is not None:
        return
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        try:
            if group:
                os.killpg(proc.pid, sig)
            else:
                proc.send_signal(sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=timeout)
            return
        except subprocess.TimeoutExpired:
            continue


def wait_for_master_topic(env: Dict[str, str], topic: str, timeout: float) -> bool:
    """Poll `rostopic list` until topic appears (True) or the timeout passes (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        out = subprocess.run(["rostopic", "list"], env=env, capture_output=True, text=True, timeout=30)
        if out.returncode == 0 and topic in out.stdout.split():
            return True
        time.sleep(1.0)
    return False
