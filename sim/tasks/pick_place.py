"""Pick-and-place tasks modelled on LIBERO Object and Goal (see shared/reference/libero-bddl)."""

from __future__ import annotations

from sim.tasks.registry import register
from sim.tasks.spec import TaskSpec

_OBJ = "libero_object/pick_up_the_{}_and_place_it_in_the_basket.bddl"

PICK_PLACE_TASKS: tuple[TaskSpec, ...] = (
    TaskSpec("put_ketchup_in_basket", "put the ketchup in the basket", "pick_place", "ketchup", "basket", "in",
             ("bbq_sauce", "cream_cheese"), _OBJ.format("ketchup")),
    TaskSpec("put_butter_in_basket", "put the butter in the basket", "pick_place", "butter", "basket", "in",
             ("milk", "alphabet_soup"), _OBJ.format("butter")),
    TaskSpec("put_alphabet_soup_in_basket", "put the alphabet soup in the basket", "pick_place", "alphabet_soup",
             "basket", "in", ("ketchup", "salad_dressing"), _OBJ.format("alphabet_soup")),
    TaskSpec("put_cream_cheese_in_bowl", "put the cream cheese in the bowl", "pick_place", "cream_cheese", "black_bowl",
             "in", ("butter",), "libero_goal/put_the_cream_cheese_in_the_bowl.bddl"),
    TaskSpec("put_chocolate_pudding_in_bowl", "put the chocolate pudding in the bowl", "pick_place",
             "chocolate_pudding", "black_bowl", "in", ("milk",), "libero_object/pick_up_the_chocolate_pudding_and_place_it_in_the_basket.bddl"),
    TaskSpec("put_red_mug_on_plate", "put the red mug on the plate", "pick_place", "red_coffee_mug", "plate", "on",
             ("cream_cheese",), "libero_goal/put_the_bowl_on_the_plate.bddl"),
    TaskSpec("put_bbq_sauce_in_wooden_tray", "put the bbq sauce in the wooden tray", "pick_place", "bbq_sauce",
             "wooden_tray", "in", ("alphabet_soup",), _OBJ.format("bbq_sauce")),
    TaskSpec("put_milk_in_basket", "put the milk in the basket", "pick_place", "milk", "basket", "in",
             ("butter", "chocolate_pudding"), _OBJ.format("milk")),
)

for _task in PICK_PLACE_TASKS:
    register(_task)
