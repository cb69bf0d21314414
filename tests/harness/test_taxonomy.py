"""The failure taxonomy on constructed event logs: one test per rule (docs/taxonomy.md), each with
the category worked out by hand from the rule."""

from __future__ import annotations

from typing import Any

from harness.actions import Proposal
from harness.alerts import AlertCategory, AlertLevel
from harness.config import EpisodeConfig
from harness.events import (
    ActionEndPayload,
    AlertPayload,
    EpisodeEndPayload,
    EpisodeStartPayload,
    Event,
    EventPayload,
    InterventionPayload,
    OperatorCommandPayload,
    PlannedSubgoal,
    PlanPayload,
    PromptChangePayload,
    ProposalPayload,
    ProposalRejectedPayload,
    SubgoalEndPayload,
    SubgoalStartPayload,
    TargetEstimatePayload,
    VerdictPayload,
    VerdictSource,
    VLMCallPayload,
)
from harness.robot import OutcomeStatus
from harness.status import EndStatus, FailureReason
from harness.taxonomy import TAXONOMY, Diagnosis, diagnose
from harness.taxonomy_rules import FALLBACK

PICK, PLACE = "grasp the ketchup and lift it", "place the ketchup in the basket"


class Log:
    """Builds an event log the way the episode loop emits it."""

    def __init__(self, instruction: str = "put the ketchup in the basket", plan: tuple[str, ...] = (PICK, PLACE)) -> None:
        self.events: list[Event] = []
        self.cycle = 0
        self.add(EpisodeStartPayload(instruction=instruction, backend="scripted", oracle=False,
                                     config=EpisodeConfig(), robot="fake"))
        if plan is not None:
            self.plan(*plan)

    def add(self, payload: EventPayload) -> int:
        seq = len(self.events)
        self.events.append(Event(episode_id="ep", seq=seq, t_wall=float(seq), t_sim=float(seq),
                                 kind=payload.kind, payload=payload))
        return seq

    def plan(self, *subgoals: str, replan: bool = False, kept: int = 0) -> int:
        return self.add(PlanPayload(subgoals=[PlannedSubgoal(description=d) for d in subgoals], replan=replan,
                                    instruction="put the ketchup in the basket", kept=kept))

    def call(self, role: str = "executor", ok: bool = True, error: str = "", attempts: int = 1,
             discarded: bool = False) -> int:
        return self.add(VLMCallPayload(role=role, backend="scripted", oracle=False, ok=ok, error=error,
                                       attempts=attempts, discarded=discarded))

    def propose(self, index: int, attempt: int, done: bool = False, assessment: str = "moving") -> int:
        self.cycle += 1
        return self.add(ProposalPayload(index=index, attempt=attempt, cycle=self.cycle,
                                        proposal=Proposal(assessment=assessment, done=done)))

    def act(self, action: str = "move down 50 mm", holding: bool = False, width: float = 80.0,
            status: OutcomeStatus = "completed", message: str = "") -> int:
        return self.add(ActionEndPayload(cycle=self.cycle, index=0, action=action, status=status,
                                         moved_mm=(0.0, 0.0, -50.0), rotated_deg=0.0, gripper_width_mm=width,
                                         holding=holding, duration_s=0.5, message=message))

    def alert(self, category: AlertCategory, level: AlertLevel = "stop", message: str = "", discarded: bool = False) -> int:
        return self.add(AlertPayload(role="motion_supervisor", level=level, category=category,
                                     attempt_key="0.1.0", message=message or category, discarded=discarded))

    def estimate(self, located: bool = True, disagreement: float = 8.0, label: str = "ketchup") -> int:
        if not located:
            return self.add(TargetEstimatePayload(label=label, located=False))
        return self.add(TargetEstimatePayload(label=label, located=True, position_mm=(400.0, 0.0, 50.0),
                                              uncertainty_mm=disagreement + 10.0, disagreement_mm=disagreement))

    def begin(self, index: int, attempt: int) -> int:
        return self.add(SubgoalStartPayload(index=index, attempt=attempt, description=f"subgoal {index}",
                                            success_criterion="done"))

    def verdict(self, index: int, attempt: int, success: bool, source: VerdictSource = "model", end: str = "done",
                reason: str = "") -> int:
        reason = reason or ("looks done" if success else "not done")
        seq = self.add(VerdictPayload(scope="subgoal", index=index, attempt=attempt, success=success, reason=reason,
                                      source=source, attempt_end=end))
        self.add(SubgoalEndPayload(index=index, attempt=attempt, success=success, reason=reason))
        return seq

    def attempt(self, index: int, attempt: int, success: bool, **verdict: Any) -> int:
        """A plain attempt: start, a done proposal, one motion, the verdict; returns the verdict's seq."""
        self.begin(index, attempt)
        self.estimate()
        self.propose(index, attempt, done=True)
        self.act()
        return self.verdict(index, attempt, success, **verdict)

    def task(self, success: bool, reason: str = "") -> int:
        return self.add(VerdictPayload(scope="task", success=success, reason=reason or str(success), source="model"))

    def end(self, failure: FailureReason | None = None, agent_done: bool | None = None, status: EndStatus | None = None,
            detail: str = "") -> int:
        done = failure is None if agent_done is None else agent_done
        return self.add(EpisodeEndPayload(
            episode_id="ep", instruction="put the ketchup in the basket",
            status=status or ("finished" if failure in (None, "attempts_exhausted", "replans_exhausted",
                                                         "wall_clock_budget", "task_check_failed") else "failed"),
            agent_done=done, failure=failure, failure_detail=detail, cycles=self.cycle, vlm_calls=0,
            wall_time_s=1.0, sim_time_s=1.0, subgoals_done=0, subgoals_total=2, replans=0, backend="scripted",
            oracle=False))

    def clean(self) -> Log:
        """Both subgoals succeed and the task check passes."""
        self.attempt(0, 1, True)
        self.attempt(1, 1, True)
        self.task(True)
        return self

    def diagnose(self, success: bool | None) -> Diagnosis:
        return diagnose(self.events, success)


