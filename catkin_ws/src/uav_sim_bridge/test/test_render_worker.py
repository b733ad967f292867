"""The render worker under faults: a killed child is started again once (frames in flight asked for again, target
moves replayed), a hung one (SIGSTOP) is killed and restarted with its overdue frames dropped, and past the
restarts the lost frames come back to the caller, who renders them in its own process. A stopped child whose pipe
is full never blocks the caller: moves wait (the newest pose per target), the stall restarts the child, and the new
one renders the targets where they were last put."""
from __future__ import annotations

import os
import signal
import threading
import time
from typing import Callable, Iterator, List, Tuple, TypeVar

import numpy as np
import pytest

from uav_common import frames
from uav_sim_bridge.cameras import FRONTAL
from uav_sim_bridge.render_worker import RenderWorker, RenderWorkerFailed
from uav_sim_bridge.sim_core import SimConfig, Simulator


TARGETS = [(20.0, 20.0), (22.0, 20.0), (24.0, 20.0), (26.0, 20.0), (28.0, 20.0)]
LOOK_EAST = ((1.0, 0.0, 1.5), frames.IDENTITY_QUAT)  # base_link pose: the frontal camera looks along +x
FLOOD = 20000  # moves: many times what a socket buffer (about 200 KiB) holds of ~100-byte messages
LAST_POSES = {"target_0": (4.0, 0.0, 0.0), "target_1": (6.0, 1.5, 0.5)}  # where the flood leaves them: in view
HANG_GUARD_S = 120.0  # s (wall): a call still blocked after this fails the test instead of hanging the suite
T = TypeVar("T")


@pytest.fixture
def sim() -> Iterator[Simulator]:
    s = Simulator(SimConfig(seed=1))
    try:
        yield s
    finally:
        s.close()


@pytest.fixture
def stopped() -> Iterator[List[int]]:
    """PIDs a test stopped with SIGSTOP: continued afterwards, whether the worker killed them or not."""
    pids: List[int] = []
    yield pids
    _continue(pids)


def _continue(pids: List[int]) -> None:
    """SIGCONT each PID that still exists (a worker killed most of them)."""
    for pid in pids:
        try:
            os.kill(pid, signal.SIGCONT)
        except ProcessLookupError:
            pass


def _frames(worker: RenderWorker, n: int) -> List[Tuple[float, np.ndarray]]:
    """Collect n frames (stamp, bgr), failing after 30 s."""
    got: List[Tuple[float, np.ndarray]] = []
    deadline = time.monotonic() + 30.0
    while len(got) < n and time.monotonic() < deadline:
        got += [(t, frame.bgr) for _, t, frame in worker.collect(block=True, timeout=30.0)]
    assert len(got) == n, f"{len(got)} of {n} frames"
    return got


def _frame(worker: RenderWorker, stamp: float, pose: Tuple = LOOK_EAST) -> np.ndarray:
    worker.submit(FRONTAL, stamp, *pose)
    [(t, bgr)] = _frames(worker, 1)
    assert t == stamp
    return bgr


def _stop(worker: RenderWorker, stopped: List[int]) -> None:
    """Freeze the child: what is submitted now stays in the pipe, unrendered."""
    stopped.append(worker.pid)
    os.kill(worker.pid, signal.SIGSTOP)


def _assert_gone(pid: int) -> None:
    """The process was killed by its PID (stopped or not) and reaped."""
    with pytest.raises(ProcessLookupError):
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            os.kill(pid, 0)
            time.sleep(0.05)


def _kill(pid: int) -> None:
    os.kill(pid, signal.SIGKILL)
    time.sleep(0.2)  # the kernel closes the child's end of the pipe


def test_a_killed_child_is_started_again_with_the_targets_where_they_are(sim: Simulator,
                                                                        stopped: List[int]) -> None:
    worker = RenderWorker(sim.world.config, TARGETS, (FRONTAL,))
    try:
        empty = _frame(worker, 0.1)
        worker.move_model("target_0", 4.0, 0.0, 0.0)  # into the camera's view
        seen = _frame(worker, 0.2)
        assert np.abs(seen.astype(int) - empty.astype(int)).max() > 50, "the moved cube is not in view"
        first = worker.pid
        _stop(worker, stopped)
        worker.submit(FRONTAL, 0.3, *LOOK_EAST)
        worker.submit(FRONTAL, 0.4, *LOOK_EAST)
        _kill(first)  # dies with two frames in flight
        worker.submit(FRONTAL, 0.5, *LOOK_EAST)  # no BrokenPipeError: restarted, the lost frames asked again
        got = _frames(worker, 3)
        assert [t for t, _ in got] == [0.3, 0.4, 0.5]
        assert worker.restarts == 1 and worker.pid != first
        for _, bgr in got:  # the move was replayed into the new child's world
            np.testing.assert_array_equal(bgr, seen)
        _stop(worker, stopped)
        worker.submit(FRONTAL, 0.6, *LOOK_EAST)
        _kill(worker.pid)
        with pytest.raises(RenderWorkerFailed) as failed:  # a second death: no more restarts
            worker.submit(FRONTAL, 0.7, *LOOK_EAST)
        assert [stamp for _, stamp, _, _ in failed.value.unrendered] == [0.6, 0.7]
        assert "not restarted again" in str(failed.value) and worker.in_flight == 0
    finally:
        worker.close()


