"""Dynamic Reasoning's scenes (sim.tasks.dynamic_reasoning): the paper's tasks on the belt, each
with the reason exactly one rider fits its reference, and the arrangements the spatial references
need kept on every seed."""

from __future__ import annotations

import pytest

from sim.catalog import get_entry
from sim.tasks import get_task, list_tasks
from sim.tasks.dynamic_reasoning import DYNAMIC_REASONING, REFERENCES


def test_the_papers_tasks_are_registered_as_online_conveyor_tasks_with_their_reasons() -> None:
    tasks = list_tasks(DYNAMIC_REASONING)
    numbers = sorted(int(t.source.split("task ")[1].split(" ")[0]) for t in tasks)
    assert numbers == [1, 2, 3, 4, 5, 6, 8, 9, 10]  # task 7 (the yellow line) is not here yet
    for t in tasks:
        assert t.conveyor is not None and t.clock == "realtime" and t.wall_clock_s == 600.0 and t.settle_steps == 32
        assert REFERENCES[t.id] and t.receiver == "basket"
        assert t.target not in t.instruction.replace(" ", "_")  # the target is referred to, never named
        assert get_entry(t.target).graspable


def _along(task_id: str, seed: int) -> list[str]:
    """The riders' names in belt order, downstream first, where the seed starts them."""
    belt = get_task(task_id).belt(seed)
    assert belt is not None
    return [r.name for r in sorted(belt.riders, key=lambda r: -r.start_mm)]


@pytest.mark.parametrize(("task_id", "pair"), [("reason_between_bowls", {"white_bowl", "red_bowl"}),
                                               ("reason_food_between_cups", {"red_coffee_mug", "porcelain_mug"})])
def test_a_spatial_reference_holds_on_every_seed_and_only_for_the_target(task_id: str, pair: set[str]) -> None:
    task = get_task(task_id)
    for seed in range(10):
        order = _along(task_id, seed)
        ends = sorted(order.index(n) for n in pair)
        between = order[ends[0] + 1:ends[1]]
        assert between == [task.target], (seed, order)
        layout = {p.name: p for p in task.layout(seed)}
        ys = [layout[n].y_mm for n in order]
        assert ys == sorted(ys), (seed, ys)  # downstream first: the belt runs towards -y


def test_unordered_reference_scenes_still_vary_with_the_seed() -> None:
    orders = {tuple(_along("reason_contents_liquid", seed)) for seed in range(10)}
    assert len(orders) > 1
