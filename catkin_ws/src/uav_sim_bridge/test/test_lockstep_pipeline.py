"""Pipelined lockstep without a master: service requests run on the gate's thread, at the gate, in the order they
came; a request no gate takes in time is withdrawn and never runs; shutdown refuses the rest; the node refuses a
pipeline it cannot run, before it starts."""
from __future__ import annotations

import threading
import time
from types import SimpleNamespace
from typing import List

import pytest

from uav_sim_bridge.lockstep import GateCalls, LockstepGate, Outcome
from uav_sim_bridge.sim_node import SimNode


FRAME = 0.1  # s: the frontal camera's period


def _caller(calls: GateCalls, cond: threading.Condition, fn, results: List, timeout_s: float = 10.0):
    """A service thread: its request's result (or exception) lands in ``results``."""
    def run() -> None:
        try:
            results.append(calls.call(cond, fn, timeout_s))
        except Exception as exc:  # the test looks at what the service thread got
            results.append(exc)
    thread = threading.Thread(target=run)
    thread.start()
    return thread


def _wait_until(predicate, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "condition not met in time"
        time.sleep(0.001)


def test_a_request_runs_on_the_gate_thread_while_the_gate_holds_then_the_answer_comes() -> None:
    """The controller's frame calls a service (it waits for the gate), then answers: the gate runs the request
    while it holds, and the answer arrives after it, as under lockstep without the pipeline."""
    gate, calls, cond = LockstepGate(max_lead_s=FRAME), GateCalls(), threading.Condition()
    order: List[str] = []
    gate_thread = threading.current_thread()

    def handler() -> str:
        order.append("request" if threading.current_thread() is gate_thread else "request on the wrong thread")
        return "moved"

    results: List = []

    def controller() -> None:
        results.append(calls.call(cond, handler, 10.0))
        with cond:
            order.append("answer")
            gate.offer("setpoint", 0.1, 0.15)
            cond.notify_all()

    gate.frame_published()
    thread = threading.Thread(target=controller)
    with cond:
        thread.start()
        outcome = gate.hold(cond, 0.1, True, 10.0, on_wake=calls.run)
    thread.join()
    assert outcome == (Outcome.ANSWERED, "setpoint") and results == ["moved"]
    assert order == ["request", "answer"] and calls.ran == 1


def test_requests_run_in_the_order_they_came_and_only_when_the_gate_runs_them() -> None:
    calls, cond = GateCalls(), threading.Condition()
    ran: List[int] = []
    results: List = []
    threads = []
    for i in range(3):
        threads.append(_caller(calls, cond, lambda i=i: ran.append(i) or i, results))
        _wait_until(lambda: len(calls._queue) == i + 1)  # arrival order fixed
    time.sleep(0.05)
    assert ran == [] and results == []  # nothing runs between gates
    with cond:
        assert calls.run() == 3
    for thread in threads:
        thread.join()
    assert ran == [0, 1, 2] and sorted(results) == [0, 1, 2] and calls.ran == 3


def test_a_handlers_exception_reaches_its_caller() -> None:
    calls, cond = GateCalls(), threading.Condition()
    results: List = []

    def broken() -> None:
        raise ValueError("no such model")

    thread = _caller(calls, cond, broken, results)
    _wait_until(lambda: calls._queue)
    with cond:
        calls.run()
    thread.join()
    assert isinstance(results[0], ValueError) and str(results[0]) == "no such model"


def test_a_request_no_gate_takes_in_time_is_withdrawn_and_never_runs() -> None:
    calls, cond = GateCalls(), threading.Condition()
    ran: List[str] = []
    with pytest.raises(TimeoutError, match="did not reach a gate within 0.05 s"):
        calls.call(cond, lambda: ran.append("late"), 0.05)
    with cond:
        assert calls.run() == 0
    assert ran == [] and calls.timeouts == 1


def test_shutdown_refuses_queued_and_later_requests() -> None:
    calls, cond = GateCalls(), threading.Condition()
    results: List = []
    thread = _caller(calls, cond, lambda: "never", results)
    _wait_until(lambda: calls._queue)
    with cond:
        calls.close("uav_sim_bridge is shutting down")
    thread.join()
    assert isinstance(results[0], RuntimeError) and "shutting down" in str(results[0])
    with pytest.raises(RuntimeError, match="shutting down"):
        calls.call(cond, lambda: "never", 1.0)


def test_a_hold_that_times_out_still_ran_the_requests_that_came() -> None:
    """A request waiting when the gate holds in vain runs all the same (the controller's reset is not lost
    because its answer never came)."""
    gate, calls, cond = LockstepGate(max_lead_s=FRAME), GateCalls(), threading.Condition()
    results: List = []
    gate.frame_published()
    thread = _caller(calls, cond, lambda: "ran", results)
    _wait_until(lambda: calls._queue)
    with cond:
        assert gate.hold(cond, 0.1, True, 0.3, on_wake=calls.run)[0] is Outcome.TIMED_OUT
    thread.join()
    assert results == ["ran"]


CAMERAS = SimpleNamespace(cameras=[SimpleNamespace(name="depth_camera_frontal"),
                                   SimpleNamespace(name="depth_camera_downward")])


def _node(**changes) -> SimpleNamespace:
    """A simulator node's settings as its ROS params gave them: pipelined lockstep on both cameras."""
    settings = dict(pipeline=True, lockstep=True, cameras_on=True, vehicles=1,
                    lockstep_cameras={"depth_camera_frontal", "depth_camera_downward"})
    settings.update(changes)
    return SimpleNamespace(**settings)


def test_the_node_takes_a_pipeline_it_can_run() -> None:
    SimNode._check_pipeline(_node(), CAMERAS)
    SimNode._check_pipeline(_node(pipeline=False, lockstep=False, cameras_on=False, vehicles=3), CAMERAS)


@pytest.mark.parametrize("changes, needed", [
    ({"lockstep": False}, "~lockstep true"),
    ({"cameras_on": False}, "~cameras true"),
    ({"lockstep_cameras": {"no_such_camera"}}, "a camera of ~lockstep_cameras"),
    ({"lockstep_cameras": set()}, "a camera of ~lockstep_cameras"),
    ({"vehicles": 2}, "~vehicles 1"),
])
def test_the_node_refuses_a_pipeline_it_cannot_run_and_says_why(changes, needed) -> None:
    with pytest.raises(ValueError, match="~lockstep_pipeline needs") as err:
        SimNode._check_pipeline(_node(**changes), CAMERAS)
    assert needed in str(err.value)


def test_a_request_that_ends_the_stream_inside_the_hold_ends_the_wait_as_before_it() -> None:
    """A world reset forgets the setpoint stream. Run before the gate looked at the stream, the gate finds none and
    does not wait; run inside the hold, the gate stops waiting the same way, instead of waiting for an answer that
    a request coming first would not have waited for: the outcome does not depend on who reached the gate first."""
    gate, calls, cond = LockstepGate(max_lead_s=FRAME), GateCalls(), threading.Condition()
    stream = {"active": True}
    results: List = []
    gate.frame_published()
    thread = _caller(calls, cond, lambda: stream.update(active=False) or "reset", results)
    _wait_until(lambda: calls._queue)
    with cond:
        outcome = gate.hold(cond, 0.1, stream["active"], 10.0, on_wake=calls.run,
                            still_active=lambda: stream["active"])
    thread.join()
    assert outcome == (Outcome.IDLE, None) and results == ["reset"]
    # the requests that leave the stream as it was change nothing: the gate waits for the answer as before
    gate.frame_published()
    thread = _caller(calls, cond, lambda: "read", results)
    _wait_until(lambda: calls._queue)
    gate.offer("answer", 0.2, 0.2)
    with cond:
        assert gate.hold(cond, 0.2, True, 10.0, on_wake=calls.run, still_active=lambda: True) == (
            Outcome.ANSWERED, "answer")
    thread.join()