def test_past_its_restarts_the_lost_frames_render_in_process(sim: Simulator) -> None:
    warnings: List[str] = []
    worker = sim.start_render_worker(log_warn=warnings.append)
    reference = _frame(worker, 0.1)
    _kill(worker.pid)
    _frame(worker, 0.2)
    assert len(warnings) == 1 and "died" in warnings[0]
    _kill(worker.pid)
    with pytest.raises(RenderWorkerFailed) as failed:  # from submit (or, had the pipe taken it, from collect)
        worker.submit(FRONTAL, 0.3, *LOOK_EAST)
        worker.collect(block=True, timeout=30.0)
    sim.stop_render_worker()  # as the node does: render here from now on
    assert sim.render_worker is None
    name, stamp, position, orientation = failed.value.unrendered[0]
    assert (name, stamp) == (FRONTAL.name, 0.3)
    np.testing.assert_array_equal(sim.render_camera(FRONTAL, position, orientation).bgr, reference)
    sim.set_model("target_1", sim.get_model("target_1"))  # no worker to mirror moves into: no error


def test_a_hung_child_is_killed_and_restarted_and_its_overdue_frames_dropped(sim: Simulator,
                                                                             stopped: List[int]) -> None:
    worker = RenderWorker(sim.world.config, TARGETS, (FRONTAL,))
    try:
        _frame(worker, 0.1)
        hung = worker.pid
        _stop(worker, stopped)
        for k in range(3):
            worker.submit(FRONTAL, 0.2 + 0.1 * k, *LOOK_EAST)
        start = time.monotonic()
        assert worker.collect(block=True, timeout=1.0) == []
        assert time.monotonic() - start < 10.0
        assert worker.in_flight == 0 and worker.dropped_frames == 3 and worker.restarts == 1
        _assert_gone(hung)
        _frame(worker, 0.5)  # the new child renders
        _stop(worker, stopped)
        worker.submit(FRONTAL, 0.6, *LOOK_EAST)
        with pytest.raises(RenderWorkerFailed) as failed:  # hung again: no more restarts
            worker.collect(block=True, timeout=1.0)
        assert failed.value.unrendered == [] and worker.dropped_frames == 4
    finally:
        worker.close()


def test_in_flight_stays_bounded_while_the_child_hangs(sim: Simulator, stopped: List[int]) -> None:
    worker = RenderWorker(sim.world.config, TARGETS, (FRONTAL,), max_restarts=5)
    try:
        seen = 0
        for k in range(12):  # the node's loop: submit, then collect, blocking once more than two are in flight
            if k % 3 == 0:  # every child hangs
                _stop(worker, stopped)
            worker.submit(FRONTAL, 0.1 * k, *LOOK_EAST)
            seen += len(worker.collect(block=worker.in_flight > 2, timeout=0.5))
            assert worker.in_flight <= 3
        assert worker.restarts == 4 and worker.dropped_frames == 12 and seen == 0
    finally:
        worker.close()


def _unblocked(call: Callable[[], T]) -> T:
    """call() in a thread: its result, or a failure if it is still blocked after HANG_GUARD_S (a blocked send to
    a stopped child would otherwise hang the suite)."""
    box: List = []

    def run() -> None:
        try:
            box.append((True, call()))
        except BaseException as exc:  # handed to the test's thread
            box.append((False, exc))

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(HANG_GUARD_S)
    assert not thread.is_alive(), f"blocked for {HANG_GUARD_S:g} s behind a stopped render child"
    ok, value = box[0]
    if not ok:
        raise value
    return value


def _flood(worker: RenderWorker) -> None:
    """FLOOD moves of two targets, ending at LAST_POSES."""
    for k in range(FLOOD):
        worker.move_model(f"target_{k % 2}", 30.0 + 0.001 * k, -10.0, 0.0)
    for name, pose in LAST_POSES.items():
        worker.move_model(name, *pose)


def _mirror(sim: Simulator, write_timeout: float) -> RenderWorker:
    """A worker of the simulator's own world and targets, so its frames equal sim.render_camera's."""
    xy = [(x, y) for x, y, _ in sim.world.target_positions()]
    return RenderWorker(sim.world.config, xy, (FRONTAL,), write_timeout=write_timeout)


