"""Where the grasp happened, as part of a conveyor task's success: on a belt with a yellow line
(`ConveyorSpec.line_mm`, Dynamic Reasoning task 7: "pick it up downstream of the yellow line"), the
target must have been grasped off the belt with its centre past the line.

The place of the grasp is the belt's hand-off: the control period in which both finger pads first
hold the rider (`Conveyor` records its centre along the belt then, `RiderState.handed_along_mm`).
`with_grasp_line` adds that verdict to the placement's: success needs both, and `explain()` gets one
more line that says where the grasp was. A belt without a line (every other task) changes nothing.
"""

from __future__ import annotations

from sim.conveyor import Conveyor
from sim.tasks.judge import GoalCheck


def with_grasp_line(check: GoalCheck, conveyor: Conveyor | None, target: str) -> GoalCheck:
    """`check` (the placement's verdict) with the yellow line's: failed when `target` was grasped
    upstream of the line or never grasped off the belt; `check` itself where the belt has no line."""
    verdict = None if conveyor is None else conveyor.line_verdict(target)
    if verdict is None:
        return check
    ok, line = verdict
    return GoalCheck(bool(check.success and ok), (*check.lines, line))
