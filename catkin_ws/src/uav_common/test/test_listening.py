"""uav_common.listening: /proc/net tables parsed, a process tree's sockets found, loopback told from the rest."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from uav_common import listening
from uav_common.listening import Socket, parse_proc_net

# As a little-endian (x86, arm64) kernel writes them: each 32-bit word of the address in host byte order.
TCP = """\
  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode
   0: 00000000:1F90 00000000:0000 0A 00000000:00000000 00:00000000 00000000     0        0 1001 1 0 100 0 0 10 0
   1: 0100007F:0050 00000000:0000 0A 00000000:00000000 00:00000000 00000000     0        0 1002 1 0 100 0 0 10 0
   2: 0202000A:C350 0102000A:01BB 01 00000000:00000000 00:00000000 00000000     0        0 1003 1 0 20 4 30 10 -1
"""
TCP6 = """\
  sl  local_address                         remote_address                        st tx_queue rx_queue tr tm->when \
retrnsmt   uid  timeout inode
   0: 00000000000000000000000000000000:2328 00000000000000000000000000000000:0000 0A 00000000:00000000 00:00000000 \
00000000     0        0 2001 1 0 100 0 0 10 0
   1: 00000000000000000000000001000000:2329 00000000000000000000000000000000:0000 0A 00000000:00000000 00:00000000 \
00000000     0        0 2002 1 0 100 0 0 10 0
   2: 0000000000000000FFFF00000100007F:232A 00000000000000000000000000000000:0000 0A 00000000:00000000 00:00000000 \
00000000     0        0 2003 1 0 100 0 0 10 0
   3: 0000000000000000FFFF0000020200C0:232B 00000000000000000000000000000000:0000 0A 00000000:00000000 00:00000000 \
00000000     0        0 2004 1 0 100 0 0 10 0
""".replace("\\\n", "")
UDP = """\
   sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode ref pointer drops
  100: 00000000:14E9 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 3001 2 0 0
  101: 0100007F:38A4 0100007F:38A5 01 00000000:00000000 00:00000000 00000000     0        0 3002 2 0 0
  102: 00000000:0000 00000000:0000 07 00000000:00000000 00:00000000 00000000     0        0 3003 2 0 0
"""


def test_tcp_listeners_are_read_and_connections_left_out() -> None:
    assert parse_proc_net(TCP, "tcp") == [Socket("tcp", "0.0.0.0", 8080, 1001), Socket("tcp", "127.0.0.1", 80, 1002)]
    wildcard, local = parse_proc_net(TCP, "tcp")
    assert not wildcard.is_loopback() and local.is_loopback()
    assert wildcard.endpoint() == "0.0.0.0:8080"


def test_ipv6_addresses_decode_with_mapped_loopback_as_loopback() -> None:
    sockets = parse_proc_net(TCP6, "tcp6")
    assert [(s.address, s.port, s.is_loopback()) for s in sockets] == [
        ("::", 9000, False), ("::1", 9001, True), ("::ffff:127.0.0.1", 9002, True), ("::ffff:192.0.2.2", 9003, False)]
    assert sockets[0].endpoint() == "[::]:9000"


def test_udp_bound_sockets_are_read_and_unbound_ones_left_out() -> None:
    assert parse_proc_net(UDP, "udp") == [Socket("udp", "0.0.0.0", 5353, 3001), Socket("udp", "127.0.0.1", 14500, 3002)]


def test_bad_tables_are_refused_with_the_line() -> None:
    with pytest.raises(ValueError, match="unknown protocol"):
        parse_proc_net(TCP, "sctp")
    with pytest.raises(ValueError, match="not a /proc/net/tcp entry"):
        parse_proc_net("header\n 0: garbage\n", "tcp")
    with pytest.raises(ValueError, match="not a /proc/net address"):
        parse_proc_net(TCP.replace("0100007F:0050", "01007F:0050"), "tcp")


def test_the_process_tree_follows_ppid_past_odd_names(tmp_path: Path) -> None:
    for pid, ppid, comm in ((1, 0, "init"), (20, 1, "a b) c"), (30, 20, "leaf"), (40, 0, "other")):
        (tmp_path / str(pid)).mkdir()
        (tmp_path / str(pid) / "stat").write_text(f"{pid} ({comm}) S {ppid} {pid} {pid} 0 -1\n")
        (tmp_path / str(pid) / "comm").write_text(comm + "\n")
    (tmp_path / "self").mkdir()  # not a pid: ignored
    assert listening.process_tree(1, tmp_path) == {1: "init", 20: "a b) c", 30: "leaf"}
    assert listening.process_tree(99, tmp_path) == {}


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
        assert Socket("tcp", "127.0.0.1", local.getsockname()[1], os.fstat(local.fileno()).st_ino) in mine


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
