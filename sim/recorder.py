"""FrameRecorder: dense camera frames at a fixed sim-time rate, for datasets (`record_frames_hz`).

A job that asks for frames at N Hz gets them rendered by SimRobot's stepping thread (the only
thread that may render, DESIGN.md) after every control period that advances physics, whenever
the sim clock has crossed the next point of an N Hz grid anchored at the time recording began:
each rendered observation is handed to the listener (the episode's frame path) on that thread.
With N dividing the 20 Hz control rate (1, 2, 4, 5, 10, 20) every grid point gets a frame
rendered at exactly that sim time; otherwise the first control period after it. The paused clock
does not advance while models think, so a recording is continuous in sim time.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from harness.state import Observation

FrameListener = Callable[[Observation], None]
_EPS = 1e-6


class FrameRecorder:
    """The recording policy of one SimRobot (decides and counts; SimRobot renders)."""

    def __init__(self, hz: float, listener: FrameListener, t_start: float) -> None:
        if not (math.isfinite(hz) and hz > 0):
            raise ValueError(f"record_frames_hz must be a positive number, not {hz!r}")
        self.hz, self.listener, self.t_start = float(hz), listener, float(t_start)
        self.frames = 0
        self._next = self.t_start + 1.0 / self.hz

    def due(self, t_sim: float) -> bool:
        """Render now? True once per grid point the sim clock has reached."""
        if t_sim + _EPS < self._next:
            return False
        k = math.floor((t_sim - self.t_start) * self.hz + _EPS)
        self._next = self.t_start + (k + 1) / self.hz
        self.frames += 1
        return True
