"""Dynamic Reasoning's scenes (sim.tasks.dynamic_reasoning): the paper's tasks on the belt, each
with the reason exactly one rider fits its reference, and the arrangements the spatial references
need kept on every seed; task 7's yellow line (in the scene, in the predicate, in the oracle's
wait). The oracle solving every task once is tests/sim/test_tasks.py's."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL)
from harness.actions import Proposal
from harness.roles.inputs import ExecutorInput, TargetView
from harness.roles.subgoal import Subgoal
from harness.safety import SafetyEnvelope
from harness.state import RobotState
from sim.catalog import get_entry
from sim.conveyor import LINE_RGBA, LINE_WIDTH_MM, Conveyor, ConveyorSpec, Rider
from sim.env import TaskEnv
from sim.oracle import perception
from sim.scene_stream import describe
from sim.tasks import get_task, list_tasks
from sim.tasks.dynamic import BELT
from sim.tasks.dynamic_reasoning import DYNAMIC_REASONING, REFERENCES, SECOND_FOOD_LINE_MM
from sim.tasks.grasp_line import with_grasp_line
from sim.tasks.judge import GoalCheck

SECOND_FOOD = "reason_second_food_item"


def test_the_papers_tasks_are_registered_as_online_conveyor_tasks_with_their_reasons() -> None:
    tasks = list_tasks(DYNAMIC_REASONING)
    numbers = sorted(int(t.source.split("task ")[1].split(" ")[0]) for t in tasks)
    assert numbers == list(range(1, 11))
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


# ---- task 7: the second distinct food item, picked downstream of the yellow line ----------------
FOODS = {"cookies", "alphabet_soup", "butter"}


def test_the_second_distinct_food_item_is_the_target_on_every_seed_and_starts_upstream_of_the_line() -> None:
    task = get_task(SECOND_FOOD)
    assert task.instruction == ("Select the second distinct food item over the entire episode, then pick it up "
                                "downstream of the yellow line and place it in the basket.")  # the paper's words
    assert all(get_entry(n).graspable for n in task.items if n != task.receiver)
    for seed in range(10):
        order = _along(SECOND_FOOD, seed)  # the order the riders pass any point of the belt, downstream first
        foods = [n for n in order if n in FOODS]
        assert len(foods) == len(set(foods)) == 3 and foods[1] == task.target, (seed, order)
        # neither the second rider nor the last food is it
        assert order[1] not in FOODS and order[-1] in FOODS and order[-1] != task.target
        belt = task.belt(seed)
        assert belt is not None and belt.line_mm == SECOND_FOOD_LINE_MM
        target, first = belt.rider(task.target), belt.rider(foods[0])
        assert target is not None and target.start_mm < belt.line_mm - 30.0, seed  # it must be waited for
        assert first is not None and first.start_mm > belt.line_mm, seed  # the first food starts past the line


def test_only_task_7_has_a_line_and_it_must_lie_on_the_belt() -> None:
    assert [t.id for t in list_tasks() if t.conveyor is not None and t.conveyor.line_mm is not None] == [SECOND_FOOD]
    for bad in (0.0, -5.0, BELT.length_mm, BELT.length_mm + 1.0):
        with pytest.raises(ValueError, match="yellow line must lie on the belt"):
            ConveyorSpec((500.0, 330.0), -90.0, BELT.length_mm, line_mm=bad)


def test_the_yellow_line_is_in_the_scene_across_the_belt_where_the_task_puts_it() -> None:
    task = get_task(SECOND_FOOD)
    with TaskEnv(task, 0) as env:
        sim_ = env.robot._sim  # noqa: SLF001  (the simulator's model: what the test checks)
        m = sim_.model
        g = m.geom("conveyor_line").id
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 and m.geom_bodyid[g] == 0  # drawn, not touched
        x, y = BELT.point_mm(SECOND_FOOD_LINE_MM)
        assert m.geom_pos[g][:2] * 1000.0 == pytest.approx([x, y], abs=0.01)  # x = 500, y = 330 - 275
        assert tuple(m.geom_rgba[g]) == pytest.approx(LINE_RGBA)
        assert m.geom_pos[g][2] + m.geom_size[g][2] > 0.0004  # above the band's top (0.4 mm), so it shows
        scene = describe(sim_, (320, 240))  # what the dashboard draws
        world = next(b for b in scene.bodies if b.name == "world")
        line = [geom for geom in world.geoms if tuple(geom.rgba) == pytest.approx(LINE_RGBA, abs=1e-3)]
        assert len(line) == 1 and line[0].pos_mm[:2] == pytest.approx([x, y], abs=0.1)
        assert line[0].size_mm[:2] == pytest.approx([LINE_WIDTH_MM / 2, BELT.width_mm / 2])  # across the whole band
        rgb = env.robot.observe().frames["front"].rgb  # and the cameras see it: yellow pixels in the front view
        yellow = (rgb[..., 0] > 200) & (rgb[..., 1] > 160) & (rgb[..., 2] < 80)
        assert int(yellow.sum()) > 20
    with TaskEnv(get_task("reason_fruit_drink"), 0) as env, pytest.raises(KeyError):  # no line, none drawn
        env.robot._sim.model.geom("conveyor_line")  # noqa: SLF001


def _fake_sim(belt: ConveyorSpec) -> SimpleNamespace:
    """What `Conveyor.control_hook` reads of an ArmSim: the time, the free joints' qpos, the grasp."""
    qpos = np.zeros(7 * len(belt.riders))
    items = {}
    for k, r in enumerate(belt.riders):
        qpos[7 * k:7 * k + 2] = np.asarray(belt.point_mm(r.start_mm, r.offset_mm)) / 1000.0
        items[r.name] = SimpleNamespace(qpos_adr=7 * k, qvel_adr=6 * k)
    fake = SimpleNamespace(data=SimpleNamespace(time=0.0, qpos=qpos, qvel=np.zeros(6 * len(belt.riders))),
                           scene=SimpleNamespace(item=items.__getitem__), holding=None)
    fake.held_by_contact = lambda: fake.holding
    return fake


