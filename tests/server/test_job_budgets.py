"""A job that sets some budgets keeps the task's own wall-clock budget for the ones it leaves out."""

from __future__ import annotations

from pathlib import Path

from harness.config import Budgets, EpisodeConfig
from sim.env import episode_config
from sim.tasks import get_task
from tests.server.live import live_server


def test_partial_budgets_are_stored_as_given_and_the_online_budget_survives(tmp_path: Path) -> None:
    with live_server(tmp_path, max_concurrency=0) as live:  # the job queues; nothing runs
        job = live.submit({"tasks": ["shift_receiver_bowl_plate"], "seeds": [0], "budgets": {"replans": 1}})
        row = live.service.store.get_job(job["id"])
        assert row is not None
        assert row.spec["budgets"] == {"replans": 1}
    # What the worker builds from that spec: the unset wall-clock budget is the task's 600 s.
    config = episode_config(EpisodeConfig(budgets=Budgets(**row.spec["budgets"])), get_task("shift_receiver_bowl_plate"))
    assert config.budgets.wall_clock_s == 600.0 and config.budgets.replans == 1
