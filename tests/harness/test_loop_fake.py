"""The episode loop on `FakeRobot` + `ScriptedVLM`: success, the Monitor's STOP, late answers,
verification by measured facts, and budgets. Each test runs in milliseconds, without MuJoCo."""

from __future__ import annotations

import threading
from typing import Any

import pytest

from harness.config import Budgets
from harness.episode import Episode
from harness.errors import VLMError
from harness.result import EpisodeResult
from harness.robot import CancelToken, RobotStep, TranslateStep
from harness.testing import FakeObject, FakeRobot, ScriptedVLM, quiet_monitor
from harness.vlm.protocol import VLMRequest
from tests.harness.fakeloop import QUIET, Recorder, episode, field, kinds, memory_notes, move, plan, propose, text_of

STOP = {"level": "stop", "category": "wrong_target", "message": "that is the butter, not the cheese"}
NO_ALERT = {"level": "none", "category": "none", "message": ""}
SCENE_INFO = {"level": "info", "category": "scene_changed", "message": "the butter moved onto the plate"}
NO_REPLAN = frozenset({"no-replan"})


def _cube_robot(**kw: Any) -> FakeRobot:
    return FakeRobot(tool_pos_mm=(400.0, 0.0, 160.0), objects=[FakeObject("cube", (400.0, 100.0, 60.0))], **kw)


def _run_in_thread(ep: Episode) -> tuple[threading.Thread, list[EpisodeResult]]:
    out: list[EpisodeResult] = []
    t = threading.Thread(target=lambda: out.append(ep.run()), daemon=True)
    t.start()
    return t, out


# ---------------------------------------------------------------------------- to success
def test_pick_and_place_runs_to_success_through_every_role() -> None:
    robot = _cube_robot()
    vlm = ScriptedVLM({
        "planner": [plan(("pick up the cube", True), ("put the cube down on the right", False))],
        "executor": [
            propose("approach", move("left", 100), move("down", 100)),
            propose("grasp", {"type": "gripper", "state": "close"}, done=True),
            propose("carry and release", move("up", 100), move("right", 200), move("down", 100),
                    {"type": "gripper", "state": "open"}, done=True),
        ],
        "verifier": [{"success": True, "reason": "held"}, {"success": True, "reason": "placed"},
                     {"success": True, "reason": "task done"}],
        "memory": memory_notes, **QUIET,
    })
    rec = Recorder()
    ep = episode(robot, vlm, "move the cube to the right", sink=rec)
    result = ep.run()
    assert result.status == "finished" and result.agent_done and result.failure is None, result
    assert (result.subgoals_done, result.subgoals_total, result.cycles, result.replans) == (2, 2, 3, 0)
    assert robot.object_position("cube") == pytest.approx((400.0, -100.0, 60.0))
    assert not robot.state().holding
    verdicts = [e for e in rec.events if e.kind == "verdict"]
    assert [(field(v, "scope"), field(v, "success"), field(v, "source")) for v in verdicts] == [
        ("subgoal", True, "model"), ("subgoal", True, "model"), ("task", True, "model")]
    assert kinds(rec.events)[0] == "episode_start" and kinds(rec.events)[-1] == "episode_end"
    assert kinds(rec.events).index("plan") < kinds(rec.events).index("subgoal_start")
    # The second cycle is told what the first one measured.
    second = text_of(vlm.requests("executor")[1])
    assert "cycle 1: approach" in second and "measured move 100 mm (+0, +100, +0)" in second
    assert [field(e, "action") for e in rec.events if e.kind == "action_start"][-1] == "gripper open"


