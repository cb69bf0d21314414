"""The failure-taxonomy rules: each reads events of an episode's log and yields `FailureMark`s.

The categories and what they mean are `TAXONOMY`; `harness.taxonomy.diagnose` runs the rules and
picks a failed episode's category. Every rule is written down, with the event fields it reads, in
docs/taxonomy.md; keep the two in step. The rules read events only (never simulator state).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from harness.events import (
    ActionEndPayload,
    AlertPayload,
    EpisodeEndPayload,
    Event,
    PlanPayload,
    ProposalPayload,
    ProposalRejectedPayload,
    SubgoalEndPayload,
    SubgoalStartPayload,
    TargetEstimatePayload,
    VerdictPayload,
    VLMCallPayload,
)

TaxonomyCategory = Literal["grounding", "false_done", "planning", "progress_checking", "failure_monitoring",
                           "malformed_output", "budget", "robot_fault", "operator", "crash"]

TAXONOMY: dict[TaxonomyCategory, str] = {
    "grounding": "the harness acted on the wrong object or place, or could not find its target (Locator, approach)",
    "false_done": "the Executor or the Verifier declared a step or the task done while it was not",
    "planning": "the plan was empty or incomplete, or replanning ran out",
    "progress_checking": "the Verifier judged a step failed that a later check showed was done",
    "failure_monitoring": "the Monitor missed a failure (an unseen lost grasp) or stopped an attempt that succeeded",
    "malformed_output": "a model answer failed its schema, or a proposed command was refused by the controller",
    "budget": "a cycle, attempt or wall-clock budget ran out with no more specific cause",
    "robot_fault": "the robot reported a fault",
    "operator": "an operator stopped or emergency-stopped the episode",
    "crash": "the run broke: a worker or backend failure, a server restart, or a log without an end",
}
"""One line per category: what it means (docs and reports print these)."""

SCHEMA_WORDS = ("schema", "validat", "json", "parse", "malformed")
"""A failed model call whose error text holds one of these is a malformed answer, not a transport failure."""
LOST_GRASP = "grasp was lost"  # harness.verification's measured reason for a grasp gone during the attempt
SPLIT_VIEWS_MM = 100.0
"""A located estimate whose views disagree by more than this: at least one view's box is on something else."""
EMPTY_CLOSE_MM = 5.0
"""Fingers measured this close, holding nothing: the gripper closed on nothing (a missed grasp)."""
END_MARKS: dict[str, TaxonomyCategory] = {
    "operator_stop": "operator", "emergency_stop": "operator", "wall_clock_budget": "budget",
    "robot_fault": "robot_fault", "worker_error": "crash", "server_restart": "crash", "server_shutdown": "crash",
    "job_cancelled": "crash",
}
"""Episode-end failure reasons that are themselves the episode's last failure."""
FALLBACK: dict[str, TaxonomyCategory] = {
    **END_MARKS, "attempts_exhausted": "budget", "replans_exhausted": "planning", "task_check_failed": "planning",
    "predicate_failed": "false_done", "vlm_error": "crash",
}
"""A failed episode without an unrecovered mark gets the category of its episode_end failure reason."""


@dataclass(frozen=True)
class FailureMark:
    """One failure the log shows: its category, the event (`seq`) that shows it, a short text,
    and whether a later event shows the harness got past it."""

    category: TaxonomyCategory
    seq: int
    detail: str
    recovered: bool


@dataclass
class AttemptSpan:
    """One subgoal attempt: the events from its subgoal_start to its subgoal_end."""

    index: int
    attempt: int
    events: list[Event] = field(default_factory=list)
    verdict: VerdictPayload | None = None
    verdict_seq: int = -1
    ended: bool = False

    @property
    def failed(self) -> bool:
        return self.verdict is not None and not self.verdict.success

    def alerts(self) -> list[AlertPayload]:
        return [e.payload for e in self.events if isinstance(e.payload, AlertPayload) and not e.payload.discarded]


def short(text: str, limit: int = 160) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def is_schema_error(text: str) -> bool:
    low = text.lower()
    return any(word in low for word in SCHEMA_WORDS)


