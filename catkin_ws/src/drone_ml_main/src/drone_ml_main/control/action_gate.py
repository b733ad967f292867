"""ActionGate: the control node's hold of each camera frame until the policy answered the last episode status.

With the simulator's lockstep (it waits for every frame's answer) this makes an action take effect at the same sim
time on an idle or a loaded machine: after each status the next frame waits up to ``wait_s`` wall seconds for the
policy's action on RL_choice, once per status, then goes on (a node without a policy still runs).
"""
from __future__ import annotations

import threading
from typing import Optional

import rospy

from drone_ml_main import protocol


class ActionGate:
    """The policy's next action, and the hold of each camera frame's answer until the policy answered a status."""

    def __init__(self, wait_s: float) -> None:
        if wait_s < 0.0:
            raise ValueError(f"~action_wait must be >= 0 s, got {wait_s}")
        self.wait_s = wait_s
        self._cond = threading.Condition()
        self._pending: Optional[int] = None
        self._awaiting = wait_s > 0.0
        self.timeouts = 0  # statuses the policy did not answer within wait_s (counted into the summary)

    def put(self, action: int) -> None:
        with self._cond:
            self._pending = action
            self._awaiting = False
            self._cond.notify_all()

    def status_sent(self) -> None:
        """A status goes out: the next frames wait for the answer (before it is published: it may come at once)."""
        with self._cond:
            self._awaiting = self.wait_s > 0.0

    def wait(self, t: float) -> None:
        """Hold frame ``t`` (so the lockstep simulator) until the policy answers the last status, once per status."""
        with self._cond:
            if not self._awaiting or self._pending is not None:
                return
            answered = self._cond.wait_for(
                lambda: self._pending is not None or not self._awaiting or rospy.is_shutdown(), timeout=self.wait_s)
            if not answered:
                self._awaiting = False  # once per status: a node without a policy still runs
                self.timeouts += 1
                rospy.logwarn(f"actuate_RL_choice: no action on {protocol.ACTION_TOPIC} within {self.wait_s:.1f} s "
                              f"wall (frame t={t:.2f}); going on")

    def take(self) -> Optional[int]:
        with self._cond:
            action, self._pending = self._pending, None
            return action