def _in_process(sim: Simulator, poses: dict) -> np.ndarray:
    """The frontal frame from LOOK_EAST rendered in this process with the targets moved to poses."""
    for name, pose in poses.items():
        sim.world.move_model(name, *pose)
    return sim.render_camera(FRONTAL, *LOOK_EAST).bgr


def test_a_stopped_child_never_blocks_moves_and_its_successor_gets_their_latest_poses(sim: Simulator,
                                                                                     stopped: List[int]) -> None:
    worker = _mirror(sim, write_timeout=1.0)
    try:
        before = _frame(worker, 0.1)
        first = worker.pid
        _stop(worker, stopped)
        _unblocked(lambda: _flood(worker))  # a blocking send stops here once the socket buffer is full
        assert worker.coalesced_moves > 0, "the pipe took every move: the flood never filled it"
        got = _unblocked(lambda: _frame(worker, 0.2))  # the stall is seen, the child restarted, the frame asked
        assert worker.restarts == 1 and worker.write_timeouts == 1 and worker.pid != first
        assert worker.answer_timeouts == 0 and worker.deaths == 0 and worker.dropped_frames == 0
        _assert_gone(first)
        assert np.abs(got.astype(int) - before.astype(int)).max() > 50, "the moved cubes are not in view"
        np.testing.assert_array_equal(got, _in_process(sim, LAST_POSES))
        assert worker.counters()["write_timeouts"] == 1
    finally:
        _continue(stopped)  # a send blocked behind the child (the failing case) lets go of the worker's lock
        worker.close()


def test_a_child_stopped_under_a_submit_is_restarted_by_that_submit(sim: Simulator, stopped: List[int]) -> None:
    worker = _mirror(sim, write_timeout=1.0)
    try:
        _frame(worker, 0.1)
        first = worker.pid
        _stop(worker, stopped)
        _unblocked(lambda: _flood(worker))
        time.sleep(1.5)  # past write_timeout: the pipe has taken nothing since it filled
        _unblocked(lambda: worker.submit(FRONTAL, 0.2, *LOOK_EAST))
        assert worker.restarts == 1 and worker.write_timeouts == 1 and worker.pid != first
        _assert_gone(first)
        [(stamp, got)] = _unblocked(lambda: _frames(worker, 1))
        assert stamp == 0.2 and worker.restarts == 1 and worker.dropped_frames == 0
        np.testing.assert_array_equal(got, _in_process(sim, LAST_POSES))
    finally:
        _continue(stopped)
        worker.close()


def test_moves_waiting_behind_a_slow_child_keep_their_order_with_the_frames(sim: Simulator,
                                                                           stopped: List[int]) -> None:
    worker = _mirror(sim, write_timeout=600.0)  # the child is only slow here: never counted as hung
    try:
        _frame(worker, 0.1)
        _stop(worker, stopped)
        _unblocked(lambda: _flood(worker))
        worker.submit(FRONTAL, 0.2, *LOOK_EAST)  # waits in the outbox behind the flood's last poses
        away = {"target_0": (4.0, 8.0, 0.0)}
        worker.move_model("target_0", *away["target_0"])  # after that frame: not in it
        worker.submit(FRONTAL, 0.3, *LOOK_EAST)
        os.kill(worker.pid, signal.SIGCONT)
        got = _unblocked(lambda: _frames(worker, 2))
        assert [t for t, _ in got] == [0.2, 0.3] and worker.restarts == 0 and worker.coalesced_moves > 0
        first_frame, second_frame = _in_process(sim, LAST_POSES), _in_process(sim, away)
        assert np.abs(first_frame.astype(int) - second_frame.astype(int)).max() > 50, "the cube moved out of view"
        np.testing.assert_array_equal(got[0][1], first_frame)
        np.testing.assert_array_equal(got[1][1], second_frame)
    finally:
        _continue(stopped)
        worker.close()


@pytest.mark.parametrize("renderer", ["fast", "pybullet"])
def test_the_child_renders_with_the_worlds_renderer_and_says_which(sim: Simulator, renderer: str) -> None:
    """The child builds its world from the config, renderer included, and reports what it draws with; its frames
    equal the in-process ones (the fast renderer's pictures are pybullet's)."""
    if renderer == "fast" and sim.world.fast_renderer is None:
        pytest.skip(f"fast renderer unavailable: {sim.world.renderer_used}")
    assert sim.world.use_renderer(renderer) == renderer
    xy = [(x, y) for x, y, _ in sim.world.target_positions()]
    worker = RenderWorker(sim.world.config, xy, (FRONTAL,))
    try:
        assert worker.renderer_used == renderer
        assert np.array_equal(_frame(worker, 1.0), sim.render_camera(FRONTAL, *LOOK_EAST).bgr)
    finally:
        worker.close()