class Log:
    """The event log with the look-ups the rules share."""

    def __init__(self, events: Sequence[Event]) -> None:
        self.events = sorted(events, key=lambda e: e.seq)
        self.attempts: list[AttemptSpan] = []
        self.owner: dict[int, AttemptSpan] = {}  # seq -> the attempt an event happened in
        current: AttemptSpan | None = None
        for e in self.events:
            p = e.payload
            if isinstance(p, SubgoalStartPayload):
                current = AttemptSpan(p.index, p.attempt)
                self.attempts.append(current)
            if current is None:
                continue
            current.events.append(e)
            self.owner[e.seq] = current
            if isinstance(p, VerdictPayload) and p.scope == "subgoal":
                current.verdict, current.verdict_seq = p, e.seq
            elif isinstance(p, SubgoalEndPayload):
                current.ended, current = True, None
        self.end: EpisodeEndPayload | None = next(
            (e.payload for e in reversed(self.events) if isinstance(e.payload, EpisodeEndPayload)), None)
        self.end_seq = next((e.seq for e in reversed(self.events) if isinstance(e.payload, EpisodeEndPayload)), -1)

    def later(self, seq: int) -> list[Event]:
        return [e for e in self.events if e.seq > seq]

    def subgoal_passed(self, seq: int, index: int) -> bool:
        """A subgoal at `index` or beyond succeeded after `seq` (the harness got past that point)."""
        return any(isinstance(e.payload, SubgoalEndPayload) and e.payload.success and e.payload.index >= index
                   for e in self.later(seq))

    def in_failed_attempt(self, seq: int) -> bool:
        span = self.owner.get(seq)
        return span is not None and span.failed


# ---- rules over single events ------------------------------------------------------------------
def model_call_marks(log: Log) -> list[FailureMark]:
    """vlm_call ok=False (not discarded): malformed_output when its error is a schema/parse failure,
    else crash (the backend itself failed); recovered by a later ok call of the same role.
    vlm_call ok=True with attempts > 1: an answer re-asked (malformed_output), recovered."""
    marks = []
    for e in log.events:
        p = e.payload
        if not isinstance(p, VLMCallPayload) or p.discarded:
            continue
        if not p.ok:
            category: TaxonomyCategory = "malformed_output" if is_schema_error(p.error) else "crash"
            again = any(isinstance(x.payload, VLMCallPayload) and x.payload.ok and x.payload.role == p.role
                        for x in log.later(e.seq))
            marks.append(FailureMark(category, e.seq, short(f"{p.role} call failed: {p.error}"), again))
        elif (p.attempts or 1) > 1:
            marks.append(FailureMark("malformed_output", e.seq,
                                     f"{p.role} answer re-asked ({p.attempts} requests in one call)", True))
    return marks


def refused_proposal_marks(log: Log) -> list[FailureMark]:
    """proposal_rejected (a command the controller refused): malformed_output, recovered when a
    later proposal (a higher cycle) was not refused. Left to the attempt's mark when the attempt
    ended on the corrections budget."""
    refused = {e.payload.cycle for e in log.events if isinstance(e.payload, ProposalRejectedPayload)}
    marks = []
    for e in log.events:
        p = e.payload
        if not isinstance(p, ProposalRejectedPayload):
            continue
        span = log.owner.get(e.seq)
        if span is not None and span.verdict is not None and span.verdict.attempt_end == "corrections":
            continue
        ok_later = any(isinstance(x.payload, ProposalPayload) and x.payload.cycle > p.cycle
                       and x.payload.cycle not in refused for x in log.later(e.seq))
        marks.append(FailureMark("malformed_output", e.seq, short(f"command refused: {p.error}"), ok_later))
    return marks


def grounding_marks(log: Log) -> list[FailureMark]:
    """Outside failed attempts (inside one they are the attempt's cause): a target_estimate not
    located, recovered by a later located estimate of the same label or a later success of its
    subgoal; a located one whose views disagree by more than SPLIT_VIEWS_MM, and a non-discarded
    INFO wrong_target alert, each recovered by a later success of its subgoal."""
    marks = []
    for e in log.events:
        p, span = e.payload, log.owner.get(e.seq)
        if log.in_failed_attempt(e.seq):
            continue
        passed = log.subgoal_passed(e.seq, span.index if span is not None else 0)
        if isinstance(p, TargetEstimatePayload) and not p.located:
            found = any(isinstance(x.payload, TargetEstimatePayload) and x.payload.located
                        and x.payload.label == p.label for x in log.later(e.seq))
            marks.append(FailureMark("grounding", e.seq, f"target {p.label!r} not located", found or passed))
        elif isinstance(p, TargetEstimatePayload) and split_views(p):
            marks.append(FailureMark("grounding", e.seq, f"target {p.label!r}: views disagree by "
                                     f"{p.disagreement_mm:.0f} mm", passed))
        elif isinstance(p, AlertPayload) and not p.discarded and p.category == "wrong_target" and p.level != "stop":
            marks.append(FailureMark("grounding", e.seq, short(f"monitor: {p.message}"), passed))
    return marks


def split_views(p: TargetEstimatePayload) -> bool:
    return p.located and p.disagreement_mm is not None and p.disagreement_mm > SPLIT_VIEWS_MM


