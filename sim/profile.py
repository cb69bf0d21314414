"""Where the stepping thread's wall time goes: physics, control hooks, camera renders.

`ArmSim` owns one `StepProfile`; the stepping thread adds to it (physics steps in
`ArmSim.physics_step`, the hooks in `ControlHooks.run`, renders in `SimRobot._render`), any
thread may read a `snapshot()`. An episode's summary reports the difference over the episode
(`sim_profile`): what the realtime clock's budget of one 50 ms control period per 50 ms of wall
time is spent on, so a backlog can be read against its cause.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

KINDS = ("physics", "hooks", "render")


@dataclass(frozen=True)
class ProfileSnapshot:
    """Cumulative wall seconds and counts per kind (`KINDS`)."""

    seconds: dict[str, float]
    counts: dict[str, int]

    def since(self, earlier: ProfileSnapshot) -> dict[str, float | int]:
        """The difference to `earlier`, flat: `<kind>_s` and `<kind>_n`."""
        out: dict[str, float | int] = {}
        for k in KINDS:
            out[f"{k}_s"] = round(self.seconds[k] - earlier.seconds[k], 3)
            out[f"{k}_n"] = self.counts[k] - earlier.counts[k]
        return out


class StepProfile:
    """Accumulates wall seconds per kind; `add` from the stepping thread, `snapshot` from any."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._seconds = dict.fromkeys(KINDS, 0.0)
        self._counts = dict.fromkeys(KINDS, 0)

    def add(self, kind: str, seconds: float, count: int = 1) -> None:
        with self._lock:
            self._seconds[kind] += seconds
            self._counts[kind] += count

    def snapshot(self) -> ProfileSnapshot:
        with self._lock:
            return ProfileSnapshot(dict(self._seconds), dict(self._counts))