@pytest.mark.parametrize(("grasp_at_mm", "ok"), [(250.0, False), (274.0, False), (276.0, True), (320.0, True)])
def test_the_predicate_needs_the_grasp_downstream_of_the_line(grasp_at_mm: float, ok: bool) -> None:
    """The hand-off (both pads hold the rider) records where its centre was along the belt; the
    placement's verdict stands only when that was past the line."""
    belt = ConveyorSpec((500.0, 330.0), -90.0, 660.0, speed_mm_s=10.0, line_mm=275.0,
                        riders=(Rider("alphabet_soup", 200.0), Rider("butter", 50.0)))
    conveyor, fake = Conveyor(belt), _fake_sim(belt)
    conveyor.control_hook(fake)  # type: ignore[arg-type]
    fake.data.time = (grasp_at_mm - 200.0) / belt.speed_mm_s  # it rides to grasp_at_mm ...
    conveyor.control_hook(fake)  # type: ignore[arg-type]
    fake.holding = "alphabet_soup"  # ... and is grasped there
    fake.data.time += 0.05
    conveyor.control_hook(fake)  # type: ignore[arg-type]
    state = conveyor.state("alphabet_soup")
    assert state.handed_along_mm == pytest.approx(grasp_at_mm, abs=0.6) and not state.riding
    assert conveyor.summary()["riders"]["alphabet_soup"]["handed_along_mm"] == state.handed_along_mm  # type: ignore[index]
    placed = GoalCheck(True, ("alphabet_soup in basket: placed",))
    check = with_grasp_line(placed, conveyor, "alphabet_soup")
    assert check.success is ok and check.lines[0] == placed.lines[0]
    assert ("downstream of the yellow line" if ok else "upstream of the yellow line") in check.explain()
    assert not with_grasp_line(GoalCheck(False, ("not in the basket",)), conveyor, "alphabet_soup").success
    never = with_grasp_line(placed, conveyor, "butter")  # still riding: it was never picked up at all
    assert not never.success and "never grasped off the belt (still riding)" in never.explain()
    plain = Conveyor(ConveyorSpec((500.0, 330.0), -90.0, 660.0, riders=(Rider("alphabet_soup", 200.0),)))
    assert with_grasp_line(placed, plain, "alphabet_soup") == placed  # no line: the placement alone
    assert with_grasp_line(placed, None, "alphabet_soup") == placed


