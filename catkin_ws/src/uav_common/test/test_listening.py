"""uav_common.listening: a process tree's sockets found (this test's own, and a child's), loopback told from the
rest."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path


from uav_common import listening
from uav_common.listening import Socket

def test_loopback_is_told_from_the_rest() -> None:
    for address, loopback in (("127.0.0.1", True), ("127.3.2.1", True), ("::1", True), ("::ffff:127.0.0.1", True),
                              ("0.0.0.0", False), ("::", False), ("192.0.2.4", False), ("::ffff:192.0.2.4", False),
                              ("fe80::1%eth0", False)):
        assert Socket("tcp", address, 1).is_loopback() is loopback, address
    assert Socket("tcp6", "::", 8080).endpoint() == "[::]:8080"
    assert Socket("udp", "0.0.0.0", 53).endpoint() == "0.0.0.0:53"


def test_a_process_that_is_gone_has_no_tree() -> None:
    assert listening.process_tree(-5) == {} and listening.tree_sockets(-5) == {}
    assert listening.sockets_beyond_loopback(-5) == []


def test_real_sockets_on_the_wildcard_are_reported_and_loopback_ones_not() -> None:
    with socket.socket() as local, socket.socket() as wide, socket.socket(type=socket.SOCK_DGRAM) as udp:
        local.bind(("127.0.0.1", 0))
        local.listen()
        wide.bind(("0.0.0.0", 0))
        wide.listen()
        udp.bind(("0.0.0.0", 0))
        found = listening.sockets_beyond_loopback(os.getpid())
        me = listening.process_tree(os.getpid())[os.getpid()]
        assert f"{me}[{os.getpid()}] tcp 0.0.0.0:{wide.getsockname()[1]}" in found, found
        assert f"{me}[{os.getpid()}] udp 0.0.0.0:{udp.getsockname()[1]}" in found, found
        assert not [line for line in found if line.endswith(f":{local.getsockname()[1]}")], found
        mine = listening.tree_sockets(os.getpid())[os.getpid()][1]
        assert Socket("tcp", "127.0.0.1", local.getsockname()[1]) in mine


def test_a_child_process_socket_is_found_through_the_tree() -> None:
    code = ("import socket, sys\ns = socket.socket()\ns.bind(('0.0.0.0', 0))\ns.listen()\n"
            "print(s.getsockname()[1], flush=True)\nsys.stdin.read()\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        port = int(child.stdout.readline())
        found = listening.sockets_beyond_loopback(os.getpid())
        assert [line for line in found if line.startswith(f"{Path(sys.executable).name[:15]}[{child.pid}] tcp ")
                and line.endswith(f"0.0.0.0:{port}")], found
    finally:
        child.stdin.close()
        child.wait(timeout=10)