def categories(d: Diagnosis) -> list[tuple[str, bool]]:
    return [(m.category, m.recovered) for m in d.marks]


# ---- outcomes --------------------------------------------------------------------------------------
def test_every_category_has_a_meaning() -> None:
    assert set(TAXONOMY) == {"grounding", "false_done", "planning", "progress_checking", "failure_monitoring",
                             "malformed_output", "budget", "robot_fault", "operator", "crash"}
    assert all(TAXONOMY[c] for c in TAXONOMY)
    assert set(FALLBACK.values()) <= set(TAXONOMY)


def test_success_without_marks() -> None:
    log = Log().clean()
    log.end()
    d = log.diagnose(True)
    assert (d.outcome, d.category, d.marks, d.verifier_disagrees, d.assisted) == ("success", None, (), False, ())


def test_recovered_malformed_output() -> None:
    log = Log()
    log.call("executor", attempts=2)  # the backend re-asked once and then got a valid answer
    log.clean()
    log.end()
    d = log.diagnose(True)
    assert d.outcome == "recovered" and d.category is None
    assert categories(d) == [("malformed_output", True)]


def test_a_failed_schema_call_ends_the_episode_as_malformed_output() -> None:
    log = Log()
    log.begin(0, 1)
    seq = log.call("executor", ok=False, error="[executor] schema failure after 1 re-ask (2 requests to m): bad JSON")
    log.end("vlm_error", detail="executor: schema failure")
    d = log.diagnose(False)
    assert d.outcome == "failed" and d.category == "malformed_output"
    assert [(m.category, m.seq, m.recovered) for m in d.marks] == [("malformed_output", seq, False)]


