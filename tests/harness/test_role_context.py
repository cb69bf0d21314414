"""Each role gets what its prompt promises (paper appendix C), on FakeRobot + ScriptedVLM:
the Motion Supervisor a frame taken while the motion runs, the Verifier the scene before and
memory, Memory the measured line of every motion, the Scene Monitor no power to stop."""

from __future__ import annotations

import threading
from typing import Any

import pytest
from pydantic import ValidationError

from harness.robot import CancelToken, RobotStep
from harness.roles.inputs import MonitorInput
from harness.roles.monitor import SCENE_MONITOR, SceneReport
from harness.testing import FakeRobot, ScriptedVLM, quiet_monitor
from harness.vlm.protocol import ImagePart, VLMRequest
from tests.harness.fakeloop import QUIET, Recorder, episode, memory_notes, move, plan, propose, text_of


def test_the_scene_monitor_cannot_stop() -> None:
    assert "stop" not in SCENE_MONITOR.schema.model_json_schema()["properties"]["level"]["enum"]
    with pytest.raises(ValidationError):
        SceneReport.model_validate({"level": "stop", "category": "other", "message": "halt"})


def test_the_motion_supervisor_judges_the_motion_while_it_runs() -> None:
    """The check starts as the move starts and sees the tool part-way along it."""
    seen: list[tuple[str, str]] = []
    checked = threading.Event()

    def supervisor(request: VLMRequest[Any]) -> dict[str, Any]:
        assert isinstance(request.inputs, MonitorInput)
        seen.append((request.inputs.running, text_of(request)))
        checked.set()
        return {"level": "none", "category": "none", "message": ""}

    def slow_until_checked(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        if substep == 4:
            assert checked.wait(10), "the Motion Supervisor was never asked during the move"

    robot = FakeRobot(substep_hook=slow_until_checked)
    vlm = ScriptedVLM({
        "planner": [plan(("slide left", None))],
        "executor": [propose("slide", move("left", 100), done=True)],
        "verifier": [{"success": True, "reason": "moved"}],
        "motion_supervisor": supervisor, "scene_monitor": quiet_monitor, "memory": memory_notes,
    }, repeat_last=True)
    episode(robot, vlm, monitor_period_s=5.0).run()
    assert seen, "no Motion Supervisor call"
    running, text = seen[0]
    assert running == "move left 100 mm"
    assert "Running now (the images were taken during it): move left 100 mm" in text
    y = float(text.split("tool at x=")[1].split(" y=")[1].split(" ")[0])
    assert 0.0 < y < 100.0, f"the frame must be mid-motion, the tool was at y={y}"


def _two_subgoals(rec: Recorder, memory: Any) -> ScriptedVLM:
    """Two subgoals; the second one's Executor waits until subgoal 1's memory note is written,
    so what comes after it (the second verdict, the task check) must be given that note."""
    def executor(request: VLMRequest[Any]) -> dict[str, Any]:
        if vlm.count("executor") > 1:
            assert rec.wait(lambda evs: any(e.kind == "memory_note" for e in evs))
        return propose("slide", move("left", 50), move("forward", 20), done=True)

    vlm = ScriptedVLM({
        "planner": [plan(("slide", None), ("slide again", None))],
        "executor": executor,
        "verifier": [{"success": True, "reason": "moved"}],
        "memory": memory, **QUIET,
    }, repeat_last=True)
    return vlm


def test_the_verifier_sees_before_and_now_and_the_memory_note() -> None:
    rec = Recorder()
    vlm = _two_subgoals(rec, lambda r: {"note": "the tool slid left by 50 mm"})
    episode(FakeRobot(), vlm, sink=rec).run()
    first, second, task_check = vlm.requests("verifier")
    for request in (first, task_check):
        labels = [p.label for m in request.messages for p in m.content if isinstance(p, ImagePart)]
        assert any(label.startswith("before ") for label in labels), labels
        assert any(label.startswith("now ") for label in labels), labels
    assert "Memory of the run so far: (none yet)" in text_of(first)
    for request in (second, task_check):
        assert "Memory of the run so far: the tool slid left by 50 mm" in text_of(request)


def test_memory_gets_one_measured_line_per_motion() -> None:
    rec = Recorder()
    vlm = _two_subgoals(rec, memory_notes)
    episode(FakeRobot(), vlm, sink=rec).run()
    text = text_of(vlm.requests("memory")[0])
    assert "- move left 50 mm: completed, measured move 50 mm (+0, +50, +0)" in text
    assert "- move forward 20 mm: completed, measured move 20 mm (+20, +0, +0)" in text
    assert text.index("move left 50 mm") < text.index("subgoal 1 attempt 1: succeeded")
