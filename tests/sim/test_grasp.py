"""Physical grasps: friction only. Pick, lift, hold, carry, and release into a receiver."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from harness.robot import CancelToken, GripperStep, TranslateStep, WaitStep
from sim.catalog import get_entry
from sim.oracle.perception import grasp_height_mm
from sim.robot import SimRobot
from sim.scene import Placement
from sim.tasks.judge import check_placement, simple_goal

HOME_TCP = (472.0, 0.0, 360.0)


@pytest.fixture()
def robot() -> Iterator[SimRobot]:
    r = SimRobot([
        Placement("cream_cheese", "cheese", 450, 0, 0),
        Placement("alphabet_soup", "soup", 420, -150, 0),
        Placement("basket", "basket", 420, 190, 0),
    ])
    yield r
    r.close()


def go(robot: SimRobot, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0, speed: float = 100.0) -> None:
    out = robot.execute(TranslateStep((dx, dy, dz), speed), CancelToken())
    assert out.status == "completed", out


def pick(robot: SimRobot, name: str) -> float:
    """Grasp `name` from above at the oracle's grasp height; returns its z before lifting (mm)."""
    snap = robot.snapshot()
    o = snap.obj(name)
    x, y, z = snap.tcp_pos_mm
    grasp_z = grasp_height_mm(get_entry(o.catalog), o.position_mm[2])
    go(robot, o.position_mm[0] - x, o.position_mm[1] - y, 0.0)
    assert robot.execute(GripperStep(86.0), CancelToken()).status == "completed"
    go(robot, dz=grasp_z - z)
    out = robot.execute(GripperStep(0.0), CancelToken())
    assert out.status == "completed" and out.holding, out
    assert abs(out.gripper_width_mm - 2 * o.half_extents_mm[1]) < 3.0, out
    return o.position_mm[2]


@pytest.mark.parametrize("name", ["cheese", "soup"])
def test_pick_lift_hold_carry(robot: SimRobot, name: str) -> None:
    z0 = pick(robot, name)
    go(robot, dz=100.0)
    snap = robot.snapshot()
    assert snap.obj(name).position_mm[2] - z0 > 80.0
    assert snap.holding == name and snap.obj(name).touches_left_pad and snap.obj(name).touches_right_pad
    assert robot.execute(WaitStep(2.0), CancelToken()).holding
    z_held = robot.snapshot().obj(name).position_mm[2]
    assert abs(z_held - snap.obj(name).position_mm[2]) < 3.0  # no slip while holding
    y0 = robot.snapshot().obj(name).position_mm[1]
    go(robot, dy=150.0 if name == "soup" else -150.0)
    after = robot.snapshot()
    assert after.holding == name
    assert abs(abs(after.obj(name).position_mm[1] - y0) - 150.0) < 5.0
    assert robot.state().holding


def test_release_into_basket(robot: SimRobot) -> None:
    z0 = pick(robot, "cheese")
    snap = robot.snapshot()
    b = snap.obj("basket")
    go(robot, dz=2 * b.half_extents_mm[2] + 30.0 - z0)  # the box's bottom clears the basket's rim (a free body)
    snap = robot.snapshot()
    x, y, _ = snap.tcp_pos_mm
    go(robot, b.position_mm[0] - x, b.position_mm[1] - y, 0.0)
    out = robot.execute(GripperStep(86.0), CancelToken())
    assert out.status == "completed" and not out.holding
    robot.execute(WaitStep(1.0), CancelToken())
    final = robot.snapshot()
    inside = check_placement(final, simple_goal("cheese", "basket", "in", final))  # LIBERO's In(basket region)
    assert inside.success, (inside.explain(), final.obj("cheese"))
    assert final.obj("cheese").at_rest and "basket" in final.obj("cheese").contacts
    assert math.dist(final.obj("basket").position_mm[:2], b.position_mm[:2]) < 5.0  # not pushed aside
    outside = check_placement(final, simple_goal("soup", "basket", "in", final))
    assert not outside.inside and not outside.success, outside.explain()
