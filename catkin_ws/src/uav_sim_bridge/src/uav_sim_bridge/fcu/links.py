"""The FCU's links and the clock their loss timeouts run on (docs/px4_compatibility.md, "Speed").

PX4 times COM_OF_LOSS_T, COM_RC_LOSS_T and COM_DL_LOSS_T on its own clock, which in SITL is simulated time; its
SITL startup script multiplies them by PX4_SIM_SPEED_FACTOR (:func:`uav_sim_bridge.fcu.params.sim_speed_params`)
so that a client paced on the wall clock keeps its vehicle at a fixed speed-up. With no fixed factor (``rtf`` 0,
as fast as the CPU allows) the simulator times these losses on the wall clock instead: the :class:`LinkClock`
then reads ``time.monotonic``. Under lockstep, and at a fixed factor, it reads simulated time.
"""
from __future__ import annotations

import math
from typing import Callable, Optional

GCS_HEARTBEAT_TIMEOUT = 2.5  # s: a GCS counts as connected this long after its last HEARTBEAT (PX4 telemetry_status)


class LinkClock:
    """The clock of the loss timeouts: simulated time (the default), or another clock (s) such as the wall clock.

    :param clock: None for simulated time, else a callable returning seconds (e.g. time.monotonic)
    """

    def __init__(self, clock: Optional[Callable[[], float]] = None) -> None:
        self.clock = clock

    @property
    def wall(self) -> bool:
        """Whether the loss timeouts run on another clock than simulated time."""
        return self.clock is not None

    def now(self, sim_time: float) -> float:
        """The loss clock's reading at simulated time ``sim_time``."""
        return sim_time if self.clock is None else self.clock()


class LinkTimer:
    """When a link was last heard, on the loss clock."""

    def __init__(self) -> None:
        self.last: Optional[float] = None

    def heard(self, now: float) -> None:
        self.last = now

    def forget(self) -> None:
        self.last = None

    def age(self, now: float) -> float:
        """s since the link was last heard (inf if never)."""
        return math.inf if self.last is None else now - self.last

    def lost(self, now: float, timeout: float) -> bool:
        """PX4's check: the link is there while ``now < last + timeout``."""
        return self.last is None or not now < self.last + timeout
