"""The bind() shim (src/loopback_bind.c, docs/network.md): a wildcard bind in a process with roscpp loaded becomes
loopback unless the advertised address (first __hostname:=/__ip:=, else ROS_HOSTNAME, else ROS_IP) is a network
one; other processes are untouched. Each case runs a small Python program under LD_PRELOAD: it binds before and
after loading libxmlrpcpp or libroscpp (ctypes) and prints the addresses it got. No ROS master."""
from __future__ import annotations

import ctypes.util
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Dict, List

import pytest

SHIM = Path(__file__).resolve().parents[3] / "devel" / "lib" / "libuav_loopback_bind.so"  # catkin_ws/devel
NETWORK = "192.0.2.10"  # any non-loopback address: the rule reads the variable, it does not resolve it

PROGRAM = """
import ctypes, json, socket, sys

def bound(family, address):
    with socket.socket(family) as s:
        s.bind((address, 0))
        return s.getsockname()[0]

out = {"before": bound(socket.AF_INET, "0.0.0.0")}
ctypes.CDLL(sys.argv[1])
out.update(v4=bound(socket.AF_INET, "0.0.0.0"), v6=bound(socket.AF_INET6, "::"),
           given=bound(socket.AF_INET, "127.0.0.2"))
print(json.dumps(out))
"""


def _run(env: Dict[str, str], args: List[str] = (), library: str = "xmlrpcpp") -> Dict[str, str]:
    assert SHIM.is_file(), f"{SHIM} is not built: make build"
    name = ctypes.util.find_library(library)
    assert name, f"lib{library} not found (python3-rosbag / ros-core-python-dev bring it)"
    base = {k: v for k, v in os.environ.items() if k not in ("ROS_IP", "ROS_HOSTNAME", "LD_PRELOAD")}
    proc = subprocess.run([sys.executable, "-c", PROGRAM, name, *args], env={**base, **env, "LD_PRELOAD": str(SHIM)},
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


LOOPBACK = {"before": "0.0.0.0", "v4": "127.0.0.1", "v6": "::1", "given": "127.0.0.2"}
OPEN = {"before": "0.0.0.0", "v4": "0.0.0.0", "v6": "::", "given": "127.0.0.2"}
CASES = [
    ("no_address", {}, [], LOOPBACK),
    ("loopback_ros_ip", {"ROS_IP": "127.0.0.1"}, [], LOOPBACK),
    ("localhost_hostname", {"ROS_HOSTNAME": "localhost"}, [], LOOPBACK),
    ("ipv6_loopback", {"ROS_IP": "::1"}, [], LOOPBACK),
    ("empty_ros_ip_is_no_address", {"ROS_IP": ""}, [], LOOPBACK),
    ("network_ros_ip", {"ROS_IP": NETWORK}, [], OPEN),
    ("network_hostname", {"ROS_HOSTNAME": "uav-sim.local"}, [], OPEN),
    ("hostname_wins_over_ip", {"ROS_IP": NETWORK, "ROS_HOSTNAME": "localhost"}, [], LOOPBACK),
    ("hostname_wins_open", {"ROS_IP": "127.0.0.1", "ROS_HOSTNAME": NETWORK}, [], OPEN),
    ("ip_remapping_wins", {"ROS_IP": "127.0.0.1"}, [f"__ip:={NETWORK}"], OPEN),
    ("hostname_remapping_wins", {"ROS_IP": NETWORK}, ["__hostname:=localhost"], LOOPBACK),
]


@pytest.mark.parametrize("case,env,args,expected", CASES, ids=[c[0] for c in CASES])
def test_the_opt_in_rule(case, env, args, expected) -> None:
    """before: no roscpp yet, untouched; v4/v6: the wildcards after libxmlrpcpp is loaded; given: an explicit
    address is never changed."""
    assert _run(env, args) == expected, case


def test_libroscpp_alone_counts_as_roscpp() -> None:
    assert _run({}, library="roscpp")["v4"] == "127.0.0.1"


def test_a_program_without_roscpp_is_untouched() -> None:
    """ctypes loads a library that is not roscpp's: the wildcard stays."""
    assert _run({}, library="m") == {**OPEN, "v6": "::"}
