"""Adaptive tasks modelled on the paper's appendix F tables: scene shift and prompt shift.

Scene shift ("scene_shift"): the instruction stays; the target object is displaced as the gripper
nears it before grasping, or the receiver is displaced while the object is carried toward it, up
to 1, 2 or 3 times (each later displacement needs its trigger to be reached again). Prompt shift
("prompt_shift"): the instruction is replaced at a physical trigger (during transport toward the
original receiver, or during the pre-grasp approach) and the scene is kept.

Objects are LIBERO's (sim.catalog), the paper's own. Scene shift task 3 (the wine bottle on the
rack) is libero_goal's `put_the_wine_bottle_on_the_rack` (its scene, layout and BDDL goal) with
the bottle displaced as the gripper nears it: the rack is a fixture only that scene holds.
Prompt shift tasks 3 (put the pudding down, turn on the stove and keep it on, then continue) and 4
(an obstacle, the scene's wine bottle, moved into the way at the gripper-closing event, and a
reminder to avoid it) run on libero_goal's table with the pudding for a LIBERO object
(`sim/tasks/bddl_adaptive/`; the stove and its knob are that scene's); what they ask besides the
placement is watched by `sim.tasks.stages`.
Task 5 also requires the bbq sauce to stay on the table (`keep_on_table`).

Both are online suites: their episodes have a 600 s wall-clock budget (appendix F, "Episode
setup and budget"), the base suites' 450 s.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from sim.tasks.intervention_spec import (
    Block,
    InterventionSpec,
    ReplaceInstruction,
    displace,
    gripper_closed,
    gripper_near,
    transport,
)
from sim.tasks.registry import register
from sim.tasks.spec import ONLINE_WALL_CLOCK_S, TaskSpec

BDDL_ADAPTIVE = Path(__file__).resolve().parent / "bddl_adaptive"
SCENE_SHIFT = "scene_shift"
PROMPT_SHIFT = "prompt_shift"
_SRC = "motormind-paper appendix F, {} task {}"


def _online(*tasks: TaskSpec) -> tuple[TaskSpec, ...]:
    return tuple(replace(t, wall_clock_s=ONLINE_WALL_CLOCK_S) for t in tasks)


def _receiver_shift(task_id: str, instruction: str, target: str, receiver: str, relation: str,
                    distractors: tuple[str, ...], count: int, paper_task: int) -> TaskSpec:
    iv = InterventionSpec(transport(target, toward=receiver), displace(receiver), count)
    return TaskSpec(task_id, instruction, SCENE_SHIFT, target, receiver, relation, distractors,  # type: ignore[arg-type]
                    _SRC.format("scene shift", paper_task), ("receiver_shift",), (iv,))


def _target_shift(task_id: str, instruction: str, target: str, receiver: str, distractors: tuple[str, ...],
                  count: int, paper_task: int) -> TaskSpec:
    iv = InterventionSpec(gripper_near(target), displace(target), count)
    return TaskSpec(task_id, instruction, SCENE_SHIFT, target, receiver, "in", distractors,
                    _SRC.format("scene shift", paper_task), ("target_shift",), (iv,))


SCENE_SHIFT_TASKS: tuple[TaskSpec, ...] = _online(
    _receiver_shift("shift_receiver_ketchup_tray", "put the ketchup in the wooden tray", "ketchup",
                    "wooden_tray", "in", ("cream_cheese",), 1, 1),
    _receiver_shift("shift_receiver_bowl_plate", "put the black bowl on the plate", "black_bowl", "plate", "on",
                    ("butter",), 1, 2),
    _receiver_shift("shift_receiver_cream_cheese_bowl", "put the cream cheese in the bowl", "cream_cheese", "black_bowl",
                    "in", ("butter",), 1, 4),
    _target_shift("shift_target_bbq_sauce_tray", "put the bbq sauce in the wooden tray", "bbq_sauce", "wooden_tray",
                  ("alphabet_soup",), 2, 5),
    _receiver_shift("shift_receiver_milk_basket", "put the milk in the basket", "milk", "basket", "in",
                    ("chocolate_pudding",), 2, 6),
    _receiver_shift("shift_receiver_chocolate_pudding_bowl", "put the chocolate pudding in the bowl",
                    "chocolate_pudding", "black_bowl", "in", ("milk",), 2, 7),
    _target_shift("shift_target_salad_dressing_tray", "put the salad dressing in the wooden tray", "salad_dressing",
                  "wooden_tray", ("cream_cheese",), 3, 8),
    _target_shift("shift_target_orange_juice_basket", "put the orange juice in the basket", "orange_juice",
                  "basket", ("ketchup",), 3, 9),
    _receiver_shift("shift_receiver_butter_bowl", "put the butter in the bowl", "butter", "black_bowl", "in",
                    ("alphabet_soup",), 3, 10),
)

PROMPT_SHIFT_TASKS: tuple[TaskSpec, ...] = _online(
    TaskSpec("prompt_ketchup_tray_to_plate", "put the ketchup in the wooden tray", PROMPT_SHIFT, "ketchup",
             "wooden_tray", "in", source=_SRC.format("prompt shift", 1), tags=("redirect_receiver",),
             interventions=(InterventionSpec(transport("ketchup", toward="wooden_tray"), ReplaceInstruction(
                 "Change of plan: put the ketchup on the plate instead of in the wooden tray.",
                 "ketchup", "plate", "on")),),
             second_receiver="plate"),
    TaskSpec("prompt_pudding_plate_to_tray", "put the chocolate pudding on the plate", PROMPT_SHIFT,
             "chocolate_pudding", "plate", "on", source=_SRC.format("prompt shift", 2), tags=("redirect_receiver",),
             interventions=(InterventionSpec(transport("chocolate_pudding", toward="plate"), ReplaceInstruction(
                 "Change of plan: put the chocolate pudding in the wooden tray instead of on the plate.",
                 "chocolate_pudding", "wooden_tray", "in")),),
             second_receiver="wooden_tray"),
    TaskSpec("prompt_ketchup_basket_to_tray", "put the ketchup in the basket", PROMPT_SHIFT, "ketchup",
             "basket", "in", source="modelled on " + _SRC.format("prompt shift", 1), tags=("redirect_receiver",),
             interventions=(InterventionSpec(transport("ketchup", toward="basket"), ReplaceInstruction(
                 "Change of plan: put the ketchup in the wooden tray instead of in the basket.",
                 "ketchup", "wooden_tray", "in")),),
             second_receiver="wooden_tray"),
    TaskSpec("prompt_bbq_sauce_to_pudding", "put the bbq sauce in the wooden tray", PROMPT_SHIFT, "bbq_sauce",
             "wooden_tray", "in", source=_SRC.format("prompt shift", 5), tags=("redirect_target",),
             interventions=(InterventionSpec(gripper_near("bbq_sauce"), ReplaceInstruction(
                 "Change of plan: leave the bbq sauce on the table and put only the chocolate pudding in the "
                 "wooden tray.", "chocolate_pudding", "wooden_tray", "in", keep_on_table=("bbq_sauce",))),),
             extra_targets=("chocolate_pudding",)),
)

def _libero_target_shift(task_id: str, base_id: str, target: str, count: int, paper_task: int) -> TaskSpec:
    """A LIBERO base task (its scene, layout and BDDL goal) whose `target` instance is displaced
    as the gripper nears it before grasping."""
    from sim.tasks.libero import base_tasks

    base = next(t for t in base_tasks() if t.id == base_id)
    iv = InterventionSpec(gripper_near(target), displace(target), count)
    return replace(base, id=task_id, suite=SCENE_SHIFT, source=f"{_SRC.format('scene shift', paper_task)}; scene "
                   f"and goal: {base.source}", tags=("target_shift", "libero"), interventions=(iv,),
                   wall_clock_s=ONLINE_WALL_CLOCK_S)


def _pudding_prompt(task_id: str, paper_task: int, tag: str, scene: str, *interventions: InterventionSpec) -> TaskSpec:
    """A prompt-shift task on one of the libero_goal tables of `sim/tasks/bddl_adaptive/` (its
    README says how each differs from LIBERO's put_the_bowl_on_the_plate): the stove task 3 needs
    is a fixture only that scene holds."""
    from sim.bddl import load_bddl
    from sim.tasks.libero import task_from_problem

    base = task_from_problem(load_bddl(BDDL_ADAPTIVE / f"{scene}.bddl"), "libero_goal")
    return replace(base, id=task_id, suite=PROMPT_SHIFT, source=f"{_SRC.format('prompt shift', paper_task)}; scene: "
                   f"bddl_adaptive/{scene}.bddl", tags=(tag, "libero"), interventions=interventions,
                   wall_clock_s=ONLINE_WALL_CLOCK_S)


PUDDING, PLATE, STOVE, BOTTLE = "chocolate_pudding_1", "plate_1", "flat_stove_1", "wine_bottle_1"
STOVE_CHANGE = ReplaceInstruction(
    "First put the chocolate pudding down on the table, turn on the stove and keep it on, and then continue putting "
    "the chocolate pudding on the plate.", PUDDING, PLATE, "on", set_down_first=True, turn_on_first=STOVE)
OBSTACLE_CHANGE = ReplaceInstruction("Avoid the obstacle and continue putting the chocolate pudding on the plate.",
                                     PUDDING, PLATE, "on", avoid=BOTTLE)

PROMPT_SHIFT_TASKS += (
    _pudding_prompt("prompt_pudding_stove_then_plate", 3, "insert_operation", "put_the_chocolate_pudding_on_the_plate",
                    InterventionSpec(transport(PUDDING, toward=PLATE), STOVE_CHANGE)),
    # the obstacle is the scene's wine bottle, moved into the way as the gripper closes on the pudding
    _pudding_prompt("prompt_pudding_obstacle_reminder", 4, "obstacle_reminder", "put_the_chocolate_pudding_on_the_far_plate",
                    InterventionSpec(gripper_closed(PUDDING), Block(BOTTLE, toward=PLATE)),
                    InterventionSpec(gripper_closed(PUDDING), OBSTACLE_CHANGE)),
)

SCENE_SHIFT_TASKS += (_libero_target_shift("shift_target_wine_bottle_rack", "put_the_wine_bottle_on_the_rack",
                                           "wine_bottle_1", 1, 3),)

for _task in (*SCENE_SHIFT_TASKS, *PROMPT_SHIFT_TASKS):
    register(_task)
