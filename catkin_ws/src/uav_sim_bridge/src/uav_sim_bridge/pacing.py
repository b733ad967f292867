"""How the simulator's loop shares its lock, and which clock PX4's loss timeouts run on at each speed (no ROS).

PX4 SITL is stepped by its simulator, so every PX4 timeout runs in simulated time; its startup script multiplies
the four link-loss timeouts by PX4_SIM_SPEED_FACTOR so that clients paced on the wall clock keep their links at
that speed-up (ROMFS/px4fmu_common/init.d-posix/rcS). The bridge does the same at a fixed real-time factor. As
fast as it goes (``rtf`` 0) there is no fixed factor: the achieved one swings with the load (13x idle, 3x beside
other work on this machine's two cores), so a scaled timeout would still be missed by a client paced on the wall
clock. There the loss timeouts run on the wall clock instead, which is what the scaling approximates at any fixed
factor: a client sees the timeouts it would see on PX4 at real time. Under lockstep the controller is paced on
simulated time by construction, so the timeouts stay in simulated time and missions stay deterministic.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Optional

from uav_sim_bridge.fcu.params import sim_speed_params

LOSS_TIMEOUT_PARAMS = ("COM_OF_LOSS_T", "COM_RC_LOSS_T", "COM_DL_LOSS_T", "COM_OBC_LOSS_T")  # what rcS scales
UNLIMITED_RTF = 1000.0  # an rtf at or above this (or 0) means as fast as the CPU allows
YIELD_MAX_S = 0.002  # s of wall the loop waits at most for the threads queued on its lock, per step


@dataclass(frozen=True)
class LossTiming:
    """What the FCU's loss timeouts run on.

    :param wall: True to time them on the wall clock (rtf 0 without lockstep)
    :param speed_factor: the PX4_SIM_SPEED_FACTOR to scale the timeouts by (None: leave them as they are)
    """

    wall: bool
    speed_factor: Optional[float]

    def describe(self) -> str:
        if self.wall:
            return "loss timeouts on the wall clock (rtf 0: no fixed speed factor)"
        if self.speed_factor is not None:
            return f"loss timeouts scaled by PX4_SIM_SPEED_FACTOR {self.speed_factor:g} (simulated time)"
        return "loss timeouts in simulated time"


def positive_finite(name: str, value: object) -> float:
    """``value`` as a finite number > 0 (seconds, Hz); ValueError naming the parameter otherwise (NaN, inf,
    0 and negative values would make a wait endless or a period divide by zero)."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return number


def check_rtf(value: object) -> float:
    """``~rtf`` as a number >= 0 (0 or >= UNLIMITED_RTF: as fast as it goes); ValueError for NaN or < 0."""
    try:
        rtf = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"~rtf must be a number, got {value!r}") from None
    if math.isnan(rtf) or rtf < 0.0:
        raise ValueError(f"~rtf must be >= 0 (0 = as fast as possible), got {value!r}")
    return rtf


def unlimited(rtf: float) -> bool:
    return rtf == 0.0 or rtf >= UNLIMITED_RTF


def loss_timing(rtf: float, lockstep: bool, env_speed_factor: Optional[str] = None) -> LossTiming:
    """The loss timing of a run: lockstep -> simulated time; rtf 0 -> wall clock; a fixed rtf other than 1 -> PX4's
    scaling by it; rtf 1 -> none, as PX4's launch files leave PX4_SIM_SPEED_FACTOR unset, unless the environment
    sets it (``env_speed_factor``, PX4_SIM_SPEED_FACTOR: PX4 then scales by it even at 1)."""
    if lockstep:
        return LossTiming(False, None)
    if unlimited(rtf):
        return LossTiming(True, None)
    if rtf != 1.0:
        return LossTiming(False, rtf)
    return LossTiming(False, 1.0 if env_speed_factor else None)


