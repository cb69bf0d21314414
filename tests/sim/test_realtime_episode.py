"""The dynamic protocol's realtime clock: physics keeps pace with wall time while models think."""

from __future__ import annotations

import time

import pytest

from harness.config import Budgets, EpisodeConfig
from sim.env import TaskEnv
from sim.oracle.noise import OracleNoise
from sim.tasks import get_task


def test_realtime_clock_keeps_the_world_running_while_the_model_thinks() -> None:
    """The first seconds of a realtime episode (a wall-clock budget ends it): the sim clock follows
    the wall clock, thinking time included."""
    with TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=0, clock="realtime") as env:
        summary = env.run_episode(EpisodeConfig(budgets=Budgets(wall_clock_s=3.0)),
                                  backend=env.oracle(OracleNoise(latency_ms=120)))
    assert summary["failure"] == "wall_clock_budget" and summary["cycles"] >= 1, summary
    assert summary["sim_time_s"] >= 0.8 * summary["wall_time_s"]


@pytest.mark.sweep
def test_a_realtime_episode_succeeds() -> None:
    with TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=0, clock="realtime") as env:
        summary = env.run_episode(EpisodeConfig(), backend=env.oracle(OracleNoise(latency_ms=120)))
    assert summary["success"], summary
    # With the paused clock an oracle episode takes ~17 s of sim time in ~1 s of wall time; in
    # realtime the sim clock follows the wall clock, thinking time included.
    assert summary["sim_time_s"] >= 0.8 * summary["wall_time_s"]


def test_paused_clock_freezes_the_world_while_the_model_thinks() -> None:
    with TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=0, clock="paused") as env:
        before = env.robot.sim_time()
        env.robot.observe()
        time.sleep(0.3)
        assert env.robot.sim_time() == before