def test_a_transport_failure_is_a_crash_and_a_later_good_call_recovers_it() -> None:
    log = Log()
    log.call("scene_monitor", ok=False, error="connection refused")
    log.call("scene_monitor")
    log.call("executor", ok=False, error="http://x failed after 3 attempt(s): timeout")
    log.end("vlm_error", detail="executor: timeout")
    d = log.diagnose(False)
    assert categories(d) == [("crash", True), ("crash", False)]
    assert d.category == "crash"


def test_a_discarded_call_is_no_failure() -> None:
    log = Log().clean()
    log.call("memory", ok=False, error="abandoned: the episode was stopped", discarded=True)
    log.end()
    assert log.diagnose(True).outcome == "success"


def test_a_refused_command_is_malformed_output_recovered_by_a_later_accepted_one() -> None:
    log = Log()
    log.begin(0, 1)
    log.propose(0, 1)
    log.add(ProposalRejectedPayload(cycle=log.cycle, error="move of 900 mm exceeds the max step 150 mm"))
    log.propose(0, 1, done=True)
    log.verdict(0, 1, True)
    log.attempt(1, 1, True)
    log.task(True)
    log.end()
    d = log.diagnose(True)
    assert d.outcome == "recovered" and categories(d) == [("malformed_output", True)]


def test_an_attempt_ended_by_the_corrections_budget_is_malformed_output() -> None:
    log = Log()
    log.begin(0, 1)
    for _ in range(3):
        log.propose(0, 1)
        log.add(ProposalRejectedPayload(cycle=log.cycle, error="outside the workspace"))
    seq = log.verdict(0, 1, False, source="budget", end="corrections", reason="attempt ended: corrections")
    log.end("attempts_exhausted")
    d = log.diagnose(False)
    assert [(m.category, m.seq) for m in d.marks] == [("malformed_output", seq)]  # the refusals fold into it
    assert d.category == "malformed_output"


# ---- grounding -------------------------------------------------------------------------------------
def test_a_wrong_target_stop_makes_the_failed_attempt_grounding() -> None:
    log = Log()
    log.begin(0, 1)
    log.estimate()
    log.propose(0, 1)
    log.alert("wrong_target", message="descending onto the milk, not the ketchup")
    seq = log.verdict(0, 1, False, source="measured", end="monitor_stop", reason="measured: not holding")
    log.end("attempts_exhausted")
    d = log.diagnose(False)
    assert [(m.category, m.seq, m.recovered) for m in d.marks] == [("grounding", seq, False)]
    assert "milk" in d.marks[0].detail and d.category == "grounding"


def test_an_unlocated_target_makes_the_failed_attempt_grounding() -> None:
    log = Log()
    log.begin(0, 1)
    log.estimate(located=False)
    log.propose(0, 1, done=True, assessment="the ketchup is not in view; going home")
    log.verdict(0, 1, False, source="measured", end="done")
    log.end("attempts_exhausted")
    assert log.diagnose(False).category == "grounding"  # not false_done: grounding comes first


def test_views_that_disagree_make_the_failed_attempt_grounding() -> None:
    log = Log()
    log.begin(0, 1)
    log.estimate(disagreement=320.0)
    log.propose(0, 1, done=True)
    log.verdict(0, 1, False, source="measured", end="done")
    log.end("attempts_exhausted")
    assert log.diagnose(False).category == "grounding"
    agreeing = Log()
    agreeing.begin(0, 1)
    agreeing.estimate(disagreement=20.0)
    agreeing.propose(0, 1, done=True)
    agreeing.verdict(0, 1, False, source="measured", end="done")
    agreeing.end("attempts_exhausted")
    assert agreeing.diagnose(False).category == "false_done"


def test_a_missed_grasp_is_grounding() -> None:
    log = Log()
    log.begin(0, 1)
    log.estimate()
    log.propose(0, 1)
    log.act("gripper close", holding=False, width=0.01)  # the fingers met: nothing between them
    log.propose(0, 1, done=True, assessment="closed on nothing; backing off")
    log.verdict(0, 1, False, source="measured", end="done")
    log.begin(0, 2)  # the next attempt starts from the empty close and gives up at once
    log.propose(0, 2, done=True)
    log.verdict(0, 2, False, source="measured", end="done")
    log.end("attempts_exhausted")
    d = log.diagnose(False)
    assert categories(d) == [("grounding", False), ("grounding", False)]


