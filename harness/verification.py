"""Measured facts that settle an attempt before any model verdict (paper section 3.4)."""

from __future__ import annotations

from dataclasses import dataclass

from harness.roles.planner import Subgoal
from harness.state import RobotState


@dataclass(frozen=True)
class MeasuredVerdict:
    success: bool
    reason: str


def measured_verdict(subgoal: Subgoal, before: RobotState, now: RobotState) -> MeasuredVerdict | None:
    """Return a verdict when measurements alone decide it, else None.

    A subgoal that expects the gripper to hold something fails when nothing is held (and a
    grasp that existed at the start and is gone now is reported as a lost grasp). A subgoal
    that expects a release fails while the gripper still holds an object.
    """
    if now.fault:
        return MeasuredVerdict(False, f"robot fault: {now.fault}")
    if subgoal.expects_holding is True and not now.holding:
        if before.holding:
            return MeasuredVerdict(False, "measured: the grasp was lost during the attempt")
        return MeasuredVerdict(False, "measured: the gripper is not holding an object")
    if subgoal.expects_holding is False and now.holding:
        return MeasuredVerdict(False, "measured: the gripper still holds the object; release was required")
    return None
