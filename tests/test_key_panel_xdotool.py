"""The real tkinter key panel (scripts/start_key_control_panel.py) under a virtual display, driven by xdotool
key presses: the strings arrive on /key_control (thesis 2.5.1)."""
from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import Dict
from xmlrpc.client import ServerProxy

import pytest

from drone_ml_main.launcher import RosLaunch, wait_for_master_topic

pytestmark = pytest.mark.e2e  # a ROS master (roslaunch --core) for the panel's topic


WINDOW = "drone_ml_main key control panel"
PANEL_NODE = "/start_key_control_panel"
CALLER_ID = "/test_key_panel_xdotool"


def xdotool(*args: str, env: dict) -> str:
    out = subprocess.run(["xdotool", *args], capture_output=True, text=True, env=env, timeout=30)
    assert out.returncode == 0, f"xdotool {' '.join(args)} failed: {out.stderr}"
    return out.stdout.strip()


def wait_for_subscriber(env: Dict[str, str], node: str, topic: str, timeout: float) -> bool:
    """Poll ``node``'s bus info (its slave API) until it has an outbound connection on ``topic``: a subscriber has
    finished connecting, so what the node publishes from now on reaches it. False after ``timeout`` s.

    :param env: the environment of the master (ROS_MASTER_URI)
    :param node: the publishing node's name
    :param topic: the topic it publishes
    :param timeout: s of wall clock
    """
    master = ServerProxy(env["ROS_MASTER_URI"])
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        code, _, uri = master.lookupNode(CALLER_ID, node)
        if code == 1:
            code, _, connections = ServerProxy(uri).getBusInfo(CALLER_ID)
            # (id, destination, direction, transport, topic, connected, info): 'o' = to a subscriber
            if code == 1 and any(c[2] == "o" and c[4] == topic for c in connections):
                return True
        time.sleep(0.1)
    return False


@pytest.mark.skipif(shutil.which("xdotool") is None, reason="xdotool is installed by make setup")
def test_panel_key_presses_reach_key_control(tmp_path: Path) -> None:
    assert os.environ.get("DISPLAY"), "needs an X display: make test runs the suite under Xvfb"
    with RosLaunch(["--core"], log_path=tmp_path / "core.log") as core:
        env = dict(core.env)
        echo_log = open(tmp_path / "echo.txt", "w")
        panel = subprocess.Popen(["rosrun", "drone_ml_main", "start_key_control_panel.py"], env=env,
                                 stdout=open(tmp_path / "panel.log", "w"), stderr=subprocess.STDOUT)
        echo = None
        try:
            window = xdotool("search", "--sync", "--onlyvisible", "--name", WINDOW, env=env).splitlines()[0]
            assert wait_for_master_topic(env, "/key_control", 30.0), "the panel never advertised /key_control"
            echo = subprocess.Popen(["rostopic", "echo", "-p", "/key_control"], env=env, stdout=echo_log,
                                    stderr=subprocess.STDOUT)
            assert wait_for_subscriber(env, PANEL_NODE, "/key_control", 30.0), \
                "rostopic echo never connected to the panel's /key_control publisher"
            for key in ("w", "s", "Up", "Left", "x", "q", "e", "h"):
                xdotool("windowfocus", "--sync", window, env=env)
                xdotool("key", key, env=env)
                time.sleep(0.3)
            text = ""
            for attempt in range(5):  # the entry box may not have the focus yet on a loaded machine: try again
                xdotool("windowfocus", "--sync", window, env=env)
                xdotool("key", "g", env=env)
                time.sleep(0.5 * (attempt + 1))
                xdotool("type", "--delay", "50", "--", "-5 -2 4", env=env)
                xdotool("key", "Return", env=env)
                deadline = time.monotonic() + 5.0
                while time.monotonic() < deadline and "g -5" not in text:
                    text = (tmp_path / "echo.txt").read_text()
                    time.sleep(0.2)
                if "g -5" in text:
                    break
        finally:
            for proc in (panel, echo):
                if proc is None:
                    continue
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
            echo_log.close()
    lines = [ln.split(",", 1)[1] for ln in text.splitlines()[1:] if "," in ln]
    for key in ("w", "s", "Up", "Left", "x", "q", "e", "h"):
        assert key in lines, f"'{key}' not seen on /key_control; got {lines}"
    goto = [ln for ln in lines if ln.startswith("g ")]
    assert goto and [float(v) for v in goto[-1].split()[1:]] == [-5.0, -2.0, 4.0], lines
