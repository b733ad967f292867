"""The lockstep gate without a master: the same setpoint applied as the list-based gate it replaces, one timeout
then frames run free, refused stamps ahead of sim time, one pending setpoint however many arrive."""
from __future__ import annotations

import random
import threading
import time
from typing import List, Optional, Tuple

import pytest

from uav_sim_bridge.lockstep import LockstepGate, Outcome


FRAME = 0.1  # s: the frontal camera's period (10 Hz)


class ListGate:
    """The gate as it was: every pending (stamp, arrival, setpoint) kept until the gate takes the newest."""

    def __init__(self) -> None:
        self.pending: List[Tuple[float, int, object]] = []
        self.arrivals = 0

    def offer(self, sp: object, stamp: float, now: float) -> None:
        self.arrivals += 1
        self.pending.append((stamp if stamp > 0.0 else now, self.arrivals, sp))

    def answered(self, frame_time: float, arrivals_before: int) -> bool:
        return any(s >= frame_time - 1e-6 and n > arrivals_before for s, n, _ in self.pending)

    def take(self) -> Optional[object]:
        if not self.pending:
            return None
        newest = max(self.pending, key=lambda item: (item[0], item[1]))
        self.pending.clear()
        return newest[2]


def _random_stamp(rng: random.Random, now: float) -> float:
    """Unstamped, an old frame, the current frame, or a little ahead (within one frame)."""
    return rng.choice([0.0, max(0.0, now - FRAME * rng.randint(1, 3)), now, now + rng.uniform(0.0, FRAME)])


@pytest.mark.parametrize("seed", range(20))
def test_same_answer_and_same_setpoint_as_the_list_gate(seed: int) -> None:
    rng = random.Random(seed)
    new, old = LockstepGate(max_lead_s=FRAME), ListGate()
    now, before, frame_time = 0.0, 0, 0.0
    for step in range(2000):
        event = rng.random()
        if event < 0.6:  # a setpoint arrives (several per frame, any order of stamps)
            sp, stamp = object(), _random_stamp(rng, now)
            assert new.offer(sp, stamp, now) is None
            old.offer(sp, stamp, now)
        elif event < 0.8:  # a frame goes out
            now = round(now + FRAME, 6)
            frame_time, before = now, old.arrivals
            new.frame_published()
        else:  # its gate: answered or not, then the setpoint applied
            assert new.answered(frame_time) == old.answered(frame_time, before), step
            assert new.pending == bool(old.pending)
            assert new.take() is old.take(), step


def test_a_controller_answering_each_frame_once_gets_each_answer_applied() -> None:
    gate, cond = LockstepGate(max_lead_s=FRAME), threading.Condition()
    for k in range(1, 6):
        t = k * FRAME
        gate.frame_published()
        gate.offer(f"sp{k}", t, t)
        with cond:
            assert gate.hold(cond, t, True, 1.0) == (Outcome.ANSWERED, f"sp{k}")


def test_one_timeout_then_frames_run_free_until_a_fresh_setpoint() -> None:
    gate, cond = LockstepGate(max_lead_s=FRAME), threading.Condition()
    gate.offer("last", 0.1, 0.1)
    gate.frame_published()
    with cond:
        start = time.monotonic()
        assert gate.hold(cond, 0.2, True, 0.2) == (Outcome.TIMED_OUT, "last")
        assert time.monotonic() - start >= 0.2
        assert gate.stalled and gate.timeouts == 1
        start = time.monotonic()
        for k in range(3, 30):  # the controller hangs: no wall-clock wait at any further frame
            gate.frame_published()
            assert gate.hold(cond, k * FRAME, True, 5.0) == (Outcome.FREE, None)
        assert time.monotonic() - start < 5.0  # a single wait would take its whole 5 s timeout, however loaded
        assert gate.free_frames == 27 and gate.timeouts == 1
        # a late answer to an older frame is applied but does not re-arm the gate
        gate.offer("late", 0.1, 2.9)
        assert gate.stalled
        gate.frame_published()
        assert gate.hold(cond, 3.0, True, 5.0) == (Outcome.FREE, "late")
        gate.offer("fresh", 3.0, 3.0)  # stamped at or after the frame that timed out: waits again
        assert not gate.stalled
        gate.frame_published()
        gate.offer("answer", 3.1, 3.1)
        assert gate.hold(cond, 3.1, True, 5.0) == (Outcome.ANSWERED, "answer")


