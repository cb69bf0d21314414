"""`holding` is what a real gripper measures (commanded vs reached width, stall), never contact.

A real xArm gripper reports the width it was commanded and the width it reached; it cannot sense
what its pads touch. Closing while the pads rest on an object's top stalls the fingers where they
started (friction with the top) although both pads touch the object: the measurement must not
call that holding, while ground-truth contact (privileged, for predicates and the oracle) does.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from harness.robot import CancelToken, GripperGauge, GripperStep, TranslateStep
from harness.state import RobotState
from sim.robot import SimRobot
from sim.scene import Placement


@pytest.fixture()
def robot() -> Iterator[SimRobot]:
    r = SimRobot([Placement("cream_cheese", "cheese", 450, 0, 0)])  # 75 x 50 x 35 mm, closed across its 50 mm
    yield r
    r.close()


def _over_cheese(robot: SimRobot, open_mm: float) -> tuple[float, float]:
    """Put the tool over the cheese with the fingers at `open_mm`; returns (top z, its half width) in mm."""
    snap = robot.snapshot()
    o = snap.obj("cheese")
    x, y, _ = snap.tcp_pos_mm
    assert robot.execute(TranslateStep((o.position_mm[0] - x, o.position_mm[1] - y, 0.0), 100.0),
                         CancelToken()).status == "completed"
    assert robot.execute(GripperStep(open_mm), CancelToken()).status == "completed"
    return o.position_mm[2] + 2 * o.half_extents_mm[2], o.half_extents_mm[1]


def _lower_pads_to(robot: SimRobot, z_mm: float) -> None:
    """Lower the tool until the pads' bottom (5 mm below the tool point) is at `z_mm`."""
    robot.execute(TranslateStep((0.0, 0.0, z_mm + 5.0 - robot.state().tool_pos_mm[2]), 50.0), CancelToken())


def test_closing_on_the_top_of_an_object_is_not_holding(robot: SimRobot) -> None:
    top, _ = _over_cheese(robot, 30.0)  # narrower than the cheese: the pads come down on its top
    _lower_pads_to(robot, top - 3.0)  # pressing on the top
    out = robot.execute(GripperStep(0.0), CancelToken())
    st = robot.state()
    assert robot.snapshot().holding == "cheese", "contact (privileged) sees both pads on the cheese"
    assert not out.holding and not st.holding, (out, st)
    assert st.gripper_commanded_mm == pytest.approx(0.0) and st.gripper_width_mm > 20.0
    assert st.gripper_closed_by_mm < 3.0  # the fingers stopped where they started
    assert out.gripper_commanded_mm == pytest.approx(0.0)
    assert "holding something" not in st.summary() and "commanded 0 mm" in st.summary()


def test_closing_around_an_object_is_holding(robot: SimRobot) -> None:
    top, half_y = _over_cheese(robot, 86.0)
    _lower_pads_to(robot, top - 20.0)  # the pads straddle the cheese
    out = robot.execute(GripperStep(0.0), CancelToken())
    st = robot.state()
    assert out.holding and st.holding, (out, st)
    assert out.gripper_stalled and st.gripper_stalled
    assert abs(st.gripper_width_mm - 2 * half_y) < 3.0 and st.gripper_commanded_mm == pytest.approx(0.0)
    assert st.gripper_closed_by_mm > 30.0
    assert f"gripper commanded 0 mm, stopped at {st.gripper_width_mm:.0f} mm" in st.summary()
    assert st.summary().endswith("holding something")
    # still held after a second close command (a re-squeeze) and while lifted
    assert robot.execute(GripperStep(0.0), CancelToken()).holding
    lift = robot.execute(TranslateStep((0.0, 0.0, 80.0), 100.0), CancelToken())
    assert lift.holding and robot.state().holding and robot.snapshot().obj("cheese").position_mm[2] > 60.0


def test_closing_on_nothing_is_not_holding(robot: SimRobot) -> None:
    out = robot.execute(GripperStep(0.0), CancelToken())
    st = robot.state()
    assert not out.holding and not st.holding and not st.gripper_stalled
    assert st.gripper_width_mm < 2.0 and st.gripper_commanded_mm == pytest.approx(0.0)
    assert "not holding" in st.summary()


def test_gauge_measures_width_only() -> None:
    """The gauge an embodiment feeds with its commands and width readings (one per control step)."""
    g = GripperGauge(86.0)
    assert g.reading().commanded_mm == 86.0 and not g.reading().holding
    g.command(0.0)
    for w in (80.0, 70.0, 60.0, 50.0, 50.0, 50.0):  # closes, then stops on something 50 mm wide
        g.update(w)
    r = g.reading()
    assert r.stalled and r.closed_by_mm == pytest.approx(36.0) and r.holding
    g.command(0.0)  # squeezing again keeps counting from where the close began
    for w in (50.0, 50.0, 50.0):
        g.update(w)
    assert g.reading().holding
    for w in (30.0, 10.0, 0.5, 0.5, 0.5):  # it slipped out: the fingers reach the command
        g.update(w)
    assert not g.reading().stalled and not g.reading().holding
    g.command(30.0)  # pre-closed to 30 mm, reached ...
    for w in (30.0, 30.0, 30.0):
        g.update(w)
    g.command(0.0)  # ... then closed on an object's top: the fingers do not move
    for w in (29.9, 29.9, 29.9, 29.9):
        g.update(w)
    r = g.reading()
    assert r.stalled and not r.holding and r.closed_by_mm < 1.0
    g2 = GripperGauge(86.0)
    g2.command(0.0)
    g2.update(86.0)  # a reading right after the command is not a stall yet
    assert not g2.reading().stalled


def test_state_summary_without_measurement_keeps_the_old_wording() -> None:
    st = RobotState((0.0, 0.0, 0.0), (180.0, 0.0, 0.0), 40.0, True, True)
    assert "gripper closed at 40 mm, holding an object" in st.summary()
