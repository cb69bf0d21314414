"""FramePublisher: when SimRobot's stepping thread re-renders the published observation.

While a step runs, the stepping thread re-renders the cameras into the `latest_observation()`
slot at most at `hz` (sim time), and only once the previous frame has been read: readers pull
frames (with `demand_s` None it renders at `hz` regardless). When a step ends while someone has
read within the last `demand_s` wall seconds, it renders once more, so the slot then shows where
the step left the scene. Three 320x240 renders cost ~28 ms (about twice that at the default
640x480, docs/cameras.md): rendering for nobody would slow paused batch runs ~2.5x.

The policy only decides and counts; SimRobot renders. `read()` may be called from any thread
(SimRobot calls it under its slot lock); the other methods belong to the stepping thread.
"""

from __future__ import annotations

import math
import time


class FramePublisher:
    """The publishing policy of one SimRobot (see the module docstring)."""

    def __init__(self, hz: float = 5.0, demand_s: float | None = 2.0) -> None:
        if not hz >= 0.0:
            raise ValueError(f"publish_hz must be >= 0 (0 disables publishing during motion), not {hz!r}")
        if demand_s is not None and not demand_s >= 0.0:
            raise ValueError(f"publish_demand_s must be >= 0 or None (always publish), not {demand_s!r}")
        self.hz = float(hz)
        self.demand_s = demand_s
        self.background_frames = 0  # frames rendered by the policy (not by observe())
        self._read_at = -math.inf  # wall (monotonic) time of the last read of the slot
        self._unread = False  # the published observation has not been read since it was rendered
        self._last_render_t = -1e9  # sim time of the last render, by the policy or by observe()

    def read(self) -> None:
        """A reader took the published observation."""
        self._read_at = time.monotonic()
        self._unread = False

    def rendered(self, t_sim: float, background: bool) -> None:
        """The stepping thread published a frame rendered at `t_sim` (`background`: by this policy)."""
        self._last_render_t = t_sim
        self._unread = True
        if background:
            self.background_frames += 1

    def watched(self) -> bool:
        """Someone reads the published slot: always with no demand window, else a recent read."""
        return self.demand_s is None or time.monotonic() - self._read_at <= self.demand_s

    def due_during_step(self, t_sim: float) -> bool:
        """Render now, part-way through a step? At most at `hz`, and pulled, not pushed: only once
        the last frame has been read (unless there is no demand window)."""
        due = self.hz > 0.0 and t_sim - self._last_render_t >= 1.0 / self.hz - 1e-6
        pulled = self.demand_s is None or not self._unread
        return due and pulled and self.watched()

    def due_at_step_end(self, t_sim: float) -> bool:
        """Render the scene as a step left it (for readers, and only if there are any), so a
        Monitor checking after a motion step sees its end, not a frame from part-way through."""
        return self.hz > 0.0 and self.watched() and t_sim > self._last_render_t + 1e-9
