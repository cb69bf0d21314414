"""Operator commands on a running FakeRobot episode, from another thread: stop, e-stop, new prompt.

The robot pauses at a chosen sub-step until the command has been delivered, so each command lands
mid-motion deterministically (no sleeps)."""

from __future__ import annotations

import threading
from typing import Any

import pytest

from harness.operator import OperatorChannel
from harness.robot import CancelToken, RobotStep
from harness.testing import FakeRobot, ScriptedVLM
from tests.harness.fakeloop import QUIET, Recorder, episode, field, memory_notes, move, plan, propose, text_of


def _paused_robot(at_substep: int) -> tuple[FakeRobot, threading.Event]:
    """A robot whose first step pauses at `at_substep` until its cancel token or halt fires."""
    reached = threading.Event()

    def hook(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        if len(robot.steps) == 1 and substep == at_substep:
            reached.set()
            for _ in range(1000):
                if cancel.wait(0.01) or robot.halts:
                    return
            raise AssertionError("no stop arrived")

    return FakeRobot(substep_hook=hook), reached


def _run(robot: FakeRobot, vlm: ScriptedVLM, op: OperatorChannel, rec: Recorder) -> tuple[threading.Thread, list[Any]]:
    out: list[Any] = []
    ep = episode(robot, vlm, "move left", sink=rec, operator=op)
    t = threading.Thread(target=lambda: out.append(ep.run()), daemon=True)
    t.start()
    return t, out


def _script() -> ScriptedVLM:
    return ScriptedVLM({
        "planner": [plan(("move left", None))],
        "replanner": [plan(("move right instead", None))],
        "executor": [propose("go", move("left", 100), move("up", 20)),
                     propose("back", move("right", 20), done=True)],
        "verifier": [{"success": True, "reason": "ok"}] * 3,
        "memory": memory_notes, **QUIET,
    })


def test_stop_cancels_at_the_next_sub_step_and_ends_the_episode() -> None:
    robot, reached = _paused_robot(at_substep=4)
    op, rec = OperatorChannel(), Recorder()
    t, out = _run(robot, _script(), op, rec)
    assert reached.wait(10)
    op.stop("operator pressed stop")
    t.join(10)
    assert out and out[0].status == "stopped" and out[0].failure == "operator_stop"
    assert [o.status for o in robot.outcomes] == ["cancelled"] and robot.halts == 0
    assert robot.outcomes[0].moved_mm[1] == pytest.approx(20.0)
    stop_seq = next(e.seq for e in rec.events if e.kind == "operator_command")
    assert not [e for e in rec.events if e.kind == "action_start" and e.seq > stop_seq]


def test_emergency_stop_halts_the_robot_at_once() -> None:
    robot, reached = _paused_robot(at_substep=6)
    op, rec = OperatorChannel(), Recorder()
    t, out = _run(robot, _script(), op, rec)
    assert reached.wait(10)
    op.emergency_stop()
    assert robot.halts == 1, "halt() is called from the operator's thread, not at the next boundary"
    t.join(10)
    assert out and out[0].status == "stopped" and out[0].failure == "emergency_stop"
    assert robot.outcomes[0].status == "cancelled" and robot.outcomes[0].moved_mm[1] == pytest.approx(30.0)
    assert len(robot.steps) == 1


def test_a_prompt_change_interrupts_the_attempt_and_replans_with_the_old_instruction() -> None:
    robot, reached = _paused_robot(at_substep=2)
    op, rec = OperatorChannel(), Recorder()
    vlm = _script()
    t, out = _run(robot, vlm, op, rec)
    assert reached.wait(10)
    op.change_prompt("move right instead")
    t.join(10)
    assert out and out[0].status == "finished" and out[0].agent_done, out
    assert out[0].instruction == "move right instead" and out[0].replans == 0  # an operator's change is free
    replan = text_of(vlm.requests("replanner")[0])
    assert "The instruction changed from 'move left' to 'move right instead'" in replan
    change = next(e for e in rec.events if e.kind == "prompt_change")
    assert field(change, "old") == "move left" and field(change, "new") == "move right instead"
    assert [o.status for o in robot.outcomes] == ["cancelled", "completed"]
    assert robot.state().tool_pos_mm[1] == pytest.approx(10.0 - 20.0)