# ---------------------------------------------------------------------------- the Monitor's STOP
def test_a_motion_supervisor_stop_mid_motion_cancels_the_move_and_drops_the_queued_actions() -> None:
    mid_move = threading.Event()

    def hold_until_cancelled(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        if substep == 2 and len(robot.steps) == 1:
            mid_move.set()
            assert cancel.wait(10), "the STOP never reached the running batch"

    robot = FakeRobot(substep_hook=hold_until_cancelled)

    def supervisor(request: VLMRequest[Any]) -> dict[str, Any]:
        return STOP if mid_move.is_set() else NO_ALERT  # STOP once the arm is mid-move

    vlm = ScriptedVLM({
        "planner": [plan(("grasp the cheese", None))],
        "executor": [propose("go for it", move("left", 100), move("down", 50), {"type": "gripper", "state": "open"})],
        "verifier": [{"success": False, "reason": "interrupted"}],
        "scene_monitor": quiet_monitor, "motion_supervisor": supervisor, "memory": memory_notes,
    })
    rec = Recorder()
    result = episode(robot, vlm, sink=rec, monitor_period_s=0.01, ablations=NO_REPLAN,
                     budgets=Budgets(attempts_per_subgoal=1)).run()
    assert result.failure == "attempts_exhausted"
    started = [field(e, "action") for e in rec.events if e.kind == "action_start"]
    assert started == ["move left 100 mm"], "the queued actions must never start after a STOP"
    assert len(robot.steps) == 1 and robot.outcomes[0].status == "cancelled"
    assert robot.outcomes[0].moved_mm[1] == pytest.approx(10.0)  # two 5 mm sub-steps ran
    stops = [e for e in rec.events if e.kind == "alert" and field(e, "level") == "stop"]
    assert len(stops) >= 1 and not field(stops[0], "discarded")
    verdict = next(e for e in rec.events if e.kind == "verdict")
    assert field(verdict, "attempt_end") == "monitor_stop"
    asked = text_of(vlm.requests("verifier")[0])
    assert "interrupted (monitor_stop)" in asked and "not the cheese" in asked


@pytest.mark.parametrize("schedule", ["sync", "concurrent"])
def test_a_motion_supervisor_stop_after_an_action_drops_the_rest_of_the_batch(schedule: str) -> None:
    def second_waits(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        if len(robot.steps) == 2 and substep == 0:  # the concurrent monitor answers while this waits
            assert cancel.wait(10)

    robot = FakeRobot(substep_hook=second_waits)
    vlm = ScriptedVLM({
        "planner": [plan(("grasp the cheese", None))],
        "executor": [propose("go", move("left", 30), move("down", 30), move("forward", 30))],
        "verifier": [{"success": False, "reason": "stopped"}],
        "motion_supervisor": [STOP], "scene_monitor": quiet_monitor, "memory": memory_notes,
    }, repeat_last=True)
    rec = Recorder()
    episode(robot, vlm, sink=rec, schedule=schedule, ablations=NO_REPLAN, budgets=Budgets(attempts_per_subgoal=1)).run()
    started = [field(e, "action") for e in rec.events if e.kind == "action_start"]
    assert "move forward 30 mm" not in started
    if schedule == "sync":  # the check runs inline after the action: the next one never starts
        assert started == ["move left 30 mm"] and len(robot.steps) == 1
    else:  # it lands at the boundary or while the second action waits at its first sub-step
        assert started in (["move left 30 mm"], ["move left 30 mm", "move down 30 mm"])
        assert [o.status for o in robot.outcomes[1:]] in ([], ["cancelled"])
    assert robot.state().tool_pos_mm == pytest.approx((400.0, 30.0, 300.0))
    assert field(next(e for e in rec.events if e.kind == "verdict"), "attempt_end") == "monitor_stop"


def test_a_late_monitor_answer_from_an_ended_attempt_is_discarded() -> None:
    robot = FakeRobot()
    vlm = ScriptedVLM({
        "planner": [plan(("look around", None))],
        "executor": [propose("nothing to do", done=True)],
        "verifier": [{"success": True, "reason": "ok"}, {"success": True, "reason": "task ok"}],
        "scene_monitor": [SCENE_INFO], "motion_supervisor": quiet_monitor, "memory": memory_notes,
    }, repeat_last=True)
    executor, monitor, verifier = vlm.gate("executor"), vlm.gate("scene_monitor"), vlm.gate("verifier")
    rec = Recorder()
    t, out = _run_in_thread(episode(robot, vlm, sink=rec, monitor_period_s=0.01))
    assert vlm.wait_for_calls("scene_monitor", 1)  # the monitor's call is in flight...
    executor.set()  # ...while the attempt ends
    assert vlm.wait_for_calls("verifier", 1)  # the attempt is over and being assessed
    monitor.set()  # the old attempt's answer arrives now
    assert rec.wait(lambda evs: any(e.kind == "alert" for e in evs))
    verifier.set()
    t.join(10)
    assert out and out[0].agent_done and out[0].failure is None
    alerts = [e for e in rec.events if e.kind == "alert"]
    assert alerts and all(field(a, "discarded") for a in alerts)
    assert all("butter" not in text_of(r) for r in vlm.requests("verifier")), "a discarded alert is never evidence"
    assert robot.steps == []


# ---------------------------------------------------------------------------- memory
def test_the_main_loop_never_waits_for_the_memory_writer() -> None:
    robot = FakeRobot()
    vlm = ScriptedVLM({
        "planner": [plan(("first", None), ("second", None))],
        "executor": [propose("a", move("left", 10), done=True), propose("b", move("right", 10), done=True)],
        "verifier": [{"success": True, "reason": "ok"}] * 3,
        "memory": memory_notes, **QUIET,
    })
    gate = vlm.gate("memory")  # never opened while the episode runs
    rec = Recorder()
    try:
        result = episode(robot, vlm, sink=rec).run()
        blocked_at_the_end = vlm.in_flight("memory")
    finally:
        gate.set()
    assert result.agent_done and result.subgoals_done == 2
    assert blocked_at_the_end == 1, "the episode ended while the memory call was still blocked"
    assert vlm.count("memory") == 1, "one call in flight the whole episode; the second request waits behind it"
    assert not [e for e in rec.events if e.kind == "memory_note"]
    first_end = kinds(rec.events).index("subgoal_end")
    assert "subgoal_start" in kinds(rec.events)[first_end:], "the second subgoal ran while the writer was blocked"


def test_the_sync_schedule_writes_memory_before_the_next_subgoal_and_the_executor_reads_it() -> None:
    robot = FakeRobot()
    vlm = ScriptedVLM({
        "planner": [plan(("first", None), ("second", None))],
        "executor": [propose("a", move("left", 10), done=True), propose("b", move("right", 10), done=True)],
        "verifier": [{"success": True, "reason": "ok"}] * 3,
        "memory": [{"note": "the first step is done", "facts": ["moved left"]}, {"note": "both steps done"}],
        **QUIET,
    })
    rec = Recorder()
    result = episode(robot, vlm, sink=rec, schedule="sync").run()
    assert result.agent_done
    k = kinds(rec.events)
    first_end = k.index("subgoal_end")
    note = k.index("memory_note")
    assert first_end < note < k.index("subgoal_start", first_end)
    assert field(rec.events[note], "note") == "the first step is done"
    assert "Memory: the first step is done" in text_of(vlm.requests("executor")[1])
    assert "Memory:" not in text_of(vlm.requests("executor")[0])


def test_memory_requests_that_pile_up_are_consolidated_into_one_call() -> None:
    from harness.caller import RoleCaller
    from harness.events import EventLog
    from harness.memory_writer import MemoryWriter

    vlm = ScriptedVLM({"memory": [{"note": "one"}, {"note": "two"}]})
    gate = vlm.gate("memory")
    rec = Recorder()
    log = EventLog("ep", lambda: 0.0, [rec])
    writer = MemoryWriter(RoleCaller(vlm, log), log, "task")
    try:
        writer.request(["line a"], ["step"], "task")
        assert vlm.wait_for_calls("memory", 1)
        writer.request(["line b"], ["step"], "task")
        writer.request(["line c"], ["step"], "task")
        assert writer.latest() == "", "a reader never waits for the write in progress"
        gate.set()
        assert rec.wait(lambda evs: sum(e.kind == "memory_note" for e in evs) == 2)
        assert writer.latest() == "two"
    finally:
        writer.close()
    assert writer.requests == 3 and vlm.count("memory") == 2
    second = text_of(vlm.requests("memory")[1])
    assert "- line b\n- line c" in second and "line a" not in second and "Your last note: one" in second


# ---------------------------------------------------------------------------- verification
def _grasp_then(second: tuple[str, bool | None], carry: dict[str, Any], **robot_kw: Any) -> tuple[FakeRobot, ScriptedVLM]:
    robot = FakeRobot(tool_pos_mm=(400.0, 0.0, 100.0), objects=[FakeObject("cube", (400.0, 0.0, 100.0))], **robot_kw)
    vlm = ScriptedVLM({
        "planner": [plan(("pick up the cube", True), second)],
        "executor": [propose("grasp", {"type": "gripper", "state": "close"}, done=True), carry],
        "verifier": [{"success": True, "reason": "the model says yes"}] * 3,
        "memory": memory_notes, **QUIET,
    })
    return robot, vlm


def test_a_lost_grasp_is_settled_by_measurement_before_any_model_verdict() -> None:
    def slip(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        if isinstance(step, TranslateStep) and substep == 3:
            robot.drop()

    robot, vlm = _grasp_then(("carry the cube left", True), propose("carry", move("left", 100), done=True),
                             substep_hook=slip)
    rec = Recorder()
    result = episode(robot, vlm, sink=rec, ablations=NO_REPLAN, budgets=Budgets(attempts_per_subgoal=1)).run()
    verdicts = [e for e in rec.events if e.kind == "verdict"]
    assert [field(v, "source") for v in verdicts] == ["model", "measured"]
    assert not field(verdicts[1], "success") and "grasp was lost" in field(verdicts[1], "reason")
    assert vlm.count("verifier") == 1, "the model is not asked once measurement has decided"
    assert result.failure == "attempts_exhausted" and result.subgoals_done == 1


def test_a_required_release_that_did_not_happen_fails_by_measurement() -> None:
    robot, vlm = _grasp_then(("put the cube down", False), propose("placed (claims)", move("left", 50), done=True))
    rec = Recorder()
    episode(robot, vlm, sink=rec, ablations=NO_REPLAN, budgets=Budgets(attempts_per_subgoal=1)).run()
    last = [e for e in rec.events if e.kind == "verdict"][-1]
    assert field(last, "source") == "measured" and "still holds" in field(last, "reason")
    assert vlm.count("verifier") == 1 and robot.state().holding


def test_a_release_that_happened_goes_on_to_the_model() -> None:
    robot, vlm = _grasp_then(("put the cube down", False), propose("release", {"type": "gripper", "state": "open"},
                                                                   done=True))
    result = episode(robot, vlm).run()
    assert result.agent_done and vlm.count("verifier") == 3 and not robot.state().holding


# ---------------------------------------------------------------------------- budgets and failures
def test_cycle_budget_ends_each_attempt_and_then_the_episode() -> None:
    vlm = ScriptedVLM({"planner": [plan(("x", None))], "executor": [propose("thinking")], "memory": memory_notes,
                       **QUIET}, repeat_last=True)
    rec = Recorder()
    result = episode(FakeRobot(), vlm, sink=rec, ablations=NO_REPLAN,
                     budgets=Budgets(attempts_per_subgoal=2, cycles_per_attempt=3)).run()
    assert result.failure == "attempts_exhausted" and result.cycles == 6 and vlm.count("executor") == 6
    assert [field(v, "source") for v in rec.events if v.kind == "verdict"] == ["budget", "budget"]
    assert vlm.count("verifier") == 0


def test_replans_run_out_with_a_named_reason() -> None:
    vlm = ScriptedVLM({
        "planner": [plan(("x", None))], "replanner": [plan(("x again", None))],
        "executor": [propose("done?", done=True)], "verifier": [{"success": False, "reason": "no"}],
        "memory": memory_notes, **QUIET,
    }, repeat_last=True)
    result = episode(FakeRobot(), vlm, budgets=Budgets(attempts_per_subgoal=2, replans=1)).run()
    assert result.failure == "replans_exhausted" and result.replans == 2 and result.status == "finished"
    assert vlm.count("replanner") == 1 and vlm.count("verifier") == 4


def test_refused_proposals_in_a_row_end_the_attempt_and_nothing_moves() -> None:
    robot = FakeRobot()
    vlm = ScriptedVLM({"planner": [plan(("x", None))], "executor": [propose("far", move("forward", 5000))],
                       "memory": memory_notes, **QUIET}, repeat_last=True)
    rec = Recorder()
    result = episode(robot, vlm, sink=rec, ablations=NO_REPLAN,
                     budgets=Budgets(attempts_per_subgoal=1, executor_corrections=2)).run()
    assert result.failure == "attempts_exhausted"
    assert sum(e.kind == "proposal_rejected" for e in rec.events) == 3 and robot.steps == []
    assert field(next(e for e in rec.events if e.kind == "verdict"), "attempt_end") == "corrections"
    assert "limit per move" in text_of(vlm.requests("executor")[1]), "the refusal goes back as a correction"


def test_the_wall_clock_budget_ends_the_episode() -> None:
    vlm = ScriptedVLM({"planner": [plan(("x", None))], "executor": [propose("thinking")], "memory": memory_notes,
                       **QUIET}, repeat_last=True, latency_s={"executor": 0.06})
    result = episode(FakeRobot(), vlm, budgets=Budgets(wall_clock_s=0.05)).run()
    assert result.failure == "wall_clock_budget" and result.status == "finished"
    assert vlm.count("executor") <= 1


def test_a_failed_model_call_ends_the_episode_as_failed() -> None:
    vlm = ScriptedVLM({"planner": [plan(("x", None))], "executor": [VLMError("endpoint down")],
                       "memory": memory_notes, **QUIET})
    result = episode(FakeRobot(), vlm).run()
    assert result.status == "failed" and result.failure == "vlm_error" and "endpoint down" in result.failure_detail


def test_a_schema_invalid_answer_never_reaches_the_robot() -> None:
    robot = FakeRobot()
    vlm = ScriptedVLM({"planner": [plan(("x", None))], "memory": memory_notes, **QUIET,
                       "executor": [propose("bad", {"type": "move", "direction": "diagonal", "distance_mm": 10})]})
    result = episode(robot, vlm).run()
    assert result.failure == "vlm_error" and "Proposal" in result.failure_detail
    assert robot.steps == [] and vlm.count("executor") == 1


def test_a_robot_fault_mid_batch_ends_the_episode_as_failed() -> None:
    robot = FakeRobot()
    robot.inject_fault("collision stop", after_substeps=2)
    vlm = ScriptedVLM({"planner": [plan(("x", None))], "executor": [propose("go", move("left", 50), move("up", 10))],
                       "memory": memory_notes, **QUIET})
    result = episode(robot, vlm).run()
    assert result.status == "failed" and result.failure == "robot_fault" and "collision stop" in result.failure_detail
    assert len(robot.steps) == 1 and robot.state().tool_pos_mm[1] == pytest.approx(10.0)


# ---------------------------------------------------------------------------- ablations
def test_no_planner_runs_the_instruction_as_one_subgoal() -> None:
    vlm = ScriptedVLM({"executor": [propose("go", move("left", 10), done=True)],
                       "verifier": [{"success": True, "reason": "ok"}] * 2, "memory": memory_notes, **QUIET})
    result = episode(FakeRobot(), vlm, "move left a bit", ablations=frozenset({"no-planner"})).run()
    assert result.agent_done and result.subgoals_total == 1 and vlm.count("planner") == 0
    assert "Your subgoal: move left a bit" in text_of(vlm.requests("executor")[0])


def test_no_verifier_takes_the_executor_claim_but_measured_facts_still_decide() -> None:
    vlm = ScriptedVLM({"planner": [plan(("pick up the cube", True))],
                       "executor": [propose("got it (no grasp)", done=True)], "memory": memory_notes, **QUIET},
                      repeat_last=True)
    rec = Recorder()
    result = episode(FakeRobot(), vlm, sink=rec, ablations=frozenset({"no-verifier", "no-replan"}),
                     budgets=Budgets(attempts_per_subgoal=1)).run()
    assert vlm.count("verifier") == 0 and result.failure == "attempts_exhausted"
    assert [field(v, "source") for v in rec.events if v.kind == "verdict"] == ["measured"]

    vlm = ScriptedVLM({"planner": [plan(("look", None))], "executor": [propose("done", done=True)],
                       "memory": memory_notes, **QUIET})
    rec = Recorder()
    result = episode(FakeRobot(), vlm, sink=rec, ablations=frozenset({"no-verifier"})).run()
    assert result.agent_done and vlm.count("verifier") == 0
    assert [field(v, "source") for v in rec.events if v.kind == "verdict"] == ["executor"]


def test_no_monitor_never_calls_a_monitor_role() -> None:
    vlm = ScriptedVLM({"planner": [plan(("move", None))], "executor": [propose("go", move("left", 10), done=True)],
                       "verifier": [{"success": True}] * 2, "memory": memory_notes})
    rec = Recorder()
    result = episode(FakeRobot(), vlm, sink=rec, ablations=frozenset({"no-monitor"}), monitor_period_s=0.001).run()
    assert result.agent_done and not [e for e in rec.events if e.kind == "alert"]
    assert {c.role for c in vlm.calls} <= {"planner", "executor", "verifier", "memory"}
    assert vlm.count("motion_supervisor") == vlm.count("scene_monitor") == 0
