"""Every registered task: layouts are seeded and valid, and the oracle solves it via the CLI (one
seed per task in `make test`, seeds 0-4 in the `make test-all` sweep)."""

from __future__ import annotations

import json

import pytest

from server.cli import main
from sim.catalog import get_entry
from sim.scene import footprint_gap_mm
from sim.tasks import TASKS, get_task, list_tasks

TASK_IDS = sorted(TASKS)


def test_registry_has_at_least_six_pick_and_place_tasks() -> None:
    assert len(list_tasks("pick_place")) >= 6
    for t in list_tasks():
        if t.libero is None:  # target and receiver are catalog names (a bowl is a receiver one can pick up)
            assert get_entry(t.target).graspable and get_entry(t.receiver).is_receiver, t.id
            assert get_entry(t.target).kind == "object" or t.target == "black_bowl", t.id
        else:  # instance names of the BDDL problem: the goal names an item or one of its regions
            assert t.goal_tree is not None
            assert any(t.target == i or t.target.startswith(i + "_") for i in t.items), t.id


@pytest.mark.parametrize("task_id", TASK_IDS)
def test_layouts_are_reproducible_and_do_not_overlap(task_id: str) -> None:
    """As build_scene checks them: table-level footprints (turned rectangles, circles for round
    things) do not overlap; what rests on something else names a support the layout places."""
    task = get_task(task_id)
    for seed in range(5):
        a, b = task.layout(seed), task.layout(seed)
        assert a == b
        assert {p.name for p in a} == set(task.items)
        table = [p for p in a if p.on_table]
        for i, p in enumerate(table):
            for q in table[i + 1:]:
                assert footprint_gap_mm(p, q) >= 0.0, (seed, p, q)
        for p in a:
            if not p.on_table:
                assert p.support in task.items and p.z_mm > 0.0, (seed, p)
    assert task.layout(0) != task.layout(1)


def _oracle_run_succeeds(task_id: str, seed: int, capsys: pytest.CaptureFixture[str]) -> None:
    # The paused clock for every suite, the online ones included (their default is realtime): the
    # oracle answers at once, so it only keeps make test fast; test_realtime_* and the conveyor's
    # realtime test run the other clock.
    assert main(["run", task_id, "--backend", "oracle", "--seed", str(seed), "--clock", "paused", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(out[-1])
    for key in ("task", "seed", "success", "wall_time_s", "sim_time_s", "cycles", "vlm_calls", "failure"):
        assert key in summary
    assert summary["task"] == task_id and summary["seed"] == seed
    assert summary["oracle"] is True and summary["backend"] == "oracle"
    assert summary["success"] is True, f"{task_id} seed {seed}: {summary}"
    assert summary["failure"] is None
    if get_task(task_id).interventions:
        # Scene-shift and prompt-shift tasks must actually have shifted: success counts only then.
        assert summary["interventions"]["triggered"], f"{task_id} seed {seed}: no intervention fired"


# Where the perception-mode oracle is known to fall short on a task, and why (measured with
# bench/oracle_suites.py and read from the event logs; see the issue notes). `strict`: it has
# never succeeded (a success would mean the gap closed: the test then fails so that this list is
# updated); otherwise it succeeds on some seeds.
ORACLE_GAPS: dict[str, tuple[bool, str]] = {
    "reason_category_edible": (False, "8/10 on seeds 0-9 at 640x480 (failing 4 and 9; 2 and 4 "
                                      "of 0-4 at 320x240): the pudding, between a bowl and a mug on the belt, is boxed "
                                      "in two views whose rays disagree and is never located"),
    "reason_exclusion_not_bowl": (False, "3/10 on seeds 0-9 at 640x480 (the porcelain mug met the basket's "
                                         "wall on the way down); 0/4 on seeds 0-3 with the release above the walls: "
                                         "the rim grasp closes on nothing on three, the mug is not let go over the "
                                         "basket on one"),
    "reason_exclusion_not_red": (False, "4/10 on seeds 0-9 at 640x480 with the rim-grasp release above the "
                                        "basket's walls (3/10 before it: the white-yellow mug stalled on the "
                                        "basket's wall); the make-test seed now succeeds"),
}
"""Each of the 30 LIBERO tasks succeeds on its seed here. Known weak seeds, measured with
bench/oracle_suites.py (README, Measurements): the top drawer with the bowl succeeds on 17 of
libero_goal's seeds 0-19 (a grip that slips during the slide out from under the drawer), the
bowl next to the cookie box on 1 seed of 10, the cream cheese in the bowl on some seeds (a finger
still touches the box after the release)."""


def _oracle_case(task_id: str) -> object:
    gap = ORACLE_GAPS.get(task_id)
    if gap is None:
        return task_id
    return pytest.param(task_id, marks=pytest.mark.xfail(strict=gap[0], reason=gap[1]))


@pytest.mark.slow
@pytest.mark.parametrize("task_id", [_oracle_case(t) for t in TASK_IDS])
def test_oracle_run_succeeds_on_one_seed(task_id: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Every task once in `make test`, the seeds spread over 0-4 across tasks (tasks with a known
    oracle gap are expected failures, each with its reason)."""
    _oracle_run_succeeds(task_id, TASK_IDS.index(task_id) % 5, capsys)


def test_the_oracle_gap_list_names_registered_tasks() -> None:
    assert set(ORACLE_GAPS) <= set(TASK_IDS)


@pytest.mark.sweep
@pytest.mark.parametrize("task_id", TASK_IDS)
def test_oracle_run_succeeds_on_seeds_0_to_4(task_id: str, capsys: pytest.CaptureFixture[str]) -> None:
    for seed in range(5):
        _oracle_run_succeeds(task_id, seed, capsys)
