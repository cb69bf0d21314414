"""What the prompt-shift tasks' replacement goals require beyond a placement (the paper's appendix F):
task 3 puts the pudding down, turns the stove on and keeps it on before the final placement; task 4
moves an obstacle into the way at the gripper-closing event and it must not be touched; task 5
leaves the bbq sauce on the table. And the oracle's monitor does not call a release onto a raised
receiver a drop."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from harness.robot import CancelToken, WaitStep
from harness.roles.subgoal import Subgoal
from sim.catalog import get_entry
from sim.env import TaskEnv, judge
from sim.oracle.backend import Goal
from sim.oracle.roles import motion_supervisor
from sim.oracle.view import ObjectView, OracleScene
from sim.robot import SimRobot
from sim.scene import Placement
from sim.tasks import get_task
from sim.tasks.adaptive import BOTTLE, OBSTACLE_CHANGE, PLATE, PUDDING, STOVE, STOVE_CHANGE
from sim.tasks.interventions import Block, GripperClosed, ReplaceInstruction
from sim.tasks.stages import StageRecord, StageWatch
from sim.world import set_object_pose

TRAY_XY = (450.0, -120.0)


def test_task_5_fails_when_the_bbq_sauce_is_put_in_the_tray_too() -> None:
    change = get_task("prompt_bbq_sauce_to_pudding").interventions[0].action
    assert isinstance(change, ReplaceInstruction) and change.keep_on_table == ("bbq_sauce",)
    goal = Goal(change.instruction, change.target, change.receiver, change.relation, change.keep_on_table)
    scene = [Placement("wooden_tray", "wooden_tray", *TRAY_XY), Placement("chocolate_pudding", "chocolate_pudding", 300.0, 60.0),
             Placement("bbq_sauce", "bbq_sauce", 330.0, 170.0)]
    with SimRobot(scene, publish_hz=0.0) as robot:
        floor = robot.snapshot().obj("wooden_tray").floor_top_mm
        robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "chocolate_pudding", TRAY_XY[0] - 60.0, TRAY_XY[1],
                                                            floor + 1.0, 0.0))
        assert robot.execute(WaitStep(1.5), CancelToken()).status == "completed"
        ok = judge(robot.snapshot(), goal)
        assert ok.success, ok.explain()
        assert "bbq_sauce left on the table: placed, released and at rest (the table gives 10" in ok.explain()

        robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "bbq_sauce", TRAY_XY[0] + 60.0, TRAY_XY[1], floor + 1.0, 0.0))
        assert robot.execute(WaitStep(1.5), CancelToken()).status == "completed"
        both = judge(robot.snapshot(), goal)
        assert not both.success
        assert "chocolate_pudding in wooden_tray: placed" in both.explain()  # the pudding alone would pass
        assert "bbq_sauce left on the table: not placed (the table gives 0% of what holds it up" in both.explain(), both.explain()


def _checked(goal: ReplaceInstruction, **record: Any) -> tuple[bool, str]:
    watch = StageWatch()
    watch._record = StageRecord(**record)  # the record the hook would have kept
    ok, lines = watch.check(goal)
    return ok, "; ".join(lines)


def test_task_3_needs_set_down_then_stove_on_then_the_final_placement_with_the_stove_still_on() -> None:
    in_order: dict[str, Any] = dict(changed_at=5.0, set_down_at=8.0, on_since=20.0, on_now=True, last_release_at=40.0)
    ok, text = _checked(STOVE_CHANGE, **in_order)
    assert ok, text
    assert "put down on the table after the change: yes" in text and "before the final placement" in text
    cases: dict[str, dict[str, Any]] = {
        "put down on the table after the change: no": dict(in_order, set_down_at=None),
        "was turned off again": dict(in_order, on_now=False),
        "is not on at the end": dict(in_order, on_since=None, on_now=False),
        "after the final placement": dict(in_order, on_since=45.0),
        "came on before the target was put down": dict(in_order, on_since=6.0),
    }
    for why, record in cases.items():
        ok, text = _checked(STOVE_CHANGE, **record)
        assert not ok and why in text, (why, text)


def test_task_4_fails_when_the_obstacle_was_touched() -> None:
    assert _checked(OBSTACLE_CHANGE, changed_at=3.0)[0]
    ok, text = _checked(OBSTACLE_CHANGE, changed_at=3.0, touched_obstacle_at=7.5, touched_by="the held chocolate_pudding_1")
    assert not ok and "wine_bottle_1 avoided: touched by the held chocolate_pudding_1 at t=7.5 s" in text


@pytest.mark.slow
def test_task_3_episode_records_each_stage_in_order_and_the_stove_stays_on() -> None:
    with TaskEnv(get_task("prompt_pudding_stove_then_plate"), 0) as env:
        summary = env.run_episode()
        stove = env.robot.snapshot().joints[f"{STOVE}/button"]
    assert summary["success"] is True, summary["predicate"]
    json.dumps(summary)  # what a worker sends the server: plain JSON types only
    st = summary["stages"]
    assert st["changed_at"] < st["set_down_at"] < st["on_since"] < st["last_release_at"], st
    assert st["on_now"] and stove >= 0.5
    assert summary["final_instruction"] == STOVE_CHANGE.instruction


@pytest.mark.slow
def test_task_4_episode_the_obstacle_lands_in_the_way_as_the_fingers_close_on_the_pudding() -> None:
    task = get_task("prompt_pudding_obstacle_reminder")
    block, change = task.interventions
    assert isinstance(block.trigger, GripperClosed) and block.action == Block(BOTTLE, toward=PLATE)
    assert change.action == OBSTACLE_CHANGE and change.trigger == block.trigger
    with TaskEnv(task, 0) as env:
        start = env.robot.snapshot()
        summary = env.run_episode()
        end = env.robot.snapshot()
    assert summary["success"] is True, summary["predicate"]
    json.dumps(summary)
    fired = summary["interventions"]["fired"]
    assert len(fired) == 2 and "displace wine_bottle_1" in fired[0] and "Avoid the obstacle" in fired[1]
    assert "the gripper closing on the chocolate_pudding_1" in fired[0]
    pudding = start.obj(PUDDING).position_mm
    moved_to = end.obj(BOTTLE).position_mm
    assert math.dist(moved_to[:2], start.obj(BOTTLE).position_mm[:2]) > 50.0
    assert end.obj(BOTTLE).upright
    plate = start.obj(PLATE).position_mm
    # the bottle stands nearer the straight way from the pudding to the plate than it started

    def off_path(p: tuple[float, float, float]) -> float:
        ax, ay, bx, by = pudding[0], pudding[1], plate[0], plate[1]
        u = max(0.0, min(1.0, ((p[0] - ax) * (bx - ax) + (p[1] - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2)))
        return math.hypot(p[0] - (ax + u * (bx - ax)), p[1] - (ay + u * (by - ay)))
    assert off_path(moved_to) < off_path(start.obj(BOTTLE).position_mm)
    assert off_path(moved_to) < 130.0
    assert summary["stages"]["touched_obstacle_at"] is None


def _scene_after_release(gap_mm: float) -> OracleScene:
    bottle = ObjectView("wine_bottle_1", get_entry("wine_bottle"), (420.0, 180.0, 160.0), 0.0, 40.0, False)
    return OracleScene({"wine_bottle_1": bottle}, (420.0, 180.0, 260.0), (0.0, 1.0, 0.0), gap_mm, None, 10.0)


def test_the_oracle_monitor_tells_a_release_onto_a_raised_receiver_from_a_drop() -> None:
    """Let go on the rack's shelf (fingers opened wide), a bottle 160 mm up is placed, not fallen: a
    false "fell" STOP cut the rack recipe's settling wait short and its Verifier judged the bottle
    while it still rolled. With the fingers still closed (not opened to release) it fell."""
    place = Subgoal(description="place the wine bottle on the rack", target="wine_rack_1_top_region",
                    success_criterion="on the rack", expects_holding=False)
    assert motion_supervisor(_scene_after_release(60.0), "wine_bottle_1", place)["level"] == "none"
    dropped = motion_supervisor(_scene_after_release(5.0), "wine_bottle_1", place)
    assert dropped["level"] == "stop" and dropped["category"] == "dropped_object"
