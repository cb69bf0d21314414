"""The evaluation's statistics and its summary arithmetic, against hand-computed values."""

from __future__ import annotations

from typing import Any

import pytest

from harness.metrics import difference_interval, time_score, wilson_interval
from server.evaluation.spec import Configuration, EvalSpec, parse_seeds
from server.evaluation.summary import group, summarize


def test_wilson_interval_hand_computed() -> None:
    # 7/10: centre (0.7 + 1.96^2/20) / (1 + 1.96^2/10) = 0.6445, half-width 0.2477
    low, high = wilson_interval(7, 10)
    assert (round(low, 2), round(high, 2)) == (0.40, 0.89)
    assert low == pytest.approx(0.39678, abs=1e-5) and high == pytest.approx(0.89221, abs=1e-5)
    # 0/10: upper bound z^2/n / (1 + z^2/n) = 0.38415 / 1.38415
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson_interval(10, 10)[0] == pytest.approx(0.72247, abs=1e-5)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_newcombe_difference_matches_his_worked_example() -> None:
    # Newcombe (1998), method 10: 56/70 - 48/80 = 0.2000, 95% interval 0.0524 to 0.3339
    d, low, high = difference_interval(56, 70, 48, 80)
    assert d == pytest.approx(0.2)
    assert (round(low, 4), round(high, 4)) == (0.0524, 0.3339)


def test_time_score_hand_computed() -> None:
    assert time_score(66.7, 223.4) == pytest.approx(17.91, abs=0.005)  # the paper's example
    assert time_score(100.0, 60.0) == pytest.approx(100.0)


def test_seed_ranges() -> None:
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,3,5-7,3") == [0, 3, 5, 6, 7]
    for bad in ("", "a", "5-2", "1,,2", "-1"):
        with pytest.raises(ValueError):
            parse_seeds(bad)


def test_configuration_names_and_bad_specs() -> None:
    assert Configuration().name == "full"
    assert Configuration(ablations=["no-verifier", "no-monitor"], schedule="sync").name == "no-monitor+no-verifier+sync"
    with pytest.raises(ValueError, match="presets"):
        Configuration.preset("no-brain")
    with pytest.raises(ValueError, match="unknown task or suite"):
        EvalSpec(targets=["libero_nowhere"])
    with pytest.raises(ValueError, match="unknown condition"):
        EvalSpec(targets=["libero_goal"], conditions=["rain"])
    with pytest.raises(ValueError, match="must differ"):
        EvalSpec(targets=["libero_goal"], configs=[Configuration(), Configuration(name="full")])


def test_jobs_skip_a_perturbation_of_a_non_libero_task() -> None:
    spec = EvalSpec(targets=["turn_on_the_stove", "put_ketchup_in_basket"], conditions=["base", "lan"], seeds=[0, 1])
    jobs, skipped = spec.jobs()
    assert [s["task"] for s in skipped] == ["put_ketchup_in_basket"] and skipped[0]["condition"] == "lan"
    assert len(jobs) == 3 * 2  # base x 2 tasks + lan x 1 task, 2 seeds each
    assert len({j.key for j in jobs}) == len(jobs)
    control = EvalSpec(targets=["turn_on_the_stove"], conditions=["lan"], control=True)
    assert control.all_conditions() == ["base", "lan"]


def rec(task: str, seed: int, success: bool, wall: float, *, condition: str = "base", config: str = "full",
        suite: str = "libero_goal", taxonomy: str | None = None, assisted: list[str] | None = None,
        outcome: str | None = None) -> dict[str, Any]:
    return {"key": f"{config}/{condition}/{task}/{seed}", "config": config, "condition": condition, "suite": suite,
            "task": task, "seed": seed, "success": success, "wall_time_s": wall, "cycles": 4, "vlm_calls": 10,
            "roles": {"executor": {"calls": 4, "failed": 0, "latency_s": 2.0, "prompt_tokens": 100,
                                   "completion_tokens": 10}},
            "taxonomy": None if success else (taxonomy or "budget"),
            "outcome": outcome or ("success" if success else "failed"), "verifier_disagrees": False,
            "assisted": assisted or [], "crashed": False, "reached": None}


