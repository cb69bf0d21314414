"""RealtimeClock: the dynamic protocol's clock (paper appendix F).

Physics owes one control step (50 ms) for each accumulated 0.05 s of wall time since the clock
started, thinking time included: a stepping thread that was held up (a slow render, a hook, a
loaded machine) owes the steps it missed and runs them afterwards, never drops them. It runs
them in bursts of at most `MAX_BURST_STEPS` so that calls waiting for the thread are served
between bursts; the rest carries over to the next burst.

The clock keeps the accounting only (it never steps physics): `owed`/`burst` say how many steps
are due, `pace` sleeps until the next step is due (a running motion keeps the wall-clock
schedule), and `stats` reports the lag (wall time minus sim time since the start: how far the
simulation is behind) and the largest backlog seen since `start` or `reset_stats`.
Stepping-thread only, except `stats`, which any thread may call.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from sim.armsim import CONTROL_DT

MAX_BURST_STEPS = 10  # 0.5 s of sim time, a few ms of compute, between chances to serve calls


@dataclass(frozen=True)
class ClockStats:
    """`lag_s`: wall time minus sim time elapsed since the clock started (positive: the simulation
    is behind by that much; on schedule it stays under one control step). `max_backlog_s`: the
    largest lag seen since the start or the last `reset_stats`."""

    lag_s: float
    max_backlog_s: float


class RealtimeClock:
    """One control step owed per `dt` of wall time (see the module docstring)."""

    def __init__(self, dt: float = CONTROL_DT, max_burst: int = MAX_BURST_STEPS,
                 now: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> None:
        if not dt > 0 or max_burst < 1:
            raise ValueError(f"dt must be > 0 and max_burst >= 1, not {dt!r} and {max_burst!r}")
        self.dt, self.max_burst = dt, max_burst
        self._now, self._sleep = now, sleep
        self._wall0 = now()
        self._sim0 = 0.0
        self._max_backlog = 0.0

    def start(self, sim_t: float) -> None:
        """Sim time `sim_t` corresponds to wall time now."""
        self._wall0, self._sim0, self._max_backlog = self._now(), sim_t, 0.0

    def lag_s(self, sim_t: float) -> float:
        return (self._now() - self._wall0) - (sim_t - self._sim0)

    def _note(self, sim_t: float) -> float:
        lag = self.lag_s(sim_t)
        self._max_backlog = max(self._max_backlog, lag)
        return lag

    def owed(self, sim_t: float) -> int:
        """Control steps due now (each accumulated `dt` of wall time the sim has not run)."""
        return max(0, math.floor(self._note(sim_t) / self.dt + 1e-9))

    def burst(self, sim_t: float) -> int:
        """How many owed steps to run now: all of them, at most `max_burst` (the rest carries over)."""
        return min(self.owed(sim_t), self.max_burst)

    def until_due_s(self, sim_t: float) -> float:
        """Wall seconds until the next step is due (0 when one is owed)."""
        return max(0.0, self.dt - self.lag_s(sim_t))

    def pace(self, sim_t: float) -> None:
        """Before a motion's control step: wait until that step is due (no wait when behind)."""
        wait = self.dt - self._note(sim_t)
        if wait > 0:
            self._sleep(wait)

    def reset_stats(self, sim_t: float) -> None:
        """Start a new record of the largest backlog (e.g. at an episode's start)."""
        self._max_backlog = max(0.0, self.lag_s(sim_t))

    def stats(self, sim_t: float) -> ClockStats:
        lag = self.lag_s(sim_t)
        return ClockStats(lag_s=lag, max_backlog_s=max(self._max_backlog, lag))
