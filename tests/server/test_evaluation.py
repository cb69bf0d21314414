"""Ablation ordering on a fixed seed set with the noisy oracle (privileged state, not a VLM).

Measured with `bench/ablations.py` (50 seeds): full 100 %, no-replan and no-planner lose
episodes to `attempts_exhausted` (three unlucky attempts in a row cannot be rescued by a new
plan), no-verifier rarely loses one (measured facts settle most premature claims first), and
no-monitor does not lower success under this noise model (wrong grasps are caught by the
verifier one step later; the monitor saves motion, not outcomes). The test pins the ordering
full >= every ablation, and strictly for the two that this seed set exercises.
"""

from __future__ import annotations

import pytest

from harness.metrics import time_score
from server.evaluation import ABLATION_CONFIGS, ablation_table

SEEDS = list(range(12))
NOISE = "wrong_target=0.2,premature_done=0.1"


def test_time_score_matches_the_paper_example() -> None:
    assert time_score(66.7, 223.4) == pytest.approx(17.91, abs=0.01)
    assert time_score(50.0, 0.0) == 0.0


def test_every_ablation_configuration_runs_and_is_aggregated() -> None:
    """Each configuration once, on one seed (the ordering over many seeds is the sweep below)."""
    configs = list(ABLATION_CONFIGS)
    table, results = ablation_table([0], configs, NOISE)
    assert [r["config"] for r in results] == configs and all(r["oracle"] for r in results)
    assert set(table) == set(configs)
    for name in configs:
        assert table[name].episodes == 1 and table[name].mean_vlm_calls > 0, (name, table[name])
    assert table["full"].success_pct == 100.0, table["full"]


@pytest.mark.sweep
def test_ablations_do_not_beat_the_full_harness() -> None:
    configs = ["full", "no-replan", "no-planner", "no-verifier", "no-monitor"]
    table, results = ablation_table(SEEDS, configs, NOISE)
    assert all(r["oracle"] for r in results)
    full = table["full"].success_pct
    assert full == 100.0, table["full"]
    for name in configs[1:]:
        assert table[name].success_pct <= full, (name, table[name])
    for name in ("no-replan", "no-planner"):
        assert table[name].success_pct < full, (name, table[name])
        assert table[name].failures.get("attempts_exhausted", 0) >= 1
