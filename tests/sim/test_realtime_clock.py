"""The realtime clock accumulates wall time (paper appendix F): one 50 ms control step per 0.05 s
of wall time, owed steps run after a stall (in bounded bursts), and the lag is recorded.

The stepping loop is stalled deterministically by a control hook that sleeps once.
"""

from __future__ import annotations

import threading
import time

import pytest

from harness.config import Budgets, EpisodeConfig
from sim.armsim import CONTROL_DT, ArmSim
from sim.clock import MAX_BURST_STEPS, RealtimeClock
from sim.env import TaskEnv
from sim.oracle.noise import OracleNoise
from sim.robot import SimRobot
from sim.tasks import get_task
from tests.waiting import wait_until

SCENE = [("butter", "butter", 420, 150, 0)]



class StallOnce:
    """A control hook that blocks the stepping thread for `seconds` at its first tick at or after
    sim time `at_s` (armed when `at_s` is None: at its first tick), recording where it stalled."""

    def __init__(self, seconds: float, at_s: float | None = None) -> None:
        self.seconds, self.at_s = seconds, at_s
        self.stalling = threading.Event()
        self.stalled_at_sim: float | None = None

    def __call__(self, sim: ArmSim) -> None:
        t = float(sim.data.time)
        if self.stalled_at_sim is None and (self.at_s is None or t >= self.at_s):
            self.stalled_at_sim = t
            self.stalling.set()
            time.sleep(self.seconds)


def test_a_stalled_loop_catches_up_with_wall_time() -> None:
    with SimRobot(SCENE, clock="realtime") as r:
        w0, s0 = time.monotonic(), r.sim_time()
        stall = StallOnce(0.6)
        r.add_control_hook(stall)
        assert stall.stalling.wait(5)
        time.sleep(1.2)  # well after the stall ended
        lag = (time.monotonic() - w0) - (r.sim_time() - s0)
        assert -CONTROL_DT <= lag < 0.15, f"sim time is {lag:.2f} s behind wall time after a 0.6 s stall"
        stats = r.clock_stats()
        assert stats is not None and stats.max_backlog_s >= 0.55 and abs(stats.lag_s) < 0.15, stats


def test_a_catch_up_burst_is_bounded_so_callers_are_served() -> None:
    """After a 1 s stall (20 owed steps) a call queued during the stall runs after at most one
    burst of MAX_BURST_STEPS steps, not after the whole backlog."""
    with SimRobot(SCENE, clock="realtime") as r:
        stall = StallOnce(1.0)
        r.add_control_hook(stall)
        assert stall.stalling.wait(5)
        served_at = r.run_on_sim_thread(lambda sim: float(sim.data.time))  # queued while the thread sleeps
        assert stall.stalled_at_sim is not None
        assert served_at - stall.stalled_at_sim <= MAX_BURST_STEPS * CONTROL_DT + 1e-6
        assert round(1.0 / CONTROL_DT) > MAX_BURST_STEPS
        assert wait_until(lambda: abs(r.clock_stats().lag_s) < 0.15, timeout=5)  # type: ignore[union-attr]


def test_clock_arithmetic() -> None:
    now = [100.0]
    c = RealtimeClock(now=lambda: now[0])
    c.start(sim_t=2.0)
    assert c.owed(2.0) == 0 and c.until_due_s(2.0) == pytest.approx(CONTROL_DT)
    now[0] += 0.6
    assert c.owed(2.0) == 12 and c.burst(2.0) == MAX_BURST_STEPS and c.until_due_s(2.0) == 0.0
    assert c.stats(2.0).max_backlog_s == pytest.approx(0.6)
    assert c.owed(2.0 + MAX_BURST_STEPS * CONTROL_DT) == 12 - MAX_BURST_STEPS  # carried over
    assert c.stats(2.6).lag_s == pytest.approx(0.0, abs=1e-9)
    c.reset_stats(2.6)
    assert c.stats(2.6).max_backlog_s == pytest.approx(0.0, abs=1e-9)


def test_an_episode_records_how_far_the_simulation_fell_behind() -> None:
    with TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=0, clock="realtime") as env:
        env.robot.add_control_hook(StallOnce(1.0, at_s=env.robot.sim_time() + 1.0))
        summary = env.run_episode(EpisodeConfig(budgets=Budgets(wall_clock_s=3.0)),
                                  backend=env.oracle(OracleNoise(latency_ms=120)))
    assert summary["max_backlog_s"] >= 0.9, summary
    assert summary["clock_lag_s"] < 0.5, summary  # caught up again after the 1 s stall
    with TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=0, clock="paused") as env:
        paused = env.run_episode(EpisodeConfig(budgets=Budgets(wall_clock_s=0.5)))
    assert paused["clock_lag_s"] is None and paused["max_backlog_s"] is None
    assert paused["wall_clock_budget_s"] == 0.5