def test_the_wait_ends_when_another_thread_answers() -> None:
    gate, cond = LockstepGate(max_lead_s=FRAME), threading.Condition()
    gate.frame_published()

    def controller() -> None:
        time.sleep(0.05)
        with cond:
            gate.offer("answer", 0.1, 0.1)
            cond.notify_all()

    thread = threading.Thread(target=controller)
    with cond:
        thread.start()
        assert gate.hold(cond, 0.1, True, 10.0) == (Outcome.ANSWERED, "answer")
    thread.join()


def test_no_stream_no_wait_and_shutdown_ends_a_wait() -> None:
    gate, cond = LockstepGate(max_lead_s=FRAME), threading.Condition()
    with cond:
        assert gate.hold(cond, 0.1, False, 10.0) == (Outcome.IDLE, None)
        assert gate.hold(cond, 0.1, True, 10.0, is_shutdown=lambda: True) == (Outcome.SHUTDOWN, None)
    assert not Outcome.IDLE.waited and not Outcome.FREE.waited and Outcome.TIMED_OUT.waited


def test_setpoints_stamped_ahead_of_sim_time_are_refused_and_answer_nothing() -> None:
    gate = LockstepGate(max_lead_s=FRAME)
    gate.frame_published()
    wall = 1.7e9  # a node stamping with wall time while the simulator publishes /clock
    reason = gate.offer("wall", wall, 5.0)
    assert reason is not None and "ahead of sim time" in reason and "use_sim_time" in reason
    assert gate.offer("too early", 5.0 + FRAME + 1e-3, 5.0) is not None
    assert gate.rejected_ahead == 2 and not gate.pending and not gate.answered(5.0)
    assert gate.offer("one frame ahead", 5.0 + FRAME, 5.0) is None  # within one frame period: accepted
    assert gate.answered(5.0)


def test_unstamped_setpoints_count_as_sent_now() -> None:
    gate = LockstepGate(max_lead_s=FRAME)
    gate.frame_published()
    assert gate.offer("unstamped", 0.0, 2.0) is None  # rospy.Time(0): mavros stamps it on arrival
    assert gate.answered(2.0) and not gate.answered(2.1)
    assert gate.take() == "unstamped"


def test_one_pending_setpoint_however_many_arrive_while_physics_waits() -> None:
    gate = LockstepGate(max_lead_s=FRAME)
    for i in range(100000):  # a client streaming while physics is paused at t = 1
        gate.offer(i, 1.0, 1.0)
    gate.offer("older stamp", 0.5, 1.0)
    assert gate.arrivals == 100001
    assert gate.take() == 99999  # the newest stamp, then the last to arrive
    assert not gate.pending and gate.take() is None


def test_max_lead_must_be_positive() -> None:
    with pytest.raises(ValueError):
        LockstepGate(max_lead_s=0.0)


def test_held_frames_and_their_wall_time_are_counted_for_waits_only() -> None:
    """A wait the controller answers and one that runs out both count, with the wall time they took; a gate
    without a stream and frames running free after the timeout do not (they hold nothing)."""
    gate, cond = LockstepGate(max_lead_s=FRAME), threading.Condition()
    clock = iter([10.0, 10.004, 20.0, 20.5, 20.5]).__next__  # a fake wall clock (s): each call its reading
    gate.frame_published()
    gate.offer(object(), 0.1, 0.1)
    with cond:
        assert gate.hold(cond, 0.1, True, 1.0, clock=clock)[0] is Outcome.ANSWERED
    assert (gate.held_frames, gate.held_wall_s) == (1, pytest.approx(0.004))
    gate.frame_published()
    with cond:
        assert gate.hold(cond, 0.2, True, 0.5, clock=clock)[0] is Outcome.TIMED_OUT
        assert gate.hold(cond, 0.3, True, 0.5, clock=clock)[0] is Outcome.FREE
        assert gate.hold(cond, 0.4, False, 0.5, clock=clock)[0] is Outcome.IDLE
    assert (gate.held_frames, gate.held_wall_s) == (2, pytest.approx(0.504))