def test_an_oracle_that_grasps_at_once_places_the_target_but_fails_the_line() -> None:
    """The privileged oracle does not wait for the line (only the perception-mode one does): it
    picks the target where it starts, upstream, and the task fails with the line's reason."""
    with TaskEnv(get_task(SECOND_FOOD), 0) as env:
        result = env.run_episode(backend=env.oracle(mode="privileged"))
    placement = result["predicate"].split("; ")[0]  # the placement's own line: it holds
    assert placement.startswith("alphabet_soup in basket") and "placed, released and at rest" in placement, placement
    assert result["success"] is False and result["failure"] == "predicate_failed"
    assert "upstream of the yellow line" in result["predicate"]
    assert result["conveyor"]["riders"]["alphabet_soup"]["handed_along_mm"] < SECOND_FOOD_LINE_MM
    assert result["conveyor"]["belt"]["line_mm"] == SECOND_FOOD_LINE_MM


def _pick_inputs(instruction: str, position: tuple[float, float, float]) -> ExecutorInput:
    tool = (300.0, 0.0, 250.0)
    robot = RobotState(tool_pos_mm=tool, tool_rpy_deg=(180.0, 0.0, 0.0), gripper_width_mm=80.0, gripper_closed=False,
                       holding=False)
    target = TargetView(label="alphabet_soup", located=True, position_mm=position,
                        offset_mm=(position[0] - tool[0], position[1] - tool[1], position[2] - tool[2]),
                        uncertainty_mm=5.0, views=("front", "side"), cycle_located=1)
    subgoal = Subgoal(description="grasp the alphabet soup and lift it", target="alphabet_soup",
                      success_criterion="held", expects_holding=True)
    return ExecutorInput(instruction=instruction, subgoal=subgoal, robot=robot, target=target)


def test_the_perception_oracle_waits_for_its_estimate_to_pass_the_line() -> None:
    """Where the line is: the task's definition; where the target is: the estimate it is given."""
    task, soup = get_task(SECOND_FOOD), get_entry("alphabet_soup")
    env = SafetyEnvelope()
    x, y = BELT.point_mm(SECOND_FOOD_LINE_MM - 45.0)  # the estimate: 45 mm upstream of the line
    answer = perception.pick(_pick_inputs(task.instruction, (x, y, 50.0)), soup)
    proposal = Proposal.model_validate(answer)  # a valid answer that the controller accepts
    assert proposal.done and proposal.command is not None and len(proposal.command.actions) <= env.max_actions
    waits = [a.seconds for a in proposal.command.actions if a.type == "wait"]
    assert waits and max(waits) <= env.max_wait_s
    assert sum(waits) * BELT.speed_mm_s == pytest.approx(45.0 + perception.LINE_MARGIN_MM, abs=1.0)
    assert not any(a.type in ("move", "gripper") for a in proposal.command.actions)  # no approach, no grasp
    assert "45 mm upstream of the yellow line" in proposal.assessment
    # 255 mm upstream: one batch of waits (at most 7 x 10 s), and the next attempt waits again
    far = perception.pick(_pick_inputs(task.instruction, (*BELT.point_mm(20.0), 50.0)), soup)
    assert far["done"] and sum(a["seconds"] for a in far["command"]["actions"] if a["type"] == "wait") <= 70.0
    x, y = BELT.point_mm(SECOND_FOOD_LINE_MM + perception.LINE_MARGIN_MM + 5.0)  # past the line and the margin
    go = perception.pick(_pick_inputs(task.instruction, (x, y, 50.0)), soup)
    assert not go["done"] and {a["type"] for a in go["command"]["actions"]} >= {"move"}  # moving above it
    other = perception.pick(_pick_inputs(get_task("conveyor_alphabet_soup_basket").instruction, (x, 200.0, 50.0)), soup)
    assert "yellow line" not in other["assessment"]  # a belt without a line: no wait
