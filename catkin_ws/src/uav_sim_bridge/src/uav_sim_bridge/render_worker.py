"""Camera rendering in a child process, so the simulator keeps stepping physics on the other core.

PyBullet holds the GIL while it renders, so a thread would not help. The child builds its own copy of the world
from the same WorldConfig (same seed: identical terrain, trees and textures) and mirrors every target move it is
told about; the Iris itself never appears in either camera's view, so the child does not need it.

Requests and moves travel through one pipe, in order, so a frame is always rendered with the targets where the
simulator had them when it asked. Nothing here ever waits on the child's pipe: what it does not take at once waits in
an outbox (a newer pose of a target replaces the one waiting: only the latest matters), written whenever the worker
is called again; frames are read by a thread, so a child stopped halfway through sending one stalls that thread only.
Target moves come from service callbacks that hold the simulator's lock, so a stopped child must never block them.

The child is supervised, so a crash or a hang costs frames, never the simulation: when it dies, it is started
again (its world rebuilt with the targets where they are now) and the frames in flight are asked for again; when
no frame comes back within collect()'s timeout, or the pipe takes nothing for ``write_timeout`` s, it counts as
hung, is killed (by its PID) and started again, and the frames it was asked for are dropped (counted; those still in
the outbox are asked of the new child). Past ``max_restarts``, :class:`RenderWorkerFailed` hands the frames not
rendered back to the caller, which renders in its own process from then on. Every restart, timeout, dropped frame
and replaced move is counted (:meth:`RenderWorker.counters`).
"""
from __future__ import annotations

import multiprocessing as mp
import queue
import select
import signal
import threading
import time
from collections import deque
from multiprocessing.connection import Connection
from typing import Callable, Deque, Dict, List, Optional, Sequence, Tuple, Union

from uav_sim_bridge.cameras import DOWNWARD, FRONTAL, CameraFrame, CameraSpec
from uav_sim_bridge.world import World, WorldConfig


Result = Tuple[str, float, CameraFrame]
Request = Tuple[str, float, Tuple[float, ...], Tuple[float, ...]]  # camera name, stamp (s), position, orientation
Pose = Tuple[float, float, float]  # x (m), y (m), yaw (rad) of a target
Outgoing = Union[Dict[str, Pose], Tuple]  # moves not yet written (newest pose per target), or one render request
WAIT_SLICE_S = 0.05  # s (wall): while collect() waits, it writes the outbox this often (moves come from threads)
END_WAIT_S = 5.0  # s (wall) a child, then its reader thread, may take to end


def _serve(conn, config: WorldConfig, target_xy: List[Tuple[float, float]],
           specs: Sequence[CameraSpec]) -> None:
    import pybullet as p

    # Ctrl-C (roslaunch's SIGINT to the group) is the parent's to handle: it stops this child through the pipe.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    client = p.connect(p.DIRECT)
    world = World(client, config, target_xy=target_xy)
    by_name = {s.name: s for s in specs}
    conn.send(("ready", world.renderer_used))
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            break
        kind = msg[0]
        if kind == "render":
            _, name, stamp, position, orientation = msg
            f = world.render(by_name[name], position, orientation)
            conn.send(("frame", name, stamp, f.bgr, f.depth_m, f.segmentation))
        elif kind == "move":
            _, name, x, y, yaw = msg
            world.move_model(name, x, y, yaw)
        elif kind == "stop":
            break
    p.disconnect(client)


class RenderWorkerFailed(RuntimeError):
    """The render process failed and may not be restarted again; ``unrendered`` are the requests it lost."""

    def __init__(self, why: str, unrendered: Sequence[Request]) -> None:
        super().__init__(why)
        self.unrendered: List[Request] = list(unrendered)



def _read(conn: Connection, inbox: "queue.Queue[Tuple[int, Optional[tuple]]]", child: int) -> None:
    """Hand what one child sends to the inbox, tagged with the child's number, then None once it is gone.

    A thread: a child stopped halfway through sending a frame blocks this thread, never the simulation.
    """
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            inbox.put((child, None))
            return
        inbox.put((child, msg))


