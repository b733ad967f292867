"""Camera rendering in a child process, so the simulator keeps stepping physics on the other core.

PyBullet holds the GIL while it renders, so a thread would not help. The child builds its own copy of the world
from the same WorldConfig (same seed: identical terrain, trees and textures) and mirrors every target move it is
told about; the Iris itself never appears in either camera's view, so the child does not need it.

Requests and moves travel through one pipe, in order, so a frame is always rendered with the targets where the
simulator had them when it asked.

The child is supervised, so a crash or a hang costs frames, never the simulation: when it dies, it is started
again (its world rebuilt with the targets where they are now) and the frames in flight are asked for again; when
no frame comes back within collect()'s timeout it counts as hung, is killed (by its PID) and started again, and
the overdue frames are dropped (counted). Past ``max_restarts``, :class:`RenderWorkerFailed` hands the frames not
rendered back to the caller, which renders in its own process from then on.
"""
from __future__ import annotations

import multiprocessing as mp
import signal
import threading
from collections import deque
from typing import Callable, Deque, Dict, List, Optional, Sequence, Tuple

from uav_sim_bridge.cameras import DOWNWARD, FRONTAL, CameraFrame, CameraSpec
from uav_sim_bridge.world import World, WorldConfig


Result = Tuple[str, float, CameraFrame]
Request = Tuple[str, float, Tuple[float, ...], Tuple[float, ...]]  # camera name, stamp (s), position, orientation


def _serve(conn, config: WorldConfig, target_xy: List[Tuple[float, float]],
           specs: Sequence[CameraSpec]) -> None:
    import pybullet as p

    # Ctrl-C (roslaunch's SIGINT to the group) is the parent's to handle: it stops this child through the pipe.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    client = p.connect(p.DIRECT)
    world = World(client, config, target_xy=target_xy)
    by_name = {s.name: s for s in specs}
    conn.send(("ready",))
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


