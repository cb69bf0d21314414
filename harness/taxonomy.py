"""The failure taxonomy of an episode, computed from its event log alone (paper appendix, error analysis).

`diagnose(events, success)` runs the rules of `harness.taxonomy_rules` over the log, each of
which yields `FailureMark`s (a category, the event that shows it, whether a later event shows the
harness got past it), and assigns the episode:

- outcome: "success" (the predicate holds, no marks), "recovered" (it holds, with marks) or
  "failed" (the predicate is false; with no predicate (`success=None`): the harness failed, i.e.
  its episode_end names a failure or there is no episode_end);
- category (failed episodes only): the category of the LAST unrecovered mark (highest seq),
  else the fallback for the episode_end failure reason (`FALLBACK`);
- verifier_disagrees: the final task-level claim (the last task verdict; without one, the
  Executor's done, i.e. episode_end.agent_done) differs from the predicate;
- assisted: operator help seen in the log ("prompt_change", "stop", "estop", "takeover").

The rules, their precedence and the measured noise-to-category table are in docs/taxonomy.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from harness.events import (
    ActionEndPayload,
    Event,
    InterventionPayload,
    OperatorCommandPayload,
    PlanPayload,
    PromptChangePayload,
    TakeoverPayload,
    VerdictPayload,
)
from harness.taxonomy_rules import (
    END_MARKS,
    FALLBACK,
    TAXONOMY,
    FailureMark,
    Log,
    TaxonomyCategory,
    attempt_marks,
    grounding_marks,
    is_schema_error,
    model_call_marks,
    refused_proposal_marks,
    short,
)

Outcome = Literal["success", "recovered", "failed"]
Assist = Literal["prompt_change", "stop", "estop", "takeover"]
INSTRUCTION_EFFECT = "ReplaceInstruction"  # an intervention whose prompt change is the task's, not an operator's


@dataclass(frozen=True)
class Diagnosis:
    """What the taxonomy says about one episode (see the module docstring)."""

    outcome: Outcome
    category: TaxonomyCategory | None
    marks: tuple[FailureMark, ...]
    verifier_disagrees: bool
    assisted: tuple[str, ...]
    failure_reason: str | None = None  # episode_end's failure (None: none, or no episode_end)
    claim: bool | None = None  # the final task-level claim that verifier_disagrees compares


def diagnose(events: Sequence[Event], success: bool | None) -> Diagnosis:
    """Diagnose an episode from its events and its task predicate's verdict (None: no predicate)."""
    log = Log(events)
    marks = [*model_call_marks(log), *refused_proposal_marks(log), *grounding_marks(log), *fault_marks(log),
             *plan_marks(log), *attempt_marks(log), *task_check_marks(log)]
    marks += end_marks(log, success, marks)
    marks.sort(key=lambda m: m.seq)
    end = log.end
    reason = end.failure if end is not None else None
    failed = success is False or (success is None and (end is None or end.failure is not None))
    claim = final_claim(log)
    category: TaxonomyCategory | None = None
    if failed:
        open_marks = [m for m in marks if not m.recovered]
        category = open_marks[-1].category if open_marks else FALLBACK.get(reason or "", "false_done" if end else "crash")
    outcome: Outcome = "failed" if failed else ("recovered" if marks else "success")
    return Diagnosis(outcome=outcome, category=category, marks=tuple(marks),
                     verifier_disagrees=claim is not None and success is not None and claim != success,
                     assisted=assists(log), failure_reason=reason, claim=claim)


def fault_marks(log: Log) -> list[FailureMark]:
    """action_end status=fault: robot_fault, never recovered."""
    return [FailureMark("robot_fault", e.seq, short(f"{e.payload.action}: {e.payload.message or 'fault'}"), False)
            for e in log.events if isinstance(e.payload, ActionEndPayload) and e.payload.status == "fault"]


def plan_marks(log: Log) -> list[FailureMark]:
    """A plan with no subgoals: planning, recovered by a later plan with subgoals."""
    marks = []
    for e in log.events:
        if isinstance(e.payload, PlanPayload) and not e.payload.subgoals:
            fixed = any(isinstance(x.payload, PlanPayload) and x.payload.subgoals for x in log.later(e.seq))
            marks.append(FailureMark("planning", e.seq, "the plan has no subgoals", fixed))
    return marks