def grounding_evidence(log: Log, span: AttemptSpan) -> str | None:
    """Why a failed attempt counts as grounding, or None: a non-discarded wrong_target alert; its
    last target_estimate not located; an estimate whose views disagree (`split_views`); or a
    missed grasp: an action_end in the attempt, or the last one before it, holding nothing with
    the fingers closed below EMPTY_CLOSE_MM."""
    wrong = [a for a in span.alerts() if a.category == "wrong_target"]
    if wrong:
        return f"monitor: {wrong[-1].message}"
    estimates = [e.payload for e in span.events if isinstance(e.payload, TargetEstimatePayload)]
    if estimates and not estimates[-1].located:
        return f"target {estimates[-1].label!r} not located"
    split = [p for p in estimates if split_views(p)]
    if split:
        return f"target {split[-1].label!r}: views disagree by {split[-1].disagreement_mm:.0f} mm"
    first = span.events[0].seq if span.events else -1
    before = [e.payload for e in log.events if e.seq < first and isinstance(e.payload, ActionEndPayload)][-1:]
    ends = before + [e.payload for e in span.events if isinstance(e.payload, ActionEndPayload)]
    if any(not a.holding and a.gripper_width_mm < EMPTY_CLOSE_MM for a in ends):
        return "the gripper closed on nothing (a missed grasp)"
    return None


# ---- rules over attempts ----------------------------------------------------------------------
def attempt_marks(log: Log) -> list[FailureMark]:
    """One mark per failed attempt (a subgoal verdict with success=False), at the verdict, with
    the first category that applies (`attempt_cause`); recovered by a later success of a
    subgoal at its index or beyond. An attempt that succeeded after a non-discarded STOP alert:
    failure_monitoring (the STOP was not needed), recovered."""
    marks = []
    for span in log.attempts:
        v = span.verdict
        if v is None:
            continue
        if v.success:
            stops = [a for a in span.alerts() if a.level == "stop"]
            if stops:
                marks.append(FailureMark("failure_monitoring", span.verdict_seq,
                                         short(f"STOP in an attempt that succeeded: {stops[0].message}"), True))
            continue
        category, why = attempt_cause(log, span)
        where = f"subgoal {span.index + 1} attempt {span.attempt}"
        marks.append(FailureMark(category, span.verdict_seq, short(f"{where}: {why}"),
                                 log.subgoal_passed(span.verdict_seq, span.index)))
    return marks


def attempt_cause(log: Log, span: AttemptSpan) -> tuple[TaxonomyCategory, str]:
    """The category of a failed attempt, first match wins:
    1 malformed_output: attempt_end "corrections" (refused commands used up the corrections budget);
    2 grounding: `grounding_evidence` (wrong_target alert, target not located, views split,
      missed grasp);
    3 failure_monitoring: a measured verdict "grasp was lost" with no non-discarded STOP alert;
    4 progress_checking: a model verdict, and the next subgoal verdict at the same index succeeds
      with no action_end between the two (the state judged failed was judged done unchanged);
    5 false_done: attempt_end "done" (the Executor declared the subgoal done);
    6 budget: anything else (cycle_budget; a correct Monitor STOP that cost the attempt)."""
    v = span.verdict
    assert v is not None
    reason = v.reason
    if v.attempt_end == "corrections":
        return "malformed_output", f"refused commands used up the corrections budget ({reason})"
    grounding = grounding_evidence(log, span)
    if grounding is not None:
        return "grounding", f"{grounding}; verdict: {reason}"
    stops = [a for a in span.alerts() if a.level == "stop"]
    if v.source == "measured" and LOST_GRASP in reason and not stops:
        return "failure_monitoring", f"no Monitor STOP before: {reason}"
    if v.source == "model" and _judged_done_unchanged(log, span):
        return "progress_checking", f"Verifier said failed ({reason}); the unchanged state then passed"
    if v.attempt_end == "done":
        claim = next((e.payload.proposal.assessment for e in reversed(span.events)
                      if isinstance(e.payload, ProposalPayload) and e.payload.proposal.done), "")
        return "false_done", f"Executor declared done ({claim}); {v.source} verdict: {reason}"
    if stops:
        return "budget", f"monitor STOP ({stops[0].category}): {stops[0].message}; verdict: {reason}"
    return "budget", f"attempt ended: {v.attempt_end or v.source}; verdict: {reason}"


def _judged_done_unchanged(log: Log, span: AttemptSpan) -> bool:
    for e in log.later(span.verdict_seq):
        p = e.payload
        if isinstance(p, ActionEndPayload):
            return False
        if isinstance(p, VerdictPayload) and p.scope == "subgoal" and p.index == span.index:
            return p.success
        if isinstance(p, PlanPayload):
            return False
    return False
