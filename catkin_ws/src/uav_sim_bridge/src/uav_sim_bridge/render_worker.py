"""Camera rendering in a child process, so the simulator keeps stepping physics on the other core.

PyBullet holds the GIL while it renders, so a thread would not help. The child builds its own copy of the world
from the same WorldConfig (same seed: identical terrain, trees and textures) and mirrors every target move it is
told about; the Iris itself never appears in either camera's view, so the child does not need it.

Requests and moves travel through one pipe, in order, so a frame is always rendered with the targets where the
simulator had them when it asked.
"""
from __future__ import annotations

import multiprocessing as mp
from collections import deque
from typing import Deque, List, Optional, Sequence, Tuple

from uav_sim_bridge.cameras import DOWNWARD, FRONTAL, CameraFrame, CameraSpec, render
from uav_sim_bridge.world import World, WorldConfig

Result = Tuple[str, float, CameraFrame]


def _serve(conn, config: WorldConfig, target_xy: List[Tuple[float, float]],
           specs: Sequence[CameraSpec]) -> None:
    import pybullet as p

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
            f = render(client, by_name[name], position, orientation, light_direction=world.light_direction)
            conn.send(("frame", name, stamp, f.bgr, f.depth_m, f.segmentation))
        elif kind == "move":
            _, name, x, y, yaw = msg
            world.move_model(name, x, y, yaw)
        elif kind == "stop":
            break
    p.disconnect(client)


class RenderWorker:
    """A child process rendering camera frames; submit() returns at once, results come back in order."""

    def __init__(self, config: WorldConfig, target_xy: Sequence[Tuple[float, float]],
                 specs: Sequence[CameraSpec] = (FRONTAL, DOWNWARD), start_timeout: float = 60.0) -> None:
        ctx = mp.get_context("spawn")  # a clean interpreter: no inherited PyBullet state
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, config, list(target_xy), tuple(specs)),
                                 name="uav_sim_bridge_render", daemon=True)
        self._proc.start()
        child.close()
        if not self._conn.poll(start_timeout):
            self.close()
            raise RuntimeError("render worker did not start")
        self._conn.recv()
        self._in_flight: Deque[Tuple[str, float]] = deque()

    @property
    def in_flight(self) -> int:
        """Frames submitted and not yet collected."""
        return len(self._in_flight)

    def submit(self, spec: CameraSpec, stamp: float, position: Sequence[float],
               orientation: Sequence[float]) -> None:
        """Ask for one frame of spec from the given base_link pose (map), stamped with sim time `stamp`."""
        self._conn.send(("render", spec.name, stamp, tuple(position), tuple(orientation)))
        self._in_flight.append((spec.name, stamp))

    def move_model(self, name: str, x: float, y: float, yaw: float) -> None:
        """Mirror a target move (applies to every frame submitted after it)."""
        self._conn.send(("move", name, float(x), float(y), float(yaw)))

    def collect(self, block: bool = False, timeout: Optional[float] = None) -> List[Result]:
        """Frames that are ready (all of them, oldest first); with block, wait for at least the oldest one."""
        out: List[Result] = []
        while self._in_flight:
            if not self._conn.poll(timeout if (block and not out) else 0.0):
                break
            _, name, stamp, bgr, depth, seg = self._conn.recv()
            self._in_flight.popleft()
            out.append((name, stamp, CameraFrame(bgr=bgr, depth_m=depth, segmentation=seg)))
        return out

    def close(self) -> None:
        """Stop the child process (by its PID, via the pipe first)."""
        try:
            self._conn.send(("stop",))
        except (BrokenPipeError, OSError):
            pass
        self._proc.join(timeout=5.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout=5.0)
        self._conn.close()
