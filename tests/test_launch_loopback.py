"""Nothing a launch starts can be reached from beyond this machine unless the shell opts in (docs/network.md).

Every launch file sets an <env ROS_IP> of $(optenv ROS_IP 127.0.0.1) at its top level, which keeps rospy nodes on
loopback; roscpp programs (rosout, rosbag record) keep their XML-RPC server there only through the bind() shim that
catkin_ws/devel/setup.bash preloads (uav_common/src/loopback_bind.c). The sockets themselves are read from /proc
(uav_common.listening): these tests fail without the shim.
"""
from __future__ import annotations

import os
import subprocess
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Tuple
from urllib.parse import urlparse

import pytest
import rosgraph
import rosgraph.network
from launch_dump import ROOT

from drone_ml_main.launcher import RosLaunch, free_port, stop_process
from uav_common import listening


LAUNCH_FILES = sorted(p for p in [*ROOT.glob("launch/*.launch"), *ROOT.glob("catkin_ws/src/*/launch/*.launch")])
RECORDER_LAUNCH = ROOT / "tests" / "data" / "loopback_recorder.launch"
NODES_UP_S = 40.0  # wall s for roslaunch, its master and three nodes on a loaded 2-core machine


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_each_launch_file_pins_its_nodes_to_loopback_by_default(path) -> None:
    root = ET.parse(path).getroot()
    envs = {e.get("name"): e.get("value") for e in root.findall("env")}
    assert envs.get("ROS_IP") == "$(optenv ROS_IP 127.0.0.1)", (path, envs)


def test_the_launch_files_are_found() -> None:
    assert len(LAUNCH_FILES) >= 8, LAUNCH_FILES


def _wait_for_nodes(master_uri: str, names: List[str], timeout: float) -> Dict[str, int]:
    """``{node: XML-RPC port}`` once every node in names has registered with the master (AssertionError after
    timeout wall seconds)."""
    master = rosgraph.Master("/loopback_test", master_uri=master_uri)
    deadline = time.monotonic() + timeout
    while True:
        try:
            return {n: urlparse(master.lookupNode(n)).port for n in names}
        except (rosgraph.MasterError, OSError):
            if time.monotonic() > deadline:
                raise AssertionError(f"nodes {names} not all registered after {timeout} s")
            time.sleep(0.5)


def _listener(root: int, name: str, port: int) -> Optional[listening.Socket]:
    """The TCP socket on port that process name of root's tree listens on, if any."""
    for _pid, (comm, sockets) in listening.tree_sockets(root).items():
        for s in sockets:
            if comm == name and s.proto.startswith("tcp") and s.port == port:
                return s
    return None


@pytest.mark.e2e
@pytest.mark.slow
def test_a_launch_with_rosout_and_a_recorder_listens_on_loopback_only(tmp_path: Path) -> None:
    with RosLaunch([str(RECORDER_LAUNCH), f"out:={tmp_path}"], log_path=tmp_path / "launch.log",
                   ros_home=tmp_path / "ros") as launch:
        ports = _wait_for_nodes(launch.env["ROS_MASTER_URI"],
                                ["/rosout", "/loopback_probe_bag", "/loopback_probe_markers"], NODES_UP_S)
        beyond = launch.sockets_beyond_loopback()
        assert beyond == [], (beyond, os.environ.get("LD_PRELOAD"))
        # the check saw the roscpp servers themselves: they listen, on loopback
        for node, comm in (("/rosout", "rosout"), ("/loopback_probe_bag", "record")):
            s = _listener(launch.process.pid, comm, ports[node])
            assert s is not None and s.is_loopback(), (node, s, listening.tree_sockets(launch.process.pid))
        assert launch.alive()


def test_a_launch_that_is_not_running_has_no_sockets_to_read() -> None:
    with pytest.raises(RuntimeError, match="not running"):
        RosLaunch([str(RECORDER_LAUNCH)]).sockets_beyond_loopback()


@pytest.fixture(scope="module")
def loopback_master(tmp_path_factory) -> Iterator[Tuple[str, Path]]:
    """(URI, ROS_HOME) of a private master on loopback (ROS_HOSTNAME=127.0.0.1: rosgraph binds 127.0.0.1)."""
    port = free_port()
    home = tmp_path_factory.mktemp("ros")
    env = dict(os.environ, ROS_HOSTNAME="127.0.0.1", ROS_HOME=str(home), ROS_LOG_DIR=str(home / "log"))
    proc = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT, start_new_session=True)
    uri = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 20.0
        while not rosgraph.Master("/loopback_test", master_uri=uri).is_online():
            assert proc.poll() is None and time.monotonic() < deadline, "the master did not start"
            time.sleep(0.2)
        yield uri, home
    finally:
        stop_process(proc)


OPT_IN_ADDRESS = "192.0.2.10"  # TEST-NET-1: never a loopback address
# (case, environment beyond the master's, extra arguments, whether rosout opts in to the network); NETWORK stands
# for OPT_IN_ADDRESS
OPT_IN_CASES = [
    ("network_ros_ip", {"ROS_IP": "NETWORK"}, [], True),
    ("ip_remapping", {}, ["__ip:=NETWORK"], True),
    ("ros_hostname_localhost_wins", {"ROS_IP": "NETWORK", "ROS_HOSTNAME": "localhost"}, [], False),
    ("no_address_at_all", {}, [], False),
]


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.parametrize("case,extra_env,args,opted_in", OPT_IN_CASES, ids=[c[0] for c in OPT_IN_CASES])
def test_a_network_address_opts_a_roscpp_program_in(loopback_master, case, extra_env, args, opted_in) -> None:
    # The opt-in is the advertised address, not an interface: a documentation address (RFC 5737) opts in on any
    # machine, one without a network too. roscpp only advertises it; its wildcard binds are then left alone.
    address = OPT_IN_ADDRESS
    uri, home = loopback_master
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_IP", "ROS_HOSTNAME")}
    env.update({k: v.replace("NETWORK", address) for k, v in extra_env.items()}, ROS_MASTER_URI=uri,
               ROS_HOME=str(home), ROS_LOG_DIR=str(home / "log"))
    name = f"rosout_{case}"
    proc = subprocess.Popen(["rosrun", "rosout", "rosout", f"__name:={name}",
                             *(a.replace("NETWORK", address) for a in args)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        port = _wait_for_nodes(uri, [f"/{name}"], 20.0)[f"/{name}"]
        s = _listener(proc.pid, "rosout", port)
        assert s is not None and s.is_loopback() is not opted_in, (case, s, listening.tree_sockets(proc.pid))
        beyond = listening.sockets_beyond_loopback(proc.pid)
        assert (f"rosout[{proc.pid}] tcp 0.0.0.0:{port}" in beyond) is opted_in, (case, beyond)
    finally:
        stop_process(proc)