def apply_loss_timing(fc: Any, timing: LossTiming) -> str:
    """Put ``timing`` on the flight controller ``fc`` (fcu.FlightController): the wall clock for its link checks at
    rtf 0, or the loss timeouts scaled as PX4's rcS scales them by PX4_SIM_SPEED_FACTOR (over ~fcu_params too, as
    rcS's `param set` runs after PX4_PARAM_* overrides in v1.16); the line that says what they run on.

    :raises ValueError: a scaled timeout the parameter catalogue refuses.
    """
    if timing.wall:
        fc.set_link_clock(time.monotonic)
    if timing.speed_factor is not None:
        for name, value in sim_speed_params(timing.speed_factor).items():
            ok, reason = fc.params.set(name, value, check_range=False)
            if not ok:
                raise ValueError(reason)
    return f"{timing.describe()}: " + ", ".join(f"{n}={fc.get_param(n):g}" for n in LOSS_TIMEOUT_PARAMS)


class YieldingLock:
    """A re-entrant lock that counts the threads waiting for it, so that a loop which takes it back at once
    (the stepping loop, as fast as it goes) can let them in first (:meth:`yield_to_waiters`).

    CPython's locks are not fair: a thread that releases and re-acquires within microseconds wins against one the
    kernel has to wake. Usable as a ``threading.Condition`` lock.
    """

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._count = threading.Lock()
        self._waiting = 0

    def acquire(self, blocking: bool = True, timeout: float = -1) -> bool:
        if self._lock.acquire(False):
            return True
        if not blocking:
            return False
        with self._count:
            self._waiting += 1
        try:
            return self._lock.acquire(True, timeout)
        finally:
            with self._count:
                self._waiting -= 1

    def release(self) -> None:
        self._lock.release()

    __enter__ = acquire

    def __exit__(self, *exc) -> None:
        self._lock.release()

    @property
    def waiting(self) -> int:
        """Threads blocked in acquire() right now."""
        return self._waiting

    def yield_to_waiters(self, max_wait: float = YIELD_MAX_S) -> bool:
        """Called without holding the lock: sleep (bounded) until the threads queued on it have taken it.
        Returns whether anyone was waiting."""
        if not self._waiting:
            return False
        deadline = time.monotonic() + max_wait
        while self._waiting and time.monotonic() < deadline:
            time.sleep(0.0001)
        return True

    # threading.Condition's hooks (a wait releases the lock however deep it is held)
    def _is_owned(self) -> bool:
        return self._lock._is_owned()  # type: ignore[attr-defined]

    def _release_save(self):
        return self._lock._release_save()  # type: ignore[attr-defined]

    def _acquire_restore(self, state) -> None:
        self._lock._acquire_restore(state)  # type: ignore[attr-defined]


class LoopFaults:
    """What the stepping loop does with an exception: a fault in publishing (a publisher, a camera frame, a MAVLink
    stream) is counted and survived, since the next step may well go through; ``limit`` steps in a row with one
    mean the loop cannot go on, and :meth:`failed` then gives the reason for a fatal end instead of a loop that
    spins on a broken node.

    :param limit: steps in a row with a fault that end the loop
    """

    def __init__(self, limit: int = 100) -> None:
        self.limit = int(limit)
        self.total = 0
        self.in_a_row = 0
        self.last = ""
        self._this_step = False

    def failed(self, where: str, exc: BaseException) -> Optional[str]:
        """Count a fault at ``where``; the fatal reason once ``limit`` came in a row, else None."""
        self.total += 1
        if not self._this_step:  # several faults in one step count as one step that failed
            self.in_a_row += 1
        self._this_step = True
        self.last = f"{where}: {type(exc).__name__}: {exc}"
        if self.in_a_row >= self.limit:
            return f"{self.in_a_row} steps in a row with a fault, the last {self.last}"
        return None

    def end_step(self) -> None:
        """The step's work is done: a step without a fault ends the run of faults."""
        if not self._this_step:
            self.in_a_row = 0
        self._this_step = False
