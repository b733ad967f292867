"""Log lines rate-limited per kind, with a count of what was held back (no ROS).

A client can send commands, parameter sets or packets from new ports as fast as the network carries them; each
used to write a line to a log file that nothing rotates. A :class:`KindLimiter` lets the first ``burst`` lines of a
kind through in each ``window_s`` seconds of wall time and counts the rest; the next line of that kind let through
says how many were held back, so no event goes unreported and no flood grows a log without bound.
"""
from __future__ import annotations

import threading
import time
from typing import Callable, Dict, Tuple

LogFn = Callable[[str], None]


class KindLimiter:
    """At most ``burst`` lines per kind per ``window_s`` s of wall time; the suppressed ones counted.

    :param log: where the lines that pass go (e.g. ``rospy.loginfo``)
    :param burst: lines of one kind let through per window
    :param window_s: the window, s of wall time
    :param clock: the clock (seconds), replaceable in tests
    """

    def __init__(self, log: LogFn, burst: int = 5, window_s: float = 10.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if burst < 1 or not window_s > 0:
            raise ValueError(f"KindLimiter needs burst >= 1 and window_s > 0, got {burst}, {window_s}")
        self._log = log
        self._burst = int(burst)
        self._window_s = float(window_s)
        self._clock = clock
        self._lock = threading.Lock()
        self._state: Dict[str, Tuple[float, int, int]] = {}  # kind -> (window start, passed, suppressed)
        self.suppressed_total = 0

    def log(self, kind: str, message: str) -> bool:
        """Log ``message`` unless ``kind`` has used its burst in this window; True when it was logged."""
        now = self._clock()
        with self._lock:
            start, passed, held = self._state.get(kind, (now, 0, 0))
            if now - start >= self._window_s:
                start, passed = now, 0
            if passed >= self._burst:
                self._state[kind] = (start, passed, held + 1)
                self.suppressed_total += 1
                return False
            self._state[kind] = (start, passed + 1, 0)
        if held:
            message = f"{message} ({held} similar line{'s' if held != 1 else ''} suppressed)"
        self._log(message)
        return True

    def suppressed(self, kind: str) -> int:
        """Lines of ``kind`` held back since its last line let through."""
        with self._lock:
            return self._state.get(kind, (0.0, 0, 0))[2]
