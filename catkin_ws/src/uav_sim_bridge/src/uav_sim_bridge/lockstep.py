"""The lockstep gate of the simulator node: hold physics at a camera frame until the controller answers it.

A controller answers a frame with a setpoint stamped at or after the frame's sim time and received after the
frame went out. While physics waits, only the newest setpoint is kept (newest stamp, then last to arrive): it is
the one applied at the gate, at the gate's sim time, so a run is deterministic however loaded the machine is.

Faults must not stall the simulation: after one wait runs out, frames run free (no wall-clock wait) until a
fresh setpoint arrives (received after the timeout and stamped at or after the frame that timed out), so a hung
controller costs one timeout and PX4's offboard-loss failsafe (COM_OF_LOSS_T of sim time) follows at the
simulation's own pace; a stream whose stamps lag behind the frames costs one timeout, not one per frame. A
setpoint stamped further ahead of sim time than ``max_lead_s`` (a node stamping with wall time while the simulator
publishes /clock) would answer every frame at once: it is refused. The class holds no lock of its own: the node
calls it with the condition's lock held.

Pipelined (the node's ~lockstep_pipeline): the answer to a gated frame is applied at the next gated frame, before that
frame goes out, so the simulator steps and renders the next frame while the controller works on this one: one frame of
setpoint latency, as a camera pipeline with processing time has on a real vehicle, and the two processes' work overlaps
on two cores (docs/evaluation.md, "Where a mission's time goes"). It stays deterministic because nothing the controller
reads changes while it works: the node publishes nothing between gated frames, and service requests wait for the gate
(:class:`GateCalls`) and run there, in the order they came, at the gate's sim time. Frames due at the same instant
(frontal and downward, once a second) are answered in turn: the second goes out once the first is answered, at that
instant, with no latency for the first.
"""
from __future__ import annotations

import enum
import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Deque, Optional, Tuple


STAMP_TOLERANCE_S = 1e-6  # s: a stamp copied from the frame's header (rospy.Time, ns) answers it despite rounding


class Outcome(enum.Enum):
    """What one frame's gate did."""

    IDLE = "idle"  # no setpoint stream: nothing to wait for
    FREE = "free"  # frames run free since a wait ran out, until a fresh setpoint arrives
    ANSWERED = "answered"  # the controller answered the frame
    TIMED_OUT = "timed_out"  # the wait ran out; frames run free from now on
    SHUTDOWN = "shutdown"  # the node is shutting down

    @property
    def waited(self) -> bool:
        """The gate held physics for wall-clock time (the node restarts its real-time pacing after it)."""
        return self in (Outcome.ANSWERED, Outcome.TIMED_OUT, Outcome.SHUTDOWN)


@dataclass(frozen=True)
class Pending:
    """A setpoint waiting for the next gate: its effective stamp (s sim), its arrival number and itself."""

    stamp: float
    arrival: int
    setpoint: Any


