"""The newest-frame slot a capture thread fills and readers wait on, and `frame_after`."""

from __future__ import annotations

import threading
import time
from typing import Protocol

from hardware.cameras.errors import CameraError, FrameTimeout
from hardware.cameras.frame import Frame


class LatestFrame:
    """Holds only the newest frame. `put` replaces it (older frames are dropped, never queued);
    `get(min_time, timeout_s)` returns it at once when it is newer than `min_time` (or any frame
    when `min_time` is None) and otherwise waits for one, raising `FrameTimeout` after `timeout_s`.
    A capture error set with `fail` is raised to every reader; `close` wakes readers with an error."""

    def __init__(self, camera: str) -> None:
        self.camera = camera
        self._cond = threading.Condition()
        self._frame: Frame | None = None
        self._error: str | None = None
        self._closed = False

    def put(self, frame: Frame) -> None:
        with self._cond:
            self._frame = frame
            self._cond.notify_all()

    def fail(self, error: str) -> None:
        with self._cond:
            self._error = error
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def peek(self) -> Frame | None:
        with self._cond:
            return self._frame

    def get(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame:
        deadline = time.monotonic() + max(0.0, timeout_s)
        with self._cond:
            while True:
                frame = self._frame
                if frame is not None and (min_time is None or frame.timestamp > min_time):
                    return frame
                if self._error is not None:
                    raise CameraError(f"camera {self.camera!r} stopped capturing: {self._error}")
                if self._closed:
                    raise CameraError(f"camera {self.camera!r} is closed")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise FrameTimeout(self.camera, min_time, timeout_s, None if frame is None else frame.timestamp)
                self._cond.wait(remaining)


class _Latest(Protocol):
    def latest(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame: ...


def frame_after(source: _Latest, t: float, timeout_s: float = 1.0) -> Frame:
    """The first frame of `source` taken after `t` (`time.time()` seconds), e.g. after the robot
    reported it had settled; waits up to `timeout_s`, then raises `FrameTimeout`."""
    return source.latest(min_time=t, timeout_s=timeout_s)