def test_grounding_outside_a_failed_attempt_is_its_own_recovered_mark() -> None:
    log = Log()
    log.begin(0, 1)
    log.estimate(located=False)
    log.estimate(located=True)
    log.propose(0, 1, done=True)
    log.verdict(0, 1, True)
    log.attempt(1, 1, True)
    log.task(True)
    log.end()
    d = log.diagnose(True)
    assert d.outcome == "recovered" and categories(d) == [("grounding", True)]


# ---- false done ------------------------------------------------------------------------------------
def test_an_executor_done_the_measurement_refutes_is_false_done() -> None:
    log = Log()
    first = log.attempt(0, 1, False, source="measured", reason="measured: the gripper is not holding an object")
    log.attempt(0, 2, True)
    log.attempt(1, 1, True)
    log.task(True)
    log.end()
    d = log.diagnose(True)
    assert d.outcome == "recovered"
    assert [(m.category, m.seq, m.recovered) for m in d.marks] == [("false_done", first, True)]


def test_task_verdict_success_with_a_false_predicate_is_false_done_at_that_verdict() -> None:
    log = Log().clean()
    task = log.events[-1].seq
    log.end()
    d = log.diagnose(False)
    assert d.category == "false_done" and d.marks[-1].seq == task and d.verifier_disagrees


def test_an_executor_done_under_no_verifier_with_a_false_predicate_is_false_done_at_the_end() -> None:
    log = Log()
    log.attempt(0, 1, True, source="executor")
    log.attempt(1, 1, True, source="executor")
    end = log.end()
    d = log.diagnose(False)
    assert d.category == "false_done" and d.marks[-1].seq == end
    assert d.claim is True and d.verifier_disagrees


# ---- progress checking, failure monitoring -------------------------------------------------------
def test_a_verifier_failure_the_unchanged_state_then_passes_is_progress_checking() -> None:
    log = Log()
    first = log.attempt(0, 1, False, reason="I do not think the step happened")
    log.begin(0, 2)
    log.propose(0, 2, done=True, assessment="holding it, clear of the table")  # no motion at all
    log.verdict(0, 2, True)
    log.attempt(1, 1, True)
    log.task(True)
    log.end()
    d = log.diagnose(True)
    assert [(m.category, m.seq, m.recovered) for m in d.marks] == [("progress_checking", first, True)]


def test_a_verifier_failure_followed_by_motion_is_not_progress_checking() -> None:
    log = Log()
    log.attempt(0, 1, False, reason="not lifted")
    log.attempt(0, 2, True)  # this attempt moved before it passed
    log.attempt(1, 1, True)
    log.task(True)
    log.end()
    assert categories(log.diagnose(True)) == [("false_done", True)]


def test_a_lost_grasp_without_a_stop_is_failure_monitoring() -> None:
    log = Log()
    log.attempt(0, 1, True)
    log.begin(1, 1)
    log.propose(1, 1)
    log.act("move left 200 mm", holding=False, width=30.0)
    log.verdict(1, 1, False, source="measured", end="cycle_budget", reason="measured: the grasp was lost during the attempt")
    log.end("attempts_exhausted")
    assert log.diagnose(False).category == "failure_monitoring"


def test_a_lost_grasp_the_monitor_stopped_is_budget() -> None:
    log = Log()
    log.attempt(0, 1, True)
    log.begin(1, 1)
    log.propose(1, 1)
    log.alert("dropped_object", message="the ketchup fell")
    log.act("move left 200 mm", holding=False, width=30.0)
    log.verdict(1, 1, False, source="measured", end="monitor_stop", reason="measured: the grasp was lost during the attempt")
    log.end("attempts_exhausted")
    d = log.diagnose(False)
    assert d.category == "budget" and "fell" in d.marks[-1].detail


