"""The scene_shift and prompt_shift suites: registered as data, layouts hold every item an
intervention names, and the base tasks' layouts are unchanged."""

from __future__ import annotations

import pytest

from sim.scene import Placement, build_scene
from sim.tasks import get_task, list_tasks, suites
from sim.tasks.interventions import (
    Block,
    Displace,
    GripperNear,
    InterventionSpec,
    ReplaceInstruction,
    Transport,
    displace,
    gripper_near,
    make_tracker,
    transport,
)
from sim.tasks.layout import sample_layout
from sim.tasks.spec import TaskSpec

ADAPTIVE = [t.id for t in list_tasks("scene_shift") + list_tasks("prompt_shift")]


def test_suites_and_ids() -> None:
    assert {"pick_place", "scene_shift", "prompt_shift"} <= set(suites())
    shift, prompt = list_tasks("scene_shift"), list_tasks("prompt_shift")
    assert len(shift) >= 3 and len(prompt) >= 2
    assert sorted({t.interventions[0].max_count for t in shift}) == [1, 2, 3]
    t = get_task("shift_receiver_ketchup_tray")
    assert t.instruction == "put the ketchup in the wooden tray"
    (iv,) = t.interventions
    assert iv.trigger == transport("ketchup", toward="wooden_tray") and iv.action == displace("wooden_tray")
    assert iv.max_count == 1
    bbq = get_task("shift_target_bbq_sauce_tray").interventions[0]
    assert isinstance(bbq.trigger, GripperNear) and bbq.trigger.obj == "bbq_sauce" and bbq.max_count == 2
    butter = get_task("shift_receiver_butter_bowl").interventions[0]
    assert isinstance(butter.trigger, Transport) and butter.action == displace("black_bowl") and butter.max_count == 3
    p = get_task("prompt_ketchup_basket_to_tray")
    assert p.instruction == "put the ketchup in the basket" and p.second_receiver == "wooden_tray"
    assert p.interventions[0].action == ReplaceInstruction(
        "Change of plan: put the ketchup in the wooden tray instead of in the basket.", "ketchup",
        "wooden_tray", "in")
    assert "interventions" in p.describe() and "replace the instruction" in p.describe()["interventions"][0]  # type: ignore[index]


@pytest.mark.parametrize("task_id", ADAPTIVE)
def test_layouts_hold_every_item_the_interventions_name(task_id: str) -> None:
    task = get_task(task_id)
    assert task.interventions
    for seed in range(10):
        layout = task.layout(seed)
        names = {p.name for p in layout}
        for iv in task.interventions:
            assert iv.items() <= names
            if isinstance(iv.action, ReplaceInstruction):
                assert iv.max_count == 1 and iv.action.target in names and iv.action.receiver in names
            else:
                assert isinstance(iv.action, Displace | Block)
        build_scene(layout, arena=task.arena, initial_joints=task.initial_joints)  # no overlapping footprints
    assert make_tracker(task, 0).counts == (0,) * len(task.interventions)


def test_two_receiver_layouts_put_the_receivers_on_opposite_sides() -> None:
    for seed in range(20):
        layout = {p.name: p for p in get_task("prompt_ketchup_tray_to_plate").layout(seed)}
        assert layout["wooden_tray"].y_mm * layout["plate"].y_mm < 0
        assert abs(layout["ketchup"].y_mm) <= 30.0


def test_base_layouts_are_unchanged() -> None:
    assert get_task("put_ketchup_in_basket").layout(0) == [
        Placement("basket", "basket", 418.9, -207.5, 0.0),
        Placement("ketchup", "ketchup", 342.3, 175.7, 12.4),
        Placement("bbq_sauce", "bbq_sauce", 457.7, 119.3, 1.3),
        Placement("cream_cheese", "cream_cheese", 555.0, 96.5, 4.5),
    ]
    assert get_task("put_red_mug_on_plate").layout(3) == [
        Placement("plate", "plate", 416.6, -161.9, 0.0),
        Placement("red_coffee_mug", "red_coffee_mug", 421.5, 82.2, -2.0),
        Placement("cream_cheese", "cream_cheese", 491.8, 237.3, -6.5),
    ]
    for t in list_tasks("pick_place"):
        assert t.layout(5) == sample_layout(5, t.target, t.receiver, t.distractors)


def test_a_task_must_place_what_its_interventions_name() -> None:
    with pytest.raises(ValueError, match="does not place"):
        TaskSpec("bad", "put the butter in the bowl", "scene_shift", "butter", "black_bowl", "in",
                 interventions=(InterventionSpec(gripper_near("milk"), displace("milk")),))
    with pytest.raises(ValueError, match="max_count"):
        InterventionSpec(gripper_near("milk"), displace("milk"), 0)
    with pytest.raises(ValueError, match="approach_frac"):
        transport("milk", toward="black_bowl", approach_frac=0.0)
