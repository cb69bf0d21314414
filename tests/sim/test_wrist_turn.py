"""The perception-mode oracle's wrist turn for a box lying across the fingers: a box gives no
orientation in its camera boxes, so after a descent that stopped on the box (measured: "stalled
against" it) or a close the box held wide, the next try turns the wrist to the next of 0, +45 and
-45 deg (`perception.GRASP_YAWS_DEG`), from the measured tool orientation only."""

from __future__ import annotations

from typing import Any

from harness.roles.inputs import ExecutorInput, TargetView
from harness.roles.subgoal import Subgoal
from harness.state import RobotState
from sim.catalog import get_entry
from sim.oracle import perception

PUDDING = get_entry("chocolate_pudding")
PICK = Subgoal(description="grasp the chocolate pudding and lift it", target="chocolate_pudding_1",
               success_criterion="held", expects_holding=True)
BLOCKED = ("cycle 2: above the chocolate pudding; descending to 9 mm and closing | ran: move down 71 mm, gripper close "
           "| measured: move down 71 mm: blocked, measured move 52 mm (motion stalled against chocolate_pudding_1)")


def _inputs(yaw_deg: float = 0.0, z: float = 40.0, width: float = 85.0, closed: bool = False,
            history: tuple[str, ...] = (BLOCKED,)) -> ExecutorInput:
    tool = (450.0, -120.0, z)
    robot = RobotState(tool_pos_mm=tool, tool_rpy_deg=(180.0, 0.0, yaw_deg), gripper_width_mm=width,
                       gripper_closed=closed, holding=False)
    target = TargetView(label="chocolate_pudding_1", located=True, position_mm=(451.0, -120.0, 14.0),
                        offset_mm=(1.0, 0.0, 14.0 - z), uncertainty_mm=5.0, disagreement_mm=1.0,
                        views=("front", "side"), cycle_located=1)
    return ExecutorInput(instruction="put the chocolate pudding on the plate", subgoal=PICK, robot=robot, target=target,
                         history=history)


def _rotations(answer: dict[str, Any]) -> list[tuple[str, float]]:
    return [(a["axis"], a["angle_deg"]) for a in answer["command"]["actions"] if a["type"] == "rotate"]


def test_the_fingers_yaw_is_read_from_the_measured_tool_orientation() -> None:
    assert abs(perception.finger_yaw_deg(_inputs(0.0))) < 1e-6
    assert abs(perception.finger_yaw_deg(_inputs(45.0)) - 45.0) < 1e-6
    assert abs(perception.finger_yaw_deg(_inputs(-45.0)) + 45.0) < 1e-6


def test_after_a_descent_stopped_on_the_box_the_wrist_turns_through_0_45_and_minus_45() -> None:
    first = perception.pick(_inputs(0.0), PUDDING)
    assert _rotations(first) == [("+z", 45.0)] and not first["done"]
    assert first["command"]["actions"][0] == {"type": "move", "direction": "up", "distance_mm": 150.0}  # up first
    assert _rotations(perception.pick(_inputs(45.0, z=190.0), PUDDING)) == [("-z", 90.0)]
    assert _rotations(perception.pick(_inputs(-45.0, z=190.0), PUDDING)) == [("+z", 45.0)]


def test_no_turn_without_a_stopped_descent_or_once_turned_since() -> None:
    plain = perception.pick(_inputs(history=()), PUDDING)
    assert not _rotations(plain) and "descending" in plain["assessment"]
    turned = (BLOCKED, "cycle 3: turning | ran: move up 150 mm, rotate +z 45 deg | measured: completed")
    assert not _rotations(perception.pick(_inputs(45.0, z=190.0, history=turned), PUDDING))
    round_can = get_entry("alphabet_soup")
    soup_blocked = (BLOCKED.replace("chocolate_pudding_1", "alphabet_soup_1"),)
    assert not _rotations(perception.pick(_inputs(history=soup_blocked), round_can))


def test_a_close_the_box_held_wide_turns_the_wrist_a_close_on_nothing_does_not() -> None:
    wide = perception.pick(_inputs(z=9.0, width=82.0, closed=True, history=()), PUDDING)
    assert wide["done"] and _rotations(wide) == [("+z", 45.0)] and "turned across" in wide["assessment"]
    shut = perception.pick(_inputs(z=9.0, width=1.0, closed=True, history=()), PUDDING)
    assert shut["done"] and not _rotations(shut) and "wrong or stale" in shut["assessment"]
