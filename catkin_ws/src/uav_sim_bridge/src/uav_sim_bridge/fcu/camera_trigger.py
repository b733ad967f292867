"""The payload camera trigger PX4 drives from missions and commands (its camera_trigger / camera_capture modules).

Commands (mission items or COMMAND_LONG, MAVLink parameter numbering):
    IMAGE_START_CAPTURE (2000): param2 interval s (0 = one image), param3 number of images (0 = until stopped).
    IMAGE_STOP_CAPTURE (2001): stop interval capture.
    DO_DIGICAM_CONTROL (203): param5 = 1 takes one image.
    DO_SET_CAM_TRIGG_DIST (206): param1 distance m between images (0 stops), param3 = 1 also one image now.
    DO_SET_CAM_TRIGG_INTERVAL (214): param1 interval ms (0 stops).
    DO_TRIGGER_CONTROL (2003): param1 1 enable / 0 disable (-1 no change), param2 1 resets the image counter,
        param3 1 pauses / 0 resumes distance triggering.

Each image is a :class:`CameraImage` (sequence number, sim time, map ENU position and orientation), which the
ROS node publishes as mavros's ``camera/image_captured`` and the MAVLink side as CAMERA_IMAGE_CAPTURED. Pure
Python, used under the simulator's lock.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence

from uav_common.frames import Quat, Vec3

IMAGE_START_CAPTURE, IMAGE_STOP_CAPTURE, DO_DIGICAM_CONTROL = 2000, 2001, 203
DO_SET_CAM_TRIGG_DIST, DO_SET_CAM_TRIGG_INTERVAL, DO_TRIGGER_CONTROL = 206, 214, 2003
COMMANDS = frozenset({IMAGE_START_CAPTURE, IMAGE_STOP_CAPTURE, DO_DIGICAM_CONTROL, DO_SET_CAM_TRIGG_DIST,
                      DO_SET_CAM_TRIGG_INTERVAL, DO_TRIGGER_CONTROL})
MIN_INTERVAL = 0.05  # s: faster than 20 images/s is a unit error (ms given as s)


@dataclass(frozen=True)
class CameraImage:
    """One triggered image: index (from 0), sim time (s), where the vehicle was (map ENU) and its attitude."""

    index: int
    t: float
    position: Vec3
    orientation: Quat


def _p(params: Sequence[float], i: int) -> float:
    v = float(params[i]) if i < len(params) else math.nan
    return v if math.isfinite(v) else math.nan


class CameraTrigger:
    """Interval, distance and single-shot triggering; :meth:`update` returns the images taken since last time."""

    def __init__(self) -> None:
        self.count = 0
        self.enabled = True
        self.paused = False
        self._interval: Optional[float] = None
        self._interval_left: Optional[int] = None  # images still to take in interval mode, None = unlimited
        self._next_t = 0.0
        self._distance: Optional[float] = None
        self._last_pos: Optional[Vec3] = None
        self._travelled = 0.0
        self._pending_single = 0

    def command(self, command: int, params: Sequence[float], t: float) -> str:
        """Apply a camera command; returns a one-line description (never raises on bad numbers)."""
        if command == IMAGE_START_CAPTURE:
            interval, total = _p(params, 1), _p(params, 2)
            n = int(total) if math.isfinite(total) and total > 0 else None
            if not math.isfinite(interval) or interval <= 0.0:
                self._pending_single += 1
                return "camera: one image"
            self._interval = max(interval, MIN_INTERVAL)
            self._interval_left = n
            self._next_t = t
            return f"camera: an image every {self._interval:g} s" + (f", {n} in all" if n else "")
        if command == IMAGE_STOP_CAPTURE:
            self._interval = None
            return "camera: interval capture stopped"
        if command == DO_DIGICAM_CONTROL:
            if _p(params, 4) == 1.0:
                self._pending_single += 1
                return "camera: one image"
            return "camera: DO_DIGICAM_CONTROL without a shot"
        if command == DO_SET_CAM_TRIGG_DIST:
            dist = _p(params, 0)
            if _p(params, 2) == 1.0:
                self._pending_single += 1
            if not math.isfinite(dist) or dist <= 0.0:
                self._distance = None
                return "camera: distance triggering stopped"
            self._distance, self._travelled, self._last_pos = dist, 0.0, None
            return f"camera: an image every {dist:g} m"
        if command == DO_SET_CAM_TRIGG_INTERVAL:
            ms = _p(params, 0)
            if not math.isfinite(ms) or ms <= 0.0:
                self._interval = None
                return "camera: interval triggering stopped"
            self._interval, self._interval_left, self._next_t = max(ms / 1000.0, MIN_INTERVAL), None, t
            return f"camera: an image every {self._interval:g} s"
        if command == DO_TRIGGER_CONTROL:
            enable, reset, pause = _p(params, 0), _p(params, 1), _p(params, 2)
            if enable in (0.0, 1.0):
                self.enabled = enable == 1.0
            if reset == 1.0:
                self.count = 0
            if pause in (0.0, 1.0):
                self.paused = pause == 1.0
            return f"camera: trigger {'on' if self.enabled else 'off'}{', paused' if self.paused else ''}"
        return f"camera: command {command} not a camera command"

    def update(self, t: float, position: Vec3, orientation: Quat) -> List[CameraImage]:
        """Images due at time t at this pose (call at the controller's outer rate)."""
        shots = self._pending_single
        self._pending_single = 0
        if self._interval is not None and t + 1e-9 >= self._next_t:
            shots += 1
            self._next_t = t + self._interval
            if self._interval_left is not None:
                self._interval_left -= 1
                if self._interval_left <= 0:
                    self._interval = None
        if self._distance is not None:
            if self._last_pos is not None and not self.paused:
                self._travelled += math.dist(position, self._last_pos)
            self._last_pos = position
            while self._travelled >= self._distance:
                self._travelled -= self._distance
                shots += 1
        if not self.enabled:
            return []
        images = []
        for _ in range(shots):
            images.append(CameraImage(self.count, t, position, orientation))
            self.count += 1
        return images