def _writable(conn: Connection) -> bool:
    """Whether one small message goes into the pipe now without blocking, or fails at once (the child is gone).

    Linux polls a Unix socket writable only while at most a quarter of its send buffer is taken (unix_writable),
    so after a yes a message of a few hundred bytes (a move, a render request) fits without blocking.
    """
    poller = select.poll()
    poller.register(conn.fileno(), select.POLLOUT)
    return bool(poller.poll(0))  # POLLOUT, or POLLHUP / POLLERR: then the send raises at once


def _end(proc: mp.Process, conn: Connection, reader: Optional[threading.Thread], polite: bool) -> None:
    """End a child by its PID: asked through the pipe when polite and the pipe takes it, else killed (a stopped or
    hung child ignores both the pipe and SIGTERM); its reader thread then ends on the pipe's end of file."""
    asked = False
    if polite:
        try:
            asked = _writable(conn)
            if asked:
                conn.send(("stop",))
        except OSError:
            asked = False
    if asked:
        proc.join(timeout=END_WAIT_S)
    if proc.is_alive():
        proc.kill()
        proc.join(timeout=END_WAIT_S)
    if reader is not None:
        reader.join(timeout=END_WAIT_S)
    conn.close()


class RenderWorker:
    """A child process rendering camera frames; submit() returns at once, results come back in order.

    submit() and collect() belong to one thread (the simulation's); move_model() may come from any thread and
    never waits for the child.
    """

    def __init__(self, config: WorldConfig, target_xy: Sequence[Tuple[float, float]],
                 specs: Sequence[CameraSpec] = (FRONTAL, DOWNWARD), start_timeout: float = 60.0,
                 max_restarts: int = 1, log_warn: Callable[[str], None] = lambda message: None,
                 write_timeout: float = 5.0) -> None:
        """:param config: the simulator's world (the child builds the same one)
        :param target_xy: m, the targets' positions now
        :param specs: the cameras it may be asked for
        :param start_timeout: s (wall) for the child to build its world
        :param max_restarts: how many times a dead or hung child is started again before RenderWorkerFailed
        :param log_warn: where restarts and dropped frames are reported
        :param write_timeout: s (wall) the pipe may take nothing while requests wait before the child counts as hung
        """
        if not write_timeout > 0.0:
            raise ValueError(f"write_timeout must be > 0 s, got {write_timeout!r}")
        self._config, self._target_xy, self._specs = config, list(target_xy), tuple(specs)
        self._start_timeout, self._write_timeout = start_timeout, float(write_timeout)
        self._restarts_left = max_restarts
        self._log_warn = log_warn
        self.restarts = 0  # children started again after a death or a hang
        self.deaths = 0  # children found dead
        self.answer_timeouts = 0  # hangs: no frame within collect()'s timeout
        self.write_timeouts = 0  # hangs: the pipe took nothing for write_timeout s (a stopped child reads nothing)
        self.dropped_frames = 0  # frames of a hung child never delivered
        self.coalesced_moves = 0  # moves replaced by a newer pose of their target before they were written
        self.renderer_used = ""  # what the child draws with (World.renderer_used), from its ready message
        self._moves: Dict[str, Pose] = {}  # newest pose per moved target, for a restart
        self._in_flight: Deque[Request] = deque()  # the simulation thread's: asked for, not yet collected
        self._outbox: Deque[Outgoing] = deque()  # not yet written to the child, oldest first
        self._stuck_since: Optional[float] = None  # monotonic s: since then the pipe took nothing of the outbox
        self._inbox: "queue.Queue[Tuple[int, Optional[tuple]]]" = queue.Queue()  # (child number, message)
        self._child = 0  # the current child's number: what an ended one left in the inbox is discarded
        self._child_gone = False  # its end of file was read, with frames still to hand over first
        self._conn: Optional[Connection] = None  # None while a child starts and after the last one ended
        self._lock = threading.Lock()  # the outbox and the pipe's writing; never held while waiting for the child
        self._install(*self._spawn())

    def _spawn(self) -> Tuple[mp.Process, Connection]:
        """Start a child and wait until its world is built (moves meanwhile are recorded for it)."""
        ctx = mp.get_context("spawn")  # a clean interpreter: no inherited PyBullet state
        conn, child = ctx.Pipe()
        proc = ctx.Process(target=_serve, args=(child, self._config, self._target_xy, self._specs),
                           name="uav_sim_bridge_render", daemon=True)
        proc.start()
        child.close()
        try:
            ready = conn.poll(self._start_timeout)
            if ready:
                self.renderer_used = str(conn.recv()[1])  # the child's World.renderer_used
        except (EOFError, OSError):
            ready = False
        if not ready:
            _end(proc, conn, None, polite=False)
            raise RuntimeError(f"render worker did not start within {self._start_timeout:g} s")
        return proc, conn

    def _install(self, proc: mp.Process, conn: Connection) -> None:
        """Make a started child the current one: read it, send it every target's newest pose, then the frames in
        flight.

        :raises OSError: it died already
        """
        self._child += 1
        self._child_gone = False
        reader = threading.Thread(target=_read, args=(conn, self._inbox, self._child), daemon=True,
                                  name="uav_sim_bridge_render_reader")
        reader.start()
        with self._lock:
            self._proc, self._conn, self._reader = proc, conn, reader
            self._outbox = deque([dict(self._moves)] if self._moves else [])
            self._outbox.extend(("render",) + request for request in self._in_flight)
            self._stuck_since = None
            self._flush()

    @property
    def pid(self) -> Optional[int]:
        """The child's process id."""
        return self._proc.pid

    @property
    def in_flight(self) -> int:
        """Frames submitted and not yet collected."""
        return len(self._in_flight)

    def counters(self) -> Dict[str, int]:
        """Every fallback so far (the attributes of the same names), e.g. to publish as ROS params."""
        return {"restarts": self.restarts, "deaths": self.deaths, "answer_timeouts": self.answer_timeouts,
                "write_timeouts": self.write_timeouts, "dropped_frames": self.dropped_frames,
                "coalesced_moves": self.coalesced_moves}

    def submit(self, spec: CameraSpec, stamp: float, position: Sequence[float],
               orientation: Sequence[float]) -> None:
        """Ask for one frame of spec from the given base_link pose (map), stamped with sim time `stamp`. Never
        waits for the child: the request is written when the pipe takes it.

        :raises RenderWorkerFailed: the child died or hung once more than it may be restarted
        """
        request: Request = (spec.name, float(stamp), tuple(position), tuple(orientation))
        self._in_flight.append(request)
        try:
            with self._lock:
                self._outbox.append(("render",) + request)
                self._flush()
        except OSError:
            self.deaths += 1
            self._recover("the render process died")
            return
        if self._write_stalled():
            self.write_timeouts += 1
            self._restart_hung(f"its pipe took nothing for {self._write_timeout:g} s")

    def move_model(self, name: str, x: float, y: float, yaw: float) -> None:
        """Mirror a target move (applies to every frame submitted after it). Never waits for the child: while the
        pipe takes nothing, a newer pose of the target replaces the one waiting (counted in ``coalesced_moves``).
        A dead or stopped child is dealt with by the next submit() or collect(), in the simulation's thread, not
        here in a service callback (which holds the simulator's lock)."""
        pose = (float(x), float(y), float(yaw))
        with self._lock:
            self._moves[name] = pose
            if self._conn is None:
                return  # a child is starting (it gets every target's newest pose), or the last one ended
            tail = self._outbox[-1] if self._outbox else None
            if isinstance(tail, dict):
                self.coalesced_moves += name in tail
                tail[name] = pose
            else:
                self._outbox.append({name: pose})
            try:
                self._flush()
            except OSError:
                pass  # the child is gone: its successor gets every target's newest pose

    def _flush(self) -> None:
        """Write the outbox, oldest first, as far as the pipe takes it without blocking (the lock held).

        :raises OSError: the child is gone
        """
        conn = self._conn
        while conn is not None and self._outbox:
            if not _writable(conn):
                if self._stuck_since is None:
                    self._stuck_since = time.monotonic()
                return
            head = self._outbox[0]
            if isinstance(head, dict):  # moves of different targets commute: one at a time, any order
                name = next(iter(head))
                conn.send(("move", name) + head[name])
                del head[name]
                if not head:
                    self._outbox.popleft()
            else:
                conn.send(head)
                self._outbox.popleft()
            self._stuck_since = None

    def _write_stalled(self) -> bool:
        """The pipe has taken nothing for write_timeout s though requests wait: the child reads nothing (stopped or
        hung; a live one is never kept waiting by us, since a thread reads what it sends)."""
        since = self._stuck_since
        return since is not None and time.monotonic() - since > self._write_timeout

    def collect(self, block: bool = False, timeout: Optional[float] = None) -> List[Result]:
        """Frames that are ready (all of them, oldest first); with block, wait for at least the oldest one.

        :param block: wait for the oldest frame in flight
        :param timeout: s (wall); with block, no frame within it means the child hangs: it is restarted and the
            frames it was asked for are dropped (counted in ``dropped_frames``). Whether blocking or not, a pipe
            that took nothing for ``write_timeout`` s means the same.
        :raises RenderWorkerFailed: the child died or hung once more than it may be restarted
        """
        out: List[Result] = []
        while self._in_flight:
            wait = timeout if (block and not out) else 0.0
            kind, msg = self._await_frame(wait)
            if kind == "frame":
                _, name, stamp, bgr, depth, seg = msg
                self._in_flight.popleft()
                out.append((name, stamp, CameraFrame(bgr=bgr, depth_m=depth, segmentation=seg)))
                continue
            if out:
                break  # hand these over first; the next call deals with the child
            if kind == "died":
                self.deaths += 1
                self._recover("the render process died")
                continue  # the frames in flight were asked for again
            if kind == "stalled":
                self.write_timeouts += 1
                self._restart_hung(f"its pipe took nothing for {self._write_timeout:g} s")
            elif wait is not None and wait > 0.0:
                self.answer_timeouts += 1
                self._restart_hung(f"no frame for {wait:g} s")
            break
        return out

    def _await_frame(self, wait: Optional[float]) -> Tuple[str, Optional[tuple]]:
        """The current child's next message within ``wait`` s (None: no limit), writing the outbox meanwhile.

        :returns: ("frame", message), or (why, None) with why "died", "stalled" (see _write_stalled) or "timeout"
        """
        deadline = None if wait is None else time.monotonic() + wait
        while not self._child_gone:
            try:
                with self._lock:
                    self._flush()
            except OSError:
                return "died", None
            left = WAIT_SLICE_S if deadline is None else min(WAIT_SLICE_S, max(0.0, deadline - time.monotonic()))
            try:
                child, msg = self._inbox.get(timeout=left)
            except queue.Empty:
                if self._write_stalled():
                    return "stalled", None
                if deadline is not None and time.monotonic() >= deadline:
                    return "timeout", None
                continue
            if child != self._child:
                continue  # from a child ended before: its frames were dropped or asked for again
            if msg is not None:
                return "frame", msg
            self._child_gone = True
        return "died", None

    def _restart_hung(self, why: str) -> None:
        """The child hangs: drop the frames it was asked for (overdue, counted), restart it; the frames still in
        the outbox are asked of the new child."""
        with self._lock:
            unsent = sum(1 for item in self._outbox if isinstance(item, tuple))
        dropped = len(self._in_flight) - unsent
        for _ in range(dropped):
            self._in_flight.popleft()
        self.dropped_frames += dropped
        self._recover(f"{why}, the render process hangs ({dropped} frames dropped, {self.dropped_frames} so far)")

    def _recover(self, why: str) -> None:
        """Start the child again and ask for the frames in flight again, or raise RenderWorkerFailed."""
        with self._lock:
            proc, conn, reader = self._proc, self._conn, self._reader
            self._conn = None  # until the next child runs, moves are only recorded
            self._outbox.clear()
            self._stuck_since = None
        if conn is not None:
            _end(proc, conn, reader, polite=False)
        if self._restarts_left <= 0:
            unrendered = list(self._in_flight)
            self._in_flight.clear()
            raise RenderWorkerFailed(f"{why}; not restarted again ({self.restarts} restarts)", unrendered)
        self._restarts_left -= 1
        self.restarts += 1
        self._log_warn(f"render worker: {why}; starting it again ({self._restarts_left} more restarts allowed)")
        try:
            self._install(*self._spawn())
        except (RuntimeError, OSError) as exc:
            self._recover(f"{why}; the restarted render process failed too ({exc})")

    def close(self) -> None:
        """Stop the child process (by its PID, via the pipe first when it takes the request)."""
        with self._lock:
            proc, conn, reader = self._proc, self._conn, self._reader
            self._conn = None
        if conn is not None:
            _end(proc, conn, reader, polite=True)