def test_a_stop_in_an_attempt_that_succeeded_is_failure_monitoring_recovered() -> None:
    log = Log()
    log.begin(0, 1)
    log.propose(0, 1)
    log.alert("collision", message="about to hit the basket")
    log.verdict(0, 1, True, end="monitor_stop")
    log.attempt(1, 1, True)
    log.task(True)
    log.end()
    d = log.diagnose(True)
    assert d.outcome == "recovered" and categories(d) == [("failure_monitoring", True)]


# ---- planning, budget ------------------------------------------------------------------------------
def test_an_empty_plan_is_planning() -> None:
    log = Log(plan=())
    log.task(False, "nothing was done")
    log.end("task_check_failed", agent_done=False)
    d = log.diagnose(False)
    assert categories(d) == [("planning", False), ("planning", False)]


def test_task_check_failure_then_a_replan_with_new_steps_is_planning() -> None:
    log = Log().clean()
    log.events.pop()  # drop the passing task check
    log.task(False, "the lid is still open")
    log.plan(PICK, PLACE, "close the lid", replan=True, kept=2)
    log.attempt(2, 1, False, end="cycle_budget", source="budget")
    log.end("attempts_exhausted")
    d = log.diagnose(False)
    assert categories(d) == [("planning", False), ("budget", False)]
    assert d.category == "budget"  # the last unrecovered failure


def test_task_check_failure_then_a_replan_that_redoes_steps_is_false_done() -> None:
    log = Log().clean()
    log.events.pop()
    log.task(False, "the ketchup is beside the basket")
    log.plan(PICK, PLACE, PICK, PLACE, replan=True, kept=2)
    log.end("wall_clock_budget", detail="451 s > 450 s")
    d = log.diagnose(False)
    assert categories(d) == [("false_done", False), ("budget", False)]


def test_a_cycle_budget_attempt_is_budget() -> None:
    log = Log()
    log.begin(0, 1)
    for _ in range(3):
        log.propose(0, 1)
        log.act()
    log.verdict(0, 1, False, source="budget", end="cycle_budget", reason="attempt ended: cycle_budget")
    log.end("attempts_exhausted")
    assert log.diagnose(False).category == "budget"


def test_a_failed_episode_without_unrecovered_marks_takes_its_end_reason() -> None:
    log = Log()
    log.end("replans_exhausted", agent_done=False)
    d = log.diagnose(False)
    assert d.marks == () and d.category == "planning"


# ---- robot, operator, crash ----------------------------------------------------------------------
def test_a_robot_fault_is_marked_once() -> None:
    log = Log()
    log.begin(0, 1)
    log.propose(0, 1)
    seq = log.act(status="fault", message="joint 3 over current")
    log.end("robot_fault", detail="joint 3 over current")
    d = log.diagnose(False)
    assert [(m.category, m.seq) for m in d.marks] == [("robot_fault", seq)] and d.category == "robot_fault"


def test_an_operator_stop_is_the_last_failure_and_assisted() -> None:
    log = Log()
    log.attempt(0, 1, False, source="measured")
    log.add(OperatorCommandPayload(command="stop", text="operator stop"))
    log.end("operator_stop", status="stopped")
    d = log.diagnose(False)
    assert d.category == "operator" and d.assisted == ("stop",)


def test_a_log_without_an_end_is_a_crash() -> None:
    log = Log()
    log.attempt(0, 1, True)
    d = log.diagnose(False)
    assert d.category == "crash" and d.marks[-1].seq == log.events[-1].seq
    empty = diagnose([], False)
    assert (empty.outcome, empty.category, empty.marks[0].seq) == ("failed", "crash", -1)


def test_a_worker_error_is_a_crash() -> None:
    log = Log()
    log.end("worker_error", status="failed", detail="segfault")
    assert log.diagnose(False).category == "crash"