class LockstepGate:
    """The gate's state: the newest pending setpoint, whether the current frame is answered, the stall."""

    def __init__(self, max_lead_s: float) -> None:
        """:param max_lead_s: s, the most a setpoint's stamp may lie ahead of sim time (one frame period)."""
        if not max_lead_s > 0.0:
            raise ValueError(f"max_lead_s must be > 0, got {max_lead_s}")
        self.max_lead_s = max_lead_s
        self.arrivals = 0  # setpoints accepted so far
        self.timeouts = 0  # waits that ran out
        self.free_frames = 0  # frames that went on without a wait after a timeout
        self.rejected_ahead = 0  # setpoints refused for a stamp ahead of sim time
        self.held_frames = 0  # frames the gate held physics for an answer
        self.held_wall_s = 0.0  # s wall, their waits together: the controller's share of a lockstep run
        self._newest: Optional[Pending] = None
        self._answer_stamp = -math.inf  # newest stamp received since the current frame went out
        self._stalled_at: Optional[float] = None  # s sim: the frame whose wait ran out, until a fresh setpoint

    @property
    def pending(self) -> bool:
        """A setpoint waits for the next gate."""
        return self._newest is not None

    @property
    def stalled(self) -> bool:
        """A wait ran out and no fresh setpoint arrived since: frames run free."""
        return self._stalled_at is not None

    def offer(self, setpoint: Any, stamp: float, now: float) -> Optional[str]:
        """Queue a checked setpoint for the next gate; None, or why it was refused.

        :param setpoint: the setpoint, applied as is at the gate
        :param stamp: s sim, its header stamp; 0 (unset, rospy.Time(0)) counts as sent now, as mavros stamps it
        :param now: s, the simulation time at its arrival
        """
        effective = stamp if stamp > 0.0 else now
        if effective - now > self.max_lead_s:
            self.rejected_ahead += 1
            return (f"stamped {effective:.3f} s, {effective - now:.3f} s ahead of sim time {now:.3f} s (more than "
                    f"one frame, {self.max_lead_s:g} s): stamp setpoints with /clock time (use_sim_time)")
        self.arrivals += 1
        item = Pending(effective, self.arrivals, setpoint)
        # newest stamp wins; of equal stamps the last to arrive (arrival numbers only grow)
        if self._newest is None or item.stamp >= self._newest.stamp:
            self._newest = item
        self._answer_stamp = max(self._answer_stamp, effective)
        if self._stalled_at is not None and effective >= self._stalled_at - STAMP_TOLERANCE_S:
            self._stalled_at = None
        return None

    def frame_published(self) -> None:
        """A gated frame goes out: only setpoints received from now on can answer it."""
        self._answer_stamp = -math.inf

    def answered(self, frame_time: float) -> bool:
        """A setpoint received since the frame went out is stamped at or after ``frame_time`` (s sim)."""
        return self._answer_stamp >= frame_time - STAMP_TOLERANCE_S

    def take(self) -> Optional[Any]:
        """The setpoint to apply at this gate (the newest pending one, or None); forgets every pending one."""
        newest, self._newest = self._newest, None
        self._answer_stamp = -math.inf  # what was taken answers nothing more
        return None if newest is None else newest.setpoint

    def hold(self, cond: threading.Condition, frame_time: float, stream_active: bool, timeout_s: float,
             is_shutdown: Callable[[], bool] = lambda: False,
             clock: Callable[[], float] = time.monotonic, on_wake: Callable[[], int] = lambda: 0,
             still_active: Callable[[], bool] = lambda: True) -> Tuple[Outcome, Optional[Any]]:
        """Wait (with ``cond``'s lock held, releasing it while waiting) until the frame is answered; returns what
        happened and the setpoint to apply now.

        :param cond: notified by whoever calls :meth:`offer`
        :param frame_time: s sim, the frame's stamp
        :param stream_active: a controller streams setpoints (else the gate does not wait)
        :param timeout_s: s of wall clock to wait at most
        :param is_shutdown: stops the wait early
        :param clock: wall clock (s)
        :param on_wake: called with the lock held before each look at the answer (runs the :class:`GateCalls`
            that came while physics waits); returns how many requests it ran
        :param still_active: asked after ``on_wake`` ran a request (a world reset forgets the stream): when the
            stream ended, the gate stops waiting as if it had found no stream, so a request that reached the gate
            while it held does what it does when it came before
        """
        if not stream_active:
            return Outcome.IDLE, self.take()
        if self._stalled_at is not None:
            self.free_frames += 1
            return Outcome.FREE, self.take()
        start = clock()
        outcome = self._wait(cond, frame_time, start + timeout_s, is_shutdown, clock, on_wake, still_active)
        self.held_frames += 1
        self.held_wall_s += clock() - start
        return outcome, self.take()

    def _wait(self, cond: threading.Condition, frame_time: float, deadline: float, is_shutdown: Callable[[], bool],
              clock: Callable[[], float], on_wake: Callable[[], int], still_active: Callable[[], bool]) -> Outcome:
        while True:
            if on_wake() and not still_active():
                return Outcome.IDLE
            if self.answered(frame_time):
                break
            if is_shutdown():
                return Outcome.SHUTDOWN
            remaining = deadline - clock()
            if remaining <= 0.0:
                self.timeouts += 1
                self._stalled_at = frame_time
                return Outcome.TIMED_OUT
            cond.wait(remaining)
        return Outcome.ANSWERED


@dataclass(eq=False)  # compared by identity: a withdrawn call is found by who it is, not by what it holds
class _Call:
    """One call waiting for the gate, and what became of it."""

    fn: Callable[[], Any]
    done: threading.Event = field(default_factory=threading.Event)
    result: Any = None
    error: Optional[BaseException] = None


class GateCalls:
    """Calls (service requests) that run on the simulation thread at the gate, in the order they came.

    Under pipelined lockstep the simulation steps while the controller works, so a request run at once would take
    effect at whatever sim time the loop had reached; queued here it runs at the next gate, at that gate's sim time,
    whatever the machine's load. The class holds no lock of its own: :meth:`run` is called with the condition's
    lock held, :meth:`call` takes it.
    """

    def __init__(self) -> None:
        self._queue: Deque[_Call] = deque()
        self._closed: Optional[str] = None
        self.ran = 0  # calls run so far
        self.timeouts = 0  # calls that waited longer than their bound and were withdrawn, never run

    def call(self, cond: threading.Condition, fn: Callable[[], Any], timeout_s: float) -> Any:
        """Queue ``fn``, wake the gate and wait until the simulation thread ran it; its result, or its exception.

        :param cond: the gate's condition (its lock guards the queue)
        :param fn: the request's handler
        :param timeout_s: s of wall clock to wait at most; a call not run by then is withdrawn (it never runs) and
            TimeoutError is raised
        """
        item = _Call(fn)
        with cond:
            if self._closed is not None:
                raise RuntimeError(self._closed)
            self._queue.append(item)
            cond.notify_all()
        if not item.done.wait(timeout_s):
            with cond:
                if item in self._queue:  # not started: withdraw it, so it cannot take effect after the error
                    self._queue.remove(item)
                    self.timeouts += 1
                    raise TimeoutError(f"the simulation did not reach a gate within {timeout_s:g} s wall")
            item.done.wait()  # it is running now: its effect happens, so report it
        if item.error is not None:
            raise item.error
        return item.result

    def run(self) -> int:
        """Run every queued call, oldest first (with the condition's lock held); how many ran."""
        count = 0
        while self._queue:
            item = self._queue.popleft()
            try:
                item.result = item.fn()
            except Exception as exc:  # the caller gets it, as rospy would have given it a handler's exception
                item.error = exc
            finally:
                item.done.set()
            count += 1
        self.ran += count
        return count

    def close(self, reason: str) -> None:
        """Refuse every queued and later call with ``reason`` (node shutdown; with the lock held)."""
        self._closed = reason
        while self._queue:
            item = self._queue.popleft()
            item.error = RuntimeError(reason)
            item.done.set()
