"""Dynamic Manipulation (the paper's appendix F): pick a named target off a single-pass conveyor
and put it in a receiver beside the belt.

The belt (`sim.conveyor`) runs across the table in front of the robot, from its left (+y) to its
right, at the paper's 1.5 mm/s; the target and two distractors ride it, in an order and at
places that follow from the seed (`sim.tasks.layout.seed_riders`), the receiver stands on the
robot's side of the belt. A target that is not grasped is carried off the belt's end and does not
come back. Where an instruction names a colour, the scene holds that variant beside the plain one
(the benchmark-world issue's LIBERO-PRO looks; green ketchup is ours, LIBERO-PRO has none), so the
colour is what tells them apart.

Online suite: the 600 s budget, the realtime clock unless told otherwise, 32 settling steps
(appendix F, "Episode setup and budget"; its additional 20,000-step horizon is not modelled: the
wall-clock budget ends an episode first).
"""

from __future__ import annotations

from sim.catalog import named_variant
from sim.conveyor import ConveyorSpec
from sim.libero_assets import ObjectLook
from sim.perturb.variants import OBJECT_VARIANTS, TINT_GREEN
from sim.tasks.registry import register
from sim.tasks.spec import DYNAMIC_SETTLE_STEPS, ONLINE_WALL_CLOCK_S, TaskSpec

DYNAMIC_MANIPULATION = "dynamic_manipulation"
BELT = ConveyorSpec(start_xy_mm=(500.0, 330.0), heading_deg=-90.0, length_mm=660.0, width_mm=150.0, speed_mm_s=1.5)
"""x = 500 mm, from y = +330 to -330 mm: the middle 520 mm within the arm's reach pointing down."""
_SRC = "motormind-paper appendix F, dynamic manipulation task {}"

_red_basket = OBJECT_VARIANTS["red_basket"]
RED_BASKET = named_variant("red_basket", _red_basket.model, _red_basket.look,  # type: ignore[arg-type]
                           "a basket woven in red").name
GREEN_KETCHUP = named_variant("green_ketchup", "ketchup", ObjectLook("green_ketchup", 1.0, TINT_GREEN, False, ()),
                              "a ketchup bottle with a green label").name


def _task(task_id: str, instruction: str, target: str, receiver: str, distractors: tuple[str, ...], paper_task: int,
          relation: str = "in", second_receiver: str | None = None) -> TaskSpec:
    return TaskSpec(task_id, instruction, DYNAMIC_MANIPULATION, target, receiver, relation, distractors,  # type: ignore[arg-type]
                    _SRC.format(paper_task), ("conveyor",), wall_clock_s=ONLINE_WALL_CLOCK_S, conveyor=BELT,
                    second_receiver=second_receiver, settle_steps=DYNAMIC_SETTLE_STEPS)


DYNAMIC_MANIPULATION_TASKS: tuple[TaskSpec, ...] = (
    _task("conveyor_red_mug_basket", "pick up the red mug from the conveyor belt and place it in the basket",
          "red_coffee_mug", "basket", ("white_yellow_mug", "cream_cheese"), 1),
    _task("conveyor_alphabet_soup_basket", "pick up the alphabet soup from the conveyor belt and place it in the basket",
          "alphabet_soup", "basket", ("tomato_sauce", "butter"), 2),
    _task("conveyor_ketchup_red_basket", "pick up the ketchup from the conveyor belt and place it in the red basket",
          "ketchup", RED_BASKET, ("milk", "chocolate_pudding"), 3, second_receiver="basket"),
    _task("conveyor_cream_cheese_tray",
          "pick up the blue-and-white cream cheese box from the conveyor belt and place it in the wooden tray",
          "cream_cheese", "wooden_tray", ("butter", "alphabet_soup"), 4),
    _task("conveyor_green_ketchup_basket", "pick up the green ketchup from the conveyor belt and place it in the basket",
          GREEN_KETCHUP, "basket", ("ketchup", "bbq_sauce"), 5),
)

for _task_spec in DYNAMIC_MANIPULATION_TASKS:
    register(_task_spec)
