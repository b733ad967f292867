"""Which sockets of a process tree can be reached from beyond this machine (docs/network.md).

Given a root PID (a roslaunch), walks its descendants through the ``ppid`` field of ``/proc/<pid>/stat``, maps the
socket inodes of each process's ``/proc/<pid>/fd`` to the entries of ``/proc/net/tcp``, ``tcp6``, ``udp`` and
``udp6``, and reports the listening TCP sockets and the bound UDP sockets whose local address is not loopback, as
``"rosout[1234] tcp 0.0.0.0:34567"``. Linux only; no ROS, no third-party modules. A process that ends (or whose fds
we may not read) while we look is left out, not an error.
"""
from __future__ import annotations

import ipaddress
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Set, Tuple

PROC = Path("/proc")
TCP_LISTEN = 0x0A  # include/net/tcp_states.h
PROTOCOLS = ("tcp", "tcp6", "udp", "udp6")


@dataclass(frozen=True)
class Socket:
    """One bound socket of /proc/net/<proto>: its protocol, local address and port, and inode."""

    proto: str
    address: str
    port: int
    inode: int

    def is_loopback(self) -> bool:
        ip = ipaddress.ip_address(self.address)
        mapped = getattr(ip, "ipv4_mapped", None)  # ::ffff:127.0.0.1 is loopback too
        return ip.is_loopback or (mapped is not None and mapped.is_loopback)

    def endpoint(self) -> str:
        """``0.0.0.0:34567`` or ``[::]:34567``."""
        return f"[{self.address}]:{self.port}" if ":" in self.address else f"{self.address}:{self.port}"


def _decode_address(hex_address: str) -> str:
    """/proc/net's local address: 32-bit words in the host's byte order, printed as hex (8 digits for IPv4, 32)."""
    if len(hex_address) not in (8, 32):
        raise ValueError(f"not a /proc/net address: {hex_address!r}")
    words = [bytes.fromhex(hex_address[k:k + 8]) for k in range(0, len(hex_address), 8)]
    ip = ipaddress.ip_address(b"".join(w[::-1] if sys.byteorder == "little" else w for w in words))
    mapped = getattr(ip, "ipv4_mapped", None)
    return f"::ffff:{mapped}" if mapped is not None else str(ip)  # one spelling whatever the Python version


def parse_proc_net(text: str, proto: str) -> List[Socket]:
    """The listening (TCP) or bound (UDP: any local port) sockets of one /proc/net/<proto> table.

    :param text: the table's text, header line included.
    :param proto: "tcp", "tcp6", "udp" or "udp6" (which table it is).
    :raises ValueError: for an unknown protocol or a line that is not a /proc/net entry.
    """
    if proto not in PROTOCOLS:
        raise ValueError(f"unknown protocol {proto!r}: one of {PROTOCOLS}")
    sockets = []
    for line in text.splitlines()[1:]:
        fields = line.split()
        if not fields:
            continue
        if len(fields) < 10 or ":" not in fields[1]:
            raise ValueError(f"not a /proc/net/{proto} entry: {line!r}")
        hex_address, hex_port = fields[1].split(":")
        port, state, inode = int(hex_port, 16), int(fields[3], 16), int(fields[9])
        if port == 0 or (proto.startswith("tcp") and state != TCP_LISTEN):
            continue  # unbound, or a TCP connection (it listens for nobody)
        sockets.append(Socket(proto, _decode_address(hex_address), port, inode))
    return sockets


def _read(path: Path) -> str:
    try:
        return path.read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return ""


def process_tree(root: int, proc: Path = PROC) -> Dict[int, str]:
    """``{pid: name}`` of root and all its descendants (name: /proc/<pid>/comm), from one pass over /proc/*/stat.

    :param root: the PID the tree starts at; a root that is gone gives ``{}``.
    """
    children: Dict[int, List[int]] = {}
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        stat = _read(entry / "stat")
        if stat:  # "pid (comm) state ppid ...": comm may hold spaces and parentheses, so split after the last ')'
            ppid = int(stat[stat.rindex(")") + 1:].split()[1])
            children.setdefault(ppid, []).append(int(entry.name))
    tree: Dict[int, str] = {}
    todo = [root]
    while todo:
        pid = todo.pop()
        name = _read(proc / str(pid) / "comm").strip()
        if not name or pid in tree:
            continue  # gone meanwhile
        tree[pid] = name
        todo.extend(children.get(pid, []))
    return tree


def socket_inodes(pid: int, proc: Path = PROC) -> Set[int]:
    """The inodes of the sockets process pid holds open (``socket:[inode]`` links in /proc/<pid>/fd)."""
    inodes = set()
    try:
        fds = list((proc / str(pid) / "fd").iterdir())
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return inodes
    for fd in fds:
        try:
            target = os.readlink(fd)
        except OSError:
            continue  # closed meanwhile
        if target.startswith("socket:["):
            inodes.add(int(target[len("socket:["):-1]))
    return inodes


def bound_sockets(pid: int, proc: Path = PROC) -> Dict[int, Socket]:
    """``{inode: Socket}`` of every listening TCP and bound UDP socket of pid's network namespace."""
    table: Dict[int, Socket] = {}
    for proto in PROTOCOLS:
        for s in parse_proc_net(_read(proc / str(pid) / "net" / proto), proto):
            table[s.inode] = s
    return table


def tree_sockets(root: int, proc: Path = PROC) -> Dict[int, Tuple[str, List[Socket]]]:
    """``{pid: (name, [Socket])}``: the listening TCP and bound UDP sockets of each process of root's tree.

    :param root: the tree's root PID (e.g. a roslaunch's); a root that is gone gives ``{}``.
    """
    tree = process_tree(root, proc)
    table = bound_sockets(root, proc) if tree else {}
    return {pid: (name, sorted((table[i] for i in socket_inodes(pid, proc) if i in table), key=Socket.endpoint))
            for pid, name in tree.items()}


def sockets_beyond_loopback(root: int, proc: Path = PROC) -> List[str]:
    """The listening TCP and bound UDP sockets of root's process tree whose local address is not loopback.

    :param root: the tree's root PID (e.g. a roslaunch's).
    :returns: one ``"name[pid] proto address:port"`` line per socket and process holding it, sorted; ``[]`` when
        every socket is on loopback (or the tree is gone).
    """
    return sorted(f"{name}[{pid}] {s.proto} {s.endpoint()}"
                  for pid, (name, sockets) in tree_sockets(root, proc).items()
                  for s in sockets if not s.is_loopback())