def test_summary_figures_from_records() -> None:
    spec = EvalSpec(targets=["turn_on_the_stove", "put_the_bowl_on_the_plate"], conditions=["base", "lan"],
                    seeds=[0, 1], control=True)
    records = [rec("turn_on_the_stove", 0, True, 10.0), rec("turn_on_the_stove", 1, True, 20.0),
               rec("put_the_bowl_on_the_plate", 0, False, 30.0, taxonomy="grounding"),
               rec("put_the_bowl_on_the_plate", 1, True, 40.0, outcome="recovered"),
               rec("turn_on_the_stove", 0, False, 50.0, condition="lan", taxonomy="false_done"),
               rec("turn_on_the_stove", 1, True, 10.0, condition="lan", assisted=["prompt_change"]),
               rec("put_the_bowl_on_the_plate", 0, True, 20.0, condition="lan"),
               rec("put_the_bowl_on_the_plate", 1, False, 20.0, condition="lan")]
    s = summarize(spec, records, expected=8)
    base = group(s, "condition", config="full", condition="base")
    assert base is not None
    assert (base["episodes"], base["successes"], base["success_rate"]) == (4, 3, 0.75)
    assert base["mean_wall_s"] == 25.0 and base["median_wall_s"] == 25.0
    assert base["time_score"] == pytest.approx(60 * 75.0 / 25.0, abs=1e-3)  # 180 pp/min
    assert base["interval"] == [pytest.approx(wilson_interval(3, 4)[0], abs=1e-6),
                                pytest.approx(wilson_interval(3, 4)[1], abs=1e-6)]
    assert base["outcomes"] == {"success": 2, "recovered": 1, "failed": 1} and base["failures"] == {"grounding": 1}
    assert base["roles"]["executor"]["calls_per_episode"] == 4 and base["roles"]["executor"]["mean_latency_s"] == 0.5
    lan = group(s, "condition", config="full", condition="lan")
    assert lan is not None
    # the assisted episode is flagged and left out of success: 1 of the 3 others
    assert (lan["episodes"], lan["successes"], lan["assisted"], lan["assisted_left_out"]) == (3, 1, 1, 1)
    overall = group(s, "overall", config="full")
    assert overall is not None and (overall["episodes"], overall["successes"]) == (7, 4)
    task = group(s, "task", config="full", condition="base", task="turn_on_the_stove")
    assert task is not None and task["success_rate"] == 1.0
    diff = next(c for c in s["control"] if c["condition"] == "lan" and c["suite"] == "all")
    d, low, high = difference_interval(1, 3, 3, 4)
    assert diff["difference"] == pytest.approx(d, abs=1e-6) and diff["interval"] == [pytest.approx(low, abs=1e-6),
                                                                                   pytest.approx(high, abs=1e-6)]
    assert s["complete"] and s["oracle"] and "ORACLE" in s["backend_label"]
    counted_in = summarize(spec.model_copy(update={"include_assisted": True}), records)
    lan_all = group(counted_in, "condition", config="full", condition="lan")
    assert lan_all is not None and (lan_all["episodes"], lan_all["successes"]) == (4, 2)


def test_a_partial_budget_survives_the_json_round_trip() -> None:
    """Only the budgets given cross to the worker: the task's own wall-clock budget stays in force."""
    from harness.config import Budgets
    from server.evaluation.episode import episode_config

    spec = EvalSpec(targets=["shift_receiver_ketchup_tray"], budgets=Budgets(attempts_per_subgoal=5))
    again = EvalSpec.model_validate(spec.model_dump(mode="json"))
    assert again.budgets is not None and again.budgets.model_fields_set == {"attempts_per_subgoal"}
    jobs, _ = again.jobs()
    config = episode_config(again, jobs[0])
    assert config.budgets.attempts_per_subgoal == 5
    assert "wall_clock_s" not in config.budgets.model_fields_set
