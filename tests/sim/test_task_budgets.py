"""Wall-clock budgets per suite: the paper's online (adaptive) suites use 600 s (appendix F), the
base suites 450 s (the ablation's default setting); an explicit budget in the config wins."""

from __future__ import annotations

import pytest

from harness.config import Budgets, EpisodeConfig
from sim.env import episode_config
from sim.tasks import get_task, list_tasks
from sim.tasks.adaptive import PROMPT_SHIFT, SCENE_SHIFT


@pytest.mark.parametrize("suite", [SCENE_SHIFT, PROMPT_SHIFT])
def test_online_suites_have_a_600_s_budget(suite: str) -> None:
    tasks = list_tasks(suite)
    assert tasks
    for task in tasks:
        assert task.wall_clock_s == 600.0, task.id
        assert episode_config(EpisodeConfig(), task).budgets.wall_clock_s == 600.0, task.id
        assert task.describe()["wall_clock_s"] == 600.0


def test_base_suite_keeps_450_s() -> None:
    for task in list_tasks("pick_place"):
        assert episode_config(EpisodeConfig(), task).budgets.wall_clock_s == 450.0, task.id


def test_an_explicit_budget_wins_and_other_settings_are_kept() -> None:
    task = get_task("shift_receiver_bowl_plate")
    mine = EpisodeConfig(budgets=Budgets(wall_clock_s=30.0, replans=1), schedule="sync")
    assert episode_config(mine, task) == mine
    only_replans = EpisodeConfig.model_validate({"budgets": {"replans": 1}, "schedule": "sync"})
    out = episode_config(only_replans, task)
    assert out.budgets.wall_clock_s == 600.0 and out.budgets.replans == 1 and out.schedule == "sync"
