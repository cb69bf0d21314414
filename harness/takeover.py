"""Operator takeover: the episode holds at a defined point while the operator jogs the arm.

`hold(episode)` runs on the episode's main thread at its defined points (a cycle's start, before
a proposal's command runs, after a batch that a takeover interrupted). While the operator has the
arm, each jog is one mid-level action run as a one-action `Command` through the episode's own
`Controller`: the same safety envelope (workspace box, step, speed and tilt limits), the same
cancellation (a stop cancels the jog at its next sub-step, an emergency stop halts the robot at
once), recorded as `takeover` events around `action_start`/`action_end` with the measured outcome.
A stop or an emergency stop ends the episode from the hold as from anywhere else; so does the
episode's wall-clock budget, which keeps running (a forgotten takeover cannot hold the episode
for ever). On hand-back the harness continues from the state the operator left: the Executor's
next cycle observes it, and the operator's motion goes into the evidence and the motion log the
models read.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

from harness.actions import Command
from harness.controller import Controller
from harness.errors import SafetyViolation
from harness.events import ActionEndPayload, ActionStartPayload, EventLog, TakeoverPayload
from harness.operator import JogRequest, OperatorChannel
from harness.robot import ActionOutcome, CancelToken, Robot
from harness.state import Observation, Vec3
from harness.status import EndStatus, FailureReason

JOG_CYCLE = 0
"""The `cycle` of an operator jog's action events (the harness's cycles count from 1)."""
POLL_S = 0.2
"""How often the hold re-checks the budgets while it waits (a command wakes it at once)."""


class HoldingEpisode(Protocol):
    """The slice of an Episode that a takeover uses."""

    log: EventLog
    operator: OperatorChannel
    controller: Controller
    robot: Robot
    evidence: list[str]
    motion_log: list[str]
    progress: Callable[[str], None]

    def observe(self) -> Observation: ...
    def check_budgets(self) -> None: ...
    def fail(self, status: EndStatus, failure: FailureReason, detail: str) -> None: ...


def hold(ep: HoldingEpisode) -> bool:
    """Hold for a pending takeover until the operator hands control back. Returns whether a
    takeover happened (False when none was pending). Raises the episode's end on a stop, an
    emergency stop, a spent budget or a robot fault."""
    if not ep.operator.begin_hold():
        return False
    t0 = time.monotonic()
    start = ep.robot.state().tool_pos_mm
    ep.log.emit(TakeoverPayload(phase="start", message=f"the harness paused; tool at {_mm(start)} mm"))
    ep.progress("takeover: the operator has the arm")
    lines: list[str] = []
    try:
        while True:
            ep.check_budgets()  # a stop, an e-stop or the wall-clock budget ends the episode here
            request = ep.operator.next_jog(POLL_S)
            if request is not None:
                try:
                    line = _jog(ep, request, len(lines))
                finally:
                    ep.operator.jog_finished(request)
                if line:
                    lines.append(line)
                continue
            if not ep.operator.paused:
                break
    finally:
        ep.operator.end_hold()
    ep.check_budgets()
    end = ep.robot.state().tool_pos_mm
    moved: Vec3 = (end[0] - start[0], end[1] - start[1], end[2] - start[2])
    duration = round(time.monotonic() - t0, 3)
    ep.log.emit(TakeoverPayload(phase="end", jogs=len(lines), moved_mm=moved, duration_s=duration,
                                message=f"control handed back; tool at {_mm(end)} mm"))
    done = "; ".join(lines) if lines else "no motion"
    ep.evidence.append(f"the operator took over the arm for {duration:.0f} s and jogged it ({done}); the tool "
                       f"moved {_mm(moved)} mm in all and is now at {_mm(end)} mm")
    ep.progress(f"takeover ended after {len(lines)} jog(s): the harness has the arm again")
    ep.observe()  # viewers (and the next cycle) see the state the operator left
    return True


def _jog(ep: HoldingEpisode, request: JogRequest, index: int) -> str:
    """Check and run one jog; returns its measured line ('' when refused)."""
    command = Command(actions=[request.action])
    description = request.description
    try:
        ep.controller.resolve(command)  # the safety envelope from the measured pose, before anything moves
    except SafetyViolation as err:
        request.refuse(f"refused by the safety envelope: {err}")
        ep.log.emit(TakeoverPayload(phase="jog", action=description, accepted=False, message=str(err)))
        return ""
    ep.log.emit(TakeoverPayload(phase="jog", action=description, accepted=True))
    request.accept(f"{description}: accepted by the controller, moving")
    cancel = CancelToken()
    ep.operator.set_active(cancel)

    def on_action(phase: str, _i: int, text: str, outcome: ActionOutcome | None) -> None:
        if phase == "start":
            ep.log.emit(ActionStartPayload(cycle=JOG_CYCLE, index=index, action=text))
        elif outcome is not None:
            ep.log.emit(ActionEndPayload.measured(JOG_CYCLE, index, text, outcome))

    try:
        try:
            outcome = ep.controller.execute(command, cancel, on_action)
        except SafetyViolation as err:  # the pose changed between the check and the run
            ep.log.emit(TakeoverPayload(phase="jog", action=description, accepted=False, message=str(err)))
            return ""
    finally:
        ep.operator.set_active(None)
    line = f"{description}: {outcome.summary()}"
    ep.motion_log.append(f"operator jog, {line}")
    if outcome.status == "fault":
        ep.fail("failed", "robot_fault", outcome.message)
    ep.observe()  # a frame after each jog: the operator sees where the arm went
    return line


def _mm(v: Vec3) -> str:
    return f"({v[0]:.0f}, {v[1]:.0f}, {v[2]:.0f})"