def task_check_marks(log: Log) -> list[FailureMark]:
    """A task-scope verdict with success=False (every subgoal of the plan had been judged done).
    false_done when the replan that follows only repeats subgoals of the finished plan (steps
    judged done were not); planning when it adds a new one, or no replan follows (the plan lacked
    steps). Recovered by a later successful task verdict."""
    marks = []
    finished: list[str] = []
    for e in log.events:
        p = e.payload
        if isinstance(p, PlanPayload):
            finished = [s.description for s in p.subgoals]
        if not (isinstance(p, VerdictPayload) and p.scope == "task" and not p.success):
            continue
        replan = next((x.payload for x in log.later(e.seq) if isinstance(x.payload, PlanPayload)), None)
        new = [s.description for s in replan.subgoals[replan.kept:]] if replan is not None else []
        redo = replan is not None and all(d in finished for d in new)
        category: TaxonomyCategory = "false_done" if redo else "planning"
        fixed = any(isinstance(x.payload, VerdictPayload) and x.payload.scope == "task" and x.payload.success
                    for x in log.later(e.seq))
        marks.append(FailureMark(category, e.seq, short(f"task check failed: {p.reason}"), fixed))
    return marks


def end_marks(log: Log, success: bool | None, marks: list[FailureMark]) -> list[FailureMark]:
    """The episode's end as a failure, never recovered:
    - no episode_end: crash (at the last event; seq -1 for an empty log);
    - episode_end failure in `END_MARKS` (operator stop/e-stop, wall-clock budget, robot fault,
      worker/server failures): that category (robot_fault only when no action_end already showed it);
    - vlm_error with no unrecovered failed-call mark: malformed_output if the detail reads as a
      schema failure, else crash;
    - agent_done with the predicate false (or failure predicate_failed): false_done, at the last
      task verdict if it said success, else at the episode_end."""
    end, seq = log.end, log.end_seq
    if end is None:
        last = log.events[-1].seq if log.events else -1
        return [FailureMark("crash", last, "the log has no episode_end (the run crashed or was interrupted)", False)]
    detail = short(f"{end.failure}: {end.failure_detail}" if end.failure_detail else str(end.failure))
    if end.failure in END_MARKS:
        category = END_MARKS[end.failure]
        if category == "robot_fault" and any(m.category == "robot_fault" for m in marks):
            return []
        return [FailureMark(category, seq, detail, False)]
    if end.failure == "vlm_error":
        if any(m.category in ("malformed_output", "crash") and not m.recovered for m in marks):
            return []
        return [FailureMark("malformed_output" if is_schema_error(end.failure_detail) else "crash", seq, detail, False)]
    if success is False and (end.agent_done or end.failure == "predicate_failed"):
        task = [e for e in log.events if isinstance(e.payload, VerdictPayload) and e.payload.scope == "task"]
        at = task[-1].seq if task and isinstance(task[-1].payload, VerdictPayload) and task[-1].payload.success else seq
        who = "the Verifier's task check" if at != seq else "the Executor"
        return [FailureMark("false_done", at, f"{who} declared the task done; the task predicate is false", False)]
    return []


def final_claim(log: Log) -> bool | None:
    """The last task-scope verdict's success; without any, True when episode_end.agent_done
    (the Executor's done closed the plan, as under the no-verifier ablation); else None."""
    task = [e.payload for e in log.events if isinstance(e.payload, VerdictPayload) and e.payload.scope == "task"]
    if task:
        return task[-1].success
    return True if log.end is not None and log.end.agent_done else None


def assists(log: Log) -> tuple[str, ...]:
    """Operator help, in the order first seen: operator_command "stop" / "estop"; a prompt_change
    (or operator_command "prompt") unless a task intervention replacing the instruction came
    before it (each such intervention accounts for the next prompt command and prompt_change);
    "takeover" once the harness paused for an operator's takeover (a takeover event "start")."""
    seen: list[str] = []
    owed_command = owed_change = 0
    for e in log.events:
        p = e.payload
        kind: str | None = None
        if isinstance(p, InterventionPayload) and p.effect == INSTRUCTION_EFFECT:
            owed_command, owed_change = owed_command + 1, owed_change + 1
        elif isinstance(p, OperatorCommandPayload):
            if p.command in ("stop", "estop"):
                kind = p.command
            elif p.command == "prompt":
                if owed_command:
                    owed_command -= 1
                else:
                    kind = "prompt_change"
        elif isinstance(p, TakeoverPayload):
            kind = "takeover" if p.phase == "start" else None
        elif isinstance(p, PromptChangePayload):
            if owed_change:
                owed_change -= 1
            else:
                kind = "prompt_change"
        if kind is not None and kind not in seen:
            seen.append(kind)
    return tuple(seen)


__all__ = ["TAXONOMY", "Diagnosis", "FailureMark", "Outcome", "TaxonomyCategory", "diagnose"]
