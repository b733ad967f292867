"""Which sockets of a process tree can be reached from beyond this machine (docs/network.md).

Given a root PID (a roslaunch), lists the listening TCP sockets and the bound UDP sockets of it and each of its
descendants whose local address is not loopback, as ``"rosout[1234] tcp 0.0.0.0:34567"``. psutil (Debian's
python3-psutil, rosdep key python3-psutil) reads the process tree and each process's sockets; a process that ends
(or whose sockets we may not read) while we look is left out, not an error. No ROS.
"""
from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass
from typing import Dict, List, Tuple

import psutil

# a process that ended (or is not ours to read) while we look; ValueError: a pid < 0
GONE = (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess, ValueError)


@dataclass(frozen=True)
class Socket:
    """One bound socket: its protocol ("tcp", "tcp6", "udp", "udp6"), local address and port."""

    proto: str
    address: str
    port: int

    def is_loopback(self) -> bool:
        ip = ipaddress.ip_address(self.address.split("%", 1)[0])  # a scoped IPv6 address carries %interface
        mapped = getattr(ip, "ipv4_mapped", None)  # ::ffff:127.0.0.1 is loopback too
        return ip.is_loopback or (mapped is not None and mapped.is_loopback)

    def endpoint(self) -> str:
        """``0.0.0.0:34567`` or ``[::]:34567``."""
        return f"[{self.address}]:{self.port}" if ":" in self.address else f"{self.address}:{self.port}"


def _proto(conn) -> str:
    kind = "tcp" if conn.type == socket.SOCK_STREAM else "udp"
    return kind + ("6" if conn.family == socket.AF_INET6 else "")


def process_sockets(proc: psutil.Process) -> List[Socket]:
    """The listening TCP and bound UDP (any local port) sockets process ``proc`` holds, by endpoint."""
    found = set()
    for conn in proc.connections(kind="inet"):
        if not conn.laddr or conn.laddr.port == 0:
            continue  # unbound
        if conn.type == socket.SOCK_STREAM and conn.status != psutil.CONN_LISTEN:
            continue  # a TCP connection: it listens for nobody
        found.add(Socket(_proto(conn), conn.laddr.ip, conn.laddr.port))
    return sorted(found, key=Socket.endpoint)


def tree_processes(root: int) -> List[psutil.Process]:
    """Process ``root`` and its live descendants, [] when it is gone (drone_ml_main.process_cpu reads them too)."""
    try:
        top = psutil.Process(root)
        return [top] + top.children(recursive=True)
    except GONE:
        return []


def process_tree(root: int) -> Dict[int, str]:
    """``{pid: name}`` of root and all its live descendants (name: the kernel's comm); ``{}`` when root is gone."""
    tree = {}
    for proc in tree_processes(root):
        try:
            tree[proc.pid] = proc.name()
        except GONE:
            continue
    return tree


def tree_sockets(root: int) -> Dict[int, Tuple[str, List[Socket]]]:
    """``{pid: (name, [Socket])}``: the listening TCP and bound UDP sockets of each process of root's tree.

    :param root: the tree's root PID (e.g. a roslaunch's); a root that is gone gives ``{}``.
    """
    table = {}
    for proc in tree_processes(root):
        try:
            table[proc.pid] = (proc.name(), process_sockets(proc))
        except GONE:
            continue
    return table


def sockets_beyond_loopback(root: int) -> List[str]:
    """The listening TCP and bound UDP sockets of root's process tree whose local address is not loopback.

    :param root: the tree's root PID (e.g. a roslaunch's).
    :returns: one ``"name[pid] proto address:port"`` line per socket and process holding it, sorted; ``[]`` when
        every socket is on loopback (or the tree is gone).
    """
    return sorted(f"{name}[{pid}] {s.proto} {s.endpoint()}"
                  for pid, (name, sockets) in tree_sockets(root).items()
                  for s in sockets if not s.is_loopback())
