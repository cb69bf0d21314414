"""Recovery paths on FakeRobot: a failed task-level check and a changed scene go back to the
planner; without replanning they end the episode with their named reason."""

from __future__ import annotations

from typing import Any

from harness.config import Budgets
from harness.testing import FakeRobot, ScriptedVLM, quiet_monitor
from harness.vlm.protocol import VLMRequest
from tests.harness.fakeloop import QUIET, Recorder, episode, field, memory_notes, move, plan, propose, text_of


def _task_check_script(task_ok: list[bool]) -> ScriptedVLM:
    verdicts = iter(task_ok)

    def verifier(request: VLMRequest[Any]) -> dict[str, Any]:
        if "The whole task:" in text_of(request):
            ok = next(verdicts)
            return {"success": ok, "reason": "the cube is in the bowl" if ok else "the cube is beside the bowl"}
        return {"success": True, "reason": "step done"}

    return ScriptedVLM({
        "planner": [plan(("put the cube in the bowl", None))],
        "replanner": [plan(("nudge the cube into the bowl", None))],
        "executor": [propose("done", move("left", 10), done=True)],
        "verifier": verifier, "memory": memory_notes, **QUIET,
    }, repeat_last=True)


def test_a_failed_task_check_replans_and_the_new_plan_finishes() -> None:
    vlm = _task_check_script([False, True])
    rec = Recorder()
    result = episode(FakeRobot(), vlm, sink=rec).run()
    assert result.failure is None and result.replans == 1
    assert vlm.count("replanner") == 1
    asked = text_of(vlm.requests("replanner")[0])
    assert "the task-level check failed: the cube is beside the bowl" in asked
    tasks = [field(e, "success") for e in rec.events if e.kind == "verdict" and field(e, "scope") == "task"]
    assert tasks == [False, True]


def test_a_failed_task_check_without_replanning_ends_with_task_check_failed() -> None:
    vlm = _task_check_script([False])
    result = episode(FakeRobot(), vlm, ablations=frozenset({"no-replan"})).run()
    assert result.status == "finished" and result.failure == "task_check_failed"
    assert "the cube is beside the bowl" in result.failure_detail
    assert vlm.count("replanner") == 0


def test_a_changed_scene_sends_a_failed_attempt_back_to_the_planner() -> None:
    """The Scene Monitor reports a change during the attempt; the attempt fails; with attempts
    left the harness replans instead of retrying the stale subgoal (sync schedule: the scene
    check runs inline before each cycle, so the order is deterministic)."""
    first = {"done": False}

    def scene(request: VLMRequest[Any]) -> dict[str, str]:
        if not first["done"]:
            first["done"] = True
            return {"level": "info", "category": "scene_changed", "message": "the bowl was moved to the left"}
        return {"level": "none", "category": "none", "message": ""}

    verdicts = iter([False, True, True])
    vlm = ScriptedVLM({
        "planner": [plan(("put the cube in the bowl", None))],
        "replanner": [plan(("put the cube in the bowl where it is now", None))],
        "executor": [propose("going", move("left", 10), done=True)],
        "verifier": lambda r: {"success": next(verdicts), "reason": "checked"},
        "scene_monitor": scene, "motion_supervisor": quiet_monitor, "memory": memory_notes,
    }, repeat_last=True)
    result = episode(FakeRobot(), vlm, schedule="sync", budgets=Budgets(attempts_per_subgoal=3)).run()
    assert result.failure is None and result.replans == 1
    asked = text_of(vlm.requests("replanner")[0])
    assert "the monitor reported a changed scene" in asked and "the bowl was moved to the left" in asked
    assert vlm.count("executor") == 2, "one attempt before the replan, one after: no stale retry"
