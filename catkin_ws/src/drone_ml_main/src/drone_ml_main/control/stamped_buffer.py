"""Messages kept by stamp, to read the UAV state at a camera frame's own time (lockstep reproducibility)."""
from __future__ import annotations

import bisect
import threading
import time
from collections import deque
from typing import Any, Deque, Optional


class StampedBuffer:
    """Messages by stamp; :meth:`at` returns the newest one stamped at or before t (waiting for it, bounded)."""

    def __init__(self, maxlen: int = 400) -> None:
        self._stamps: Deque[float] = deque(maxlen=maxlen)
        self._items: Deque[Any] = deque(maxlen=maxlen)
        self._cond = threading.Condition()
        self.timeouts = 0  # calls of :meth:`at` whose wait ran out (the caller then used an older item)

    def add(self, stamp: float, item: Any) -> None:
        """Keep ``item`` under ``stamp`` (s); a stamp older than the last one starts the history over (a new run)."""
        with self._cond:
            if self._stamps and stamp < self._stamps[-1]:
                self._stamps.clear()  # time went backwards (a new run): start over
                self._items.clear()
            self._stamps.append(stamp)
            self._items.append(item)
            self._cond.notify_all()

    def at(self, t: float, wall_timeout: float) -> Optional[Any]:
        """The newest item stamped at or before ``t`` (sim s), waiting up to ``wall_timeout`` wall s for an item
        stamped t or later to arrive; the oldest kept item when all are newer; None when empty."""
        deadline = time.monotonic() + wall_timeout
        with self._cond:
            while not self._stamps or self._stamps[-1] < t - 1e-6:
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    self.timeouts += 1
                    break
                self._cond.wait(remaining)
            if not self._stamps:
                return None
            stamps = list(self._stamps)
            i = bisect.bisect_right(stamps, t + 1e-6) - 1
            return self._items[max(i, 0)]
