"""Operator takeover on a FakeRobot episode: pause, jog through the controller and its safety
envelope, hand back, and a stop or an emergency stop that wins over the takeover. No fixed
sleeps: the robot blocks at a sub-step until the command under test has been delivered."""

from __future__ import annotations

import threading
import time
from typing import Any

import pytest

from harness.actions import GripperAction, MoveAction
from harness.events import ActionEndPayload, TakeoverPayload
from harness.operator import JogRefused, OperatorChannel
from harness.robot import CancelToken, RobotStep
from harness.taxonomy import diagnose
from harness.testing import FakeRobot, ScriptedVLM
from tests.harness.fakeloop import QUIET, Recorder, episode, memory_notes, move, plan, propose, text_of


def _script() -> ScriptedVLM:
    return ScriptedVLM({
        "planner": [plan(("move left", None))],
        "executor": [propose("go", move("left", 100)), propose("up a bit", move("up", 10)),
                     propose("there", done=True)],
        "verifier": [{"success": True, "reason": "ok"}] * 3,
        "memory": memory_notes, **QUIET,
    })


def _blocking_robot(first_step_blocks: bool = True) -> tuple[FakeRobot, threading.Event, list[int]]:
    """The first step (the harness's move left) blocks at sub-step 3 until cancelled; so does
    every step while `blocking` holds a 1 (to catch a jog mid-motion)."""
    reached = threading.Event()
    blocking = [0]

    def hook(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        first = len(robot.steps) == 1 and first_step_blocks
        if substep == 3 and (first or blocking[0]):
            reached.set()
            for _ in range(1000):
                if cancel.wait(0.01) or robot.halts:
                    return
            raise AssertionError("nothing cancelled the step")

    return FakeRobot(substep_hook=hook), reached, blocking


def _start(robot: FakeRobot, vlm: ScriptedVLM, op: OperatorChannel, rec: Recorder) -> tuple[threading.Thread, list[Any]]:
    out: list[Any] = []
    ep = episode(robot, vlm, "move left", sink=rec, operator=op)
    t = threading.Thread(target=lambda: out.append(ep.run()), daemon=True)
    t.start()
    return t, out


def _idle(op: OperatorChannel) -> bool:
    deadline = time.monotonic() + 10
    while op.jog_busy and time.monotonic() < deadline:
        time.sleep(0.005)
    return not op.jog_busy


def _takeovers(rec: Recorder, phase: str) -> list[TakeoverPayload]:
    return [e.payload for e in rec.events if isinstance(e.payload, TakeoverPayload) and e.payload.phase == phase]


def test_pause_jog_within_the_envelope_refuse_beyond_it_and_hand_back() -> None:
    robot, reached, _ = _blocking_robot()
    op, rec, vlm = OperatorChannel(), Recorder(), _script()
    with pytest.raises(JogRefused, match="take over first"):
        op.jog(MoveAction(direction="up", distance_mm=20))
    t, out = _start(robot, vlm, op, rec)
    assert reached.wait(10)
    op.pause()  # cancels the harness's move left at the sub-step it is at
    assert rec.wait(lambda ev: bool(_takeovers(rec, "start")))
    z0 = robot.state().tool_pos_mm[2]
    assert "accepted" in op.jog(MoveAction(direction="up", distance_mm=20))
    assert rec.wait(lambda ev: any(isinstance(e.payload, ActionEndPayload) and e.payload.cycle == 0 for e in ev))
    jog_end = next(e.payload for e in rec.events if isinstance(e.payload, ActionEndPayload) and e.payload.cycle == 0)
    assert jog_end.status == "completed" and jog_end.moved_mm[2] == pytest.approx(20.0)
    assert robot.state().tool_pos_mm[2] == pytest.approx(z0 + 20.0)
    assert _idle(op)
    steps = len(robot.steps)
    with pytest.raises(JogRefused, match="leaves the workspace"):  # z 320 + 300 mm is above the 550 mm ceiling
        op.jog(MoveAction(direction="up", distance_mm=300))
    with pytest.raises(JogRefused, match="exceeds the gripper.s 85 mm"):
        op.jog(GripperAction(state="open", width_mm=120))
    assert len(robot.steps) == steps, "a refused jog never moves the robot"
    refused = [p for p in _takeovers(rec, "jog") if p.accepted is False]
    assert len(refused) == 2 and "workspace" in refused[0].message
    op.resume()
    t.join(10)
    assert out and out[0].status == "finished" and out[0].agent_done, out
    end = _takeovers(rec, "end")
    assert len(end) == 1 and end[0].jogs == 1 and end[0].moved_mm is not None
    assert end[0].moved_mm[2] == pytest.approx(20.0)
    # the harness continued: its next proposal ran after the hand-back, and it was told what happened
    end_seq = next(e.seq for e in rec.events if isinstance(e.payload, TakeoverPayload) and e.payload.phase == "end")
    assert any(e.kind == "action_end" and e.seq > end_seq and getattr(e.payload, "cycle", 0) > 0 for e in rec.events)
    assert "the operator took over the arm" in text_of(vlm.requests("executor")[-1])
    assert "takeover" in diagnose(rec.events, True).assisted


def test_a_stop_wins_over_a_running_jog_and_ends_the_episode() -> None:
    robot, reached, blocking = _blocking_robot()
    op, rec = OperatorChannel(), Recorder()
    t, out = _start(robot, _script(), op, rec)
    assert reached.wait(10)
    op.pause()
    assert rec.wait(lambda ev: bool(_takeovers(rec, "start")))
    reached.clear()
    blocking[0] = 1
    op.jog(MoveAction(direction="left", distance_mm=50))
    assert reached.wait(10), "the jog is running"
    with pytest.raises(JogRefused, match="still busy"):
        op.jog(MoveAction(direction="left", distance_mm=5))
    op.stop("operator stop during a takeover")
    t.join(10)
    assert out and out[0].status == "stopped" and out[0].failure == "operator_stop"
    assert robot.outcomes[-1].status == "cancelled"
    assert not _takeovers(rec, "end"), "a stop ends the episode, not the takeover"


def test_a_takeover_requested_before_a_proposal_runs_drops_it() -> None:
    robot, _, _ = _blocking_robot(first_step_blocks=False)
    op, rec = OperatorChannel(), Recorder()
    vlm = _script()
    gate = vlm.gate("executor")  # the Executor's first answer waits until the test opens the gate
    t, out = _start(robot, vlm, op, rec)
    assert vlm.wait_for_calls("executor", 1)
    op.pause()
    with pytest.raises(JogRefused, match="has not paused yet"):  # still waiting for its model call
        op.jog(MoveAction(direction="up", distance_mm=20))
    gate.set()
    assert rec.wait(lambda ev: bool(_takeovers(rec, "start")))
    assert robot.steps == [], "the proposal made before the takeover did not run"
    op.resume()
    t.join(10)
    assert out and out[0].status == "finished"
    assert "dropped without running: the operator took over" in text_of(vlm.requests("executor")[1])


def test_an_emergency_stop_during_a_takeover_halts_the_robot_and_ends_the_episode() -> None:
    robot, reached, _ = _blocking_robot()
    op, rec = OperatorChannel(), Recorder()
    t, out = _start(robot, _script(), op, rec)
    assert reached.wait(10)
    op.pause()
    assert rec.wait(lambda ev: bool(_takeovers(rec, "start")))
    halts = robot.halts
    op.emergency_stop()
    assert robot.halts == halts + 1, "halt() at once, from the operator's thread"
    t.join(10)
    assert out and out[0].status == "stopped" and out[0].failure == "emergency_stop"
    with pytest.raises(JogRefused, match="stopping"):
        op.jog(MoveAction(direction="up", distance_mm=20))
