"""Dynamic Reasoning (the paper's appendix F): conveyor tasks whose target is not named but given
by what it contains, its category or purpose, an exclusion, or where it stood among the others
when the belt started.

Each scene is built so that the reference resolves from the images alone and exactly one rider
satisfies it (`REFERENCES` says why, per task): the other riders are chosen to fail it, and
where the reference is an arrangement ("between the two bowls") the belt keeps the order
(`ConveyorSpec.order`, downstream first) and only jitters places. The belt, its speed and the
receiver beside it are Dynamic Manipulation's (`sim.tasks.dynamic.BELT`).

Task 7 ("the second distinct food item over the entire episode", picked "downstream of the
yellow line") counts in the order the riders pass along the belt, downstream first: one belt at one
speed, nothing overtakes, so that is the order in which they reach any point of it (the yellow line,
the robot's front, the belt's end) and leave it, the same at every moment of the episode and on
every seed (`ConveyorSpec.order` keeps it). Its belt carries the yellow line (`ConveyorSpec.line_mm`:
a visual stripe across the band, in the camera images and in the scene the dashboard draws), placed
upstream of where the target starts on every seed, so the target must be waited for; its success
adds to the placement that the target was grasped off the belt with its centre past the line
(`sim.tasks.grasp_line`, from the belt's record of the hand-off).

The oracle backend reads the target from the task definition, as it does for every task: it
resolves no reference, so its results say nothing about that step (a model must make it). Where
the yellow line lies is a task-definition fact it reads too (like a fixture's yaw); where the
target is relative to it comes from its perception estimate (`sim.oracle.perception.wait_for_line`).
"""

from __future__ import annotations

from dataclasses import replace

from sim.tasks.dynamic import BELT
from sim.tasks.registry import register
from sim.tasks.spec import DYNAMIC_SETTLE_STEPS, ONLINE_WALL_CLOCK_S, TaskSpec

DYNAMIC_REASONING = "dynamic_reasoning"
_SRC = "motormind-paper appendix F, dynamic reasoning task {} ({})"

REFERENCES: dict[str, str] = {}
"""Task id -> why exactly one rider satisfies its instruction."""


SECOND_FOOD_LINE_MM = 275.0
"""Task 7's yellow line along the belt (y = +55 mm, just left of the robot's front): the target's
slot starts at 220 +- 15 mm (`sim.tasks.layout.seed_riders`), 40-70 mm upstream of it."""


def _task(task_id: str, paper_task: int, requirement: str, instruction: str, target: str, distractors: tuple[str, ...],
          why: str, order: tuple[str, ...] = (), line_mm: float | None = None) -> TaskSpec:
    REFERENCES[task_id] = why
    belt = replace(BELT, order=order, line_mm=line_mm) if order or line_mm is not None else BELT
    return TaskSpec(task_id, instruction, DYNAMIC_REASONING, target, "basket", "in", distractors,
                    _SRC.format(paper_task, requirement), ("conveyor", "reference"), wall_clock_s=ONLINE_WALL_CLOCK_S,
                    conveyor=belt, settle_steps=DYNAMIC_SETTLE_STEPS)


DYNAMIC_REASONING_TASKS: tuple[TaskSpec, ...] = (
    _task("reason_contents_liquid", 1, "contents: liquid",
          "pick up the packaged product containing liquid from the conveyor belt and place it in the basket",
          "milk", ("butter", "cookies"), "milk is the one liquid; butter and the cookie box hold solids"),
    _task("reason_category_edible", 2, "category: edible item",
          "pick up the edible item from the conveyor belt and place it in the basket",
          "chocolate_pudding", ("porcelain_mug", "white_bowl"), "the pudding is food; a mug and a bowl are tableware"),
    _task("reason_purpose_beverage", 3, "purpose: beverage",
          "pick up the beverage meant for drinking from the conveyor belt and place it in the basket",
          "orange_juice", ("ketchup", "cream_cheese"), "orange juice is drunk; ketchup and cream cheese are eaten with food"),
    _task("reason_exclusion_not_bowl", 4, "category exclusion: not a bowl",
          "pick up the drinking vessel that is not a bowl from the conveyor belt and place it in the basket",
          "porcelain_mug", ("white_bowl", "red_bowl"), "the one vessel that is not a bowl is the mug"),
    _task("reason_exclusion_not_red", 5, "attribute exclusion: not red",
          "pick up the cup that is not red from the conveyor belt and place it in the basket",
          "white_yellow_mug", ("red_coffee_mug", "ketchup"), "two cups ride, one red; the ketchup is no cup"),
    _task("reason_between_bowls", 6, "initial spatial relation",
          "pick up the object that is between the two bowls in the initial arrangement on the conveyor belt and place it "
          "in the basket", "butter", ("white_bowl", "red_bowl", "ketchup"),
          "the belt starts them in the order ketchup, white bowl, butter, red bowl: only the butter lies between bowls",
          order=("ketchup", "white_bowl", "butter", "red_bowl")),
    _task("reason_second_food_item", 7, "cumulative temporal counting",
          "Select the second distinct food item over the entire episode, then pick it up downstream of the yellow line "
          "and place it in the basket.", "alphabet_soup", ("cookies", "porcelain_mug", "butter"),
          "the riders pass in the order cookies, porcelain mug, alphabet soup, butter (downstream first; one belt, one "
          "speed: nothing overtakes, on every seed). Three are food, the mug is tableware and does not count; each food "
          "is a different item, counted once however long it stays in view, and none comes back (the belt does not "
          "loop). The first food to pass is the cookies, the second the alphabet soup; the butter comes third. So "
          "exactly one rider is the second distinct food item, and neither the second rider (the mug) nor the last "
          "food (the butter) is it",
          order=("cookies", "porcelain_mug", "alphabet_soup", "butter"), line_mm=SECOND_FOOD_LINE_MM),
    _task("reason_seasoning_not_drink", 8, "purpose: seasoning, not drinking",
          "pick up the bottled product used to season food rather than to drink from the conveyor belt and place it in "
          "the basket", "ketchup", ("milk", "orange_juice"), "ketchup seasons; milk and orange juice are drunk"),
    _task("reason_fruit_drink", 9, "contents: fruit drink",
          "pick up the drink made from fruit from the conveyor belt and place it in the basket",
          "orange_juice", ("milk", "chocolate_pudding"), "orange juice is from fruit; milk is not, the pudding is no drink"),
    _task("reason_food_between_cups", 10, "category and initial spatial relation",
          "pick up the food item that is between the two cups in the initial arrangement on the conveyor belt and place "
          "it in the basket", "cookies", ("red_coffee_mug", "porcelain_mug", "alphabet_soup"),
          "the belt starts them in the order alphabet soup, red mug, cookies, porcelain mug: two foods ride, only the "
          "cookies between the cups", order=("alphabet_soup", "red_coffee_mug", "cookies", "porcelain_mug")),
)

for _task_spec in DYNAMIC_REASONING_TASKS:
    register(_task_spec)