# ---- precedence: the last unrecovered failure ---------------------------------------------------
def test_the_last_unrecovered_failure_wins() -> None:
    log = Log()
    log.begin(0, 1)
    log.estimate(located=False)
    log.propose(0, 1, done=True)
    log.verdict(0, 1, False, source="measured")  # grounding, never recovered
    log.attempt(0, 2, False, source="measured")  # false_done, never recovered: the later one
    log.call("memory", attempts=3)  # malformed, recovered: it comes last but does not count
    log.end("attempts_exhausted")
    d = log.diagnose(False)
    assert categories(d) == [("grounding", False), ("false_done", False), ("malformed_output", True)]
    assert d.category == "false_done"


def test_a_recovered_failure_does_not_hide_an_earlier_unrecovered_one() -> None:
    log = Log()
    log.attempt(0, 1, True)
    log.begin(1, 1)
    log.propose(1, 1)
    log.act(holding=False, width=40.0)
    log.verdict(1, 1, False, source="measured", end="cycle_budget", reason="measured: the grasp was lost during the attempt")
    log.call("memory", ok=False, error="timeout")
    log.call("memory")
    log.end("attempts_exhausted")
    d = log.diagnose(False)
    assert categories(d) == [("failure_monitoring", False), ("crash", True)]
    assert d.category == "failure_monitoring"


# ---- verifier disagreement, assisted, no predicate -------------------------------------------------
def test_verifier_disagreement_both_ways() -> None:
    says_done = Log().clean()
    says_done.end()
    assert says_done.diagnose(False).verifier_disagrees  # success claimed, predicate false
    assert not says_done.diagnose(True).verifier_disagrees
    says_failed = Log()
    says_failed.attempt(0, 1, True)
    says_failed.attempt(1, 1, True)
    says_failed.task(False, "the ketchup is not in the basket")
    says_failed.end("task_check_failed", agent_done=False)
    d = says_failed.diagnose(True)  # failure claimed, predicate true
    assert d.verifier_disagrees and d.outcome == "recovered" and d.category is None
    assert not says_failed.diagnose(False).verifier_disagrees
    assert not says_failed.diagnose(None).verifier_disagrees  # no predicate: nothing to disagree with


def test_no_claim_is_no_disagreement() -> None:
    log = Log()
    log.attempt(0, 1, False, source="executor", end="cycle_budget")
    log.end("attempts_exhausted")
    d = log.diagnose(True)
    assert d.claim is None and not d.verifier_disagrees


def test_assisted_flags_operator_help_but_not_a_task_intervention() -> None:
    log = Log()
    log.add(InterventionPayload(description="instruction replaced during transport", trigger="transport", count=1,
                                effect="ReplaceInstruction"))
    log.add(OperatorCommandPayload(command="prompt", text="put the ketchup on the plate"))
    log.add(PromptChangePayload(old="put the ketchup in the basket", new="put the ketchup on the plate"))
    assert log.diagnose(True).assisted == ()
    log.add(OperatorCommandPayload(command="prompt", text="put it in the tray"))
    log.add(PromptChangePayload(old="put the ketchup on the plate", new="put it in the tray"))
    log.add(OperatorCommandPayload(command="estop"))
    log.add(OperatorCommandPayload(command="stop", text="stop"))
    log.end("emergency_stop", status="stopped")
    d = log.diagnose(False)
    assert d.assisted == ("prompt_change", "estop", "stop") and d.category == "operator"


def test_without_a_predicate_only_a_harness_failure_fails() -> None:
    ok = Log().clean()
    ok.end()
    assert ok.diagnose(None).outcome == "success"
    bad = Log()
    bad.attempt(0, 1, False, source="budget", end="cycle_budget")
    bad.end("attempts_exhausted")
    d = bad.diagnose(None)
    assert d.outcome == "failed" and d.category == "budget" and d.failure_reason == "attempts_exhausted"