class RenderWorker:
    """A child process rendering camera frames; submit() returns at once, results come back in order."""

    def __init__(self, config: WorldConfig, target_xy: Sequence[Tuple[float, float]],
                 specs: Sequence[CameraSpec] = (FRONTAL, DOWNWARD), start_timeout: float = 60.0,
                 max_restarts: int = 1, log_warn: Callable[[str], None] = lambda message: None) -> None:
        """:param config: the simulator's world (the child builds the same one)
        :param target_xy: m, the targets' positions now
        :param specs: the cameras it may be asked for
        :param start_timeout: s (wall) for the child to build its world
        :param max_restarts: how many times a dead or hung child is started again before RenderWorkerFailed
        :param log_warn: where restarts and dropped frames are reported
        """
        self._config, self._target_xy, self._specs = config, list(target_xy), tuple(specs)
        self._start_timeout = start_timeout
        self._restarts_left = max_restarts
        self._log_warn = log_warn
        self.restarts = 0  # children started again after a death or a hang
        self.dropped_frames = 0  # frames of a hung child never delivered
        self._moves: Dict[str, Tuple[float, float, float]] = {}  # newest pose per moved target, for a restart
        self._in_flight: Deque[Request] = deque()
        self._lock = threading.RLock()  # moves come from service threads, frames from the simulation thread
        self._start()

    def _start(self) -> None:
        """Start a child, wait until its world is built, replay the target moves it missed."""
        ctx = mp.get_context("spawn")  # a clean interpreter: no inherited PyBullet state
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, self._config, self._target_xy, self._specs),
                                 name="uav_sim_bridge_render", daemon=True)
        self._proc.start()
        child.close()
        try:
            ready = self._conn.poll(self._start_timeout)
            if ready:
                self._conn.recv()
        except (EOFError, OSError):
            ready = False
        if not ready:
            self._stop_child(polite=False)
            raise RuntimeError(f"render worker did not start within {self._start_timeout:g} s")
        for name, (x, y, yaw) in self._moves.items():
            self._conn.send(("move", name, x, y, yaw))

    @property
    def pid(self) -> Optional[int]:
        """The child's process id."""
        return self._proc.pid

    @property
    def in_flight(self) -> int:
        """Frames submitted and not yet collected."""
        return len(self._in_flight)

    def submit(self, spec: CameraSpec, stamp: float, position: Sequence[float],
               orientation: Sequence[float]) -> None:
        """Ask for one frame of spec from the given base_link pose (map), stamped with sim time `stamp`.

        :raises RenderWorkerFailed: the child died once more than it may be restarted
        """
        request: Request = (spec.name, float(stamp), tuple(position), tuple(orientation))
        with self._lock:
            self._in_flight.append(request)
            try:
                self._conn.send(("render",) + request)
            except OSError:
                self._recover("the render process died")

    def move_model(self, name: str, x: float, y: float, yaw: float) -> None:
        """Mirror a target move (applies to every frame submitted after it). A dead child is noticed by the next
        submit() or collect(), in the simulation's thread, not here in a service callback."""
        with self._lock:
            self._moves[name] = (float(x), float(y), float(yaw))
            try:
                self._conn.send(("move", name, float(x), float(y), float(yaw)))
            except OSError:
                pass  # the restart replays every move

    def collect(self, block: bool = False, timeout: Optional[float] = None) -> List[Result]:
        """Frames that are ready (all of them, oldest first); with block, wait for at least the oldest one.

        :param block: wait for the oldest frame in flight
        :param timeout: s (wall); with block, no frame within it means the child hangs: it is restarted and the
            frames in flight are dropped (counted in ``dropped_frames``)
        :raises RenderWorkerFailed: the child died or hung once more than it may be restarted
        """
        out: List[Result] = []
        while self._in_flight:
            wait = timeout if (block and not out) else 0.0
            try:
                if not self._conn.poll(wait):
                    if wait is not None and wait > 0.0:
                        self._restart_hung(wait)
                    break
                _, name, stamp, bgr, depth, seg = self._conn.recv()
            except (EOFError, OSError):
                if out:
                    break  # hand these over first; the next call finds the child dead
                with self._lock:
                    self._recover("the render process died")
                continue  # the frames in flight were asked for again
            self._in_flight.popleft()
            out.append((name, stamp, CameraFrame(bgr=bgr, depth_m=depth, segmentation=seg)))
        return out

    def _restart_hung(self, waited: float) -> None:
        """No frame for ``waited`` s: drop the overdue frames and restart the child."""
        with self._lock:
            dropped = len(self._in_flight)
            self.dropped_frames += dropped
            self._in_flight.clear()
            self._recover(f"no frame for {waited:g} s, the render process hangs ({dropped} frames dropped, "
                          f"{self.dropped_frames} so far)")

    def _recover(self, why: str) -> None:
        """Start the child again and ask for the frames in flight again, or raise RenderWorkerFailed."""
        self._stop_child(polite=False)
        if self._restarts_left <= 0:
            unrendered = list(self._in_flight)
            self._in_flight.clear()
            raise RenderWorkerFailed(f"{why}; not restarted again ({self.restarts} restarts)", unrendered)
        self._restarts_left -= 1
        self.restarts += 1
        self._log_warn(f"render worker: {why}; starting it again ({self._restarts_left} more restarts allowed)")
        try:
            self._start()
            for request in self._in_flight:
                self._conn.send(("render",) + request)
        except (RuntimeError, OSError) as exc:
            self._recover(f"{why}; the restarted render process failed too ({exc})")

    def _stop_child(self, polite: bool) -> None:
        """End the child by its PID: asked through the pipe when polite, else killed (a stopped or hung child
        ignores both the pipe and SIGTERM)."""
        if polite:
            try:
                self._conn.send(("stop",))
            except OSError:
                pass
            self._proc.join(timeout=5.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout=5.0)
        self._conn.close()

    def close(self) -> None:
        """Stop the child process (by its PID, via the pipe first)."""
        with self._lock:
            self._stop_child(polite=True)
