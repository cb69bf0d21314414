"""One subgoal attempt: observe -> (locate) -> propose -> execute -> record, under a monitor."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NoReturn, Protocol

from harness.actions import Proposal, describe_action
from harness.config import EpisodeConfig
from harness.controller import Controller
from harness.errors import SafetyViolation
from harness.events import (
    ActionEndPayload,
    ActionStartPayload,
    EventLog,
    ProposalPayload,
    ProposalRejectedPayload,
    Ray,
    TargetEstimatePayload,
)
from harness.monitor import AttemptMonitor
from harness.operator import TAKEOVER_REASON, OperatorChannel
from harness.robot import ActionOutcome, CancelToken
from harness.roles.executor import CycleRecord, executor_request
from harness.roles.locator import Detections, locator_request
from harness.roles.planner import Subgoal
from harness.snapshot import AttemptState
from harness.state import Observation
from harness.status import EndStatus, FailureReason
from harness.targeting import TargetTracker, split_detections
from harness.vlm.protocol import T, VLMRequest

AttemptEndReason = str  # "done" | "cycle_budget" | "corrections" | "monitor_stop" | "prompt_change"


@dataclass
class AttemptEnd:
    reason: AttemptEndReason
    claim: str
    before: Observation
    now: Observation
    alerts: list[str] = field(default_factory=list)
    scene_changed: bool = False


class Attempt:
    """Runs the sequential backbone of one attempt. The episode supplies the plumbing."""

    def __init__(self, *, episode: EpisodeLike, subgoal: Subgoal, index: int, attempt: int,
                 monitor: AttemptMonitor | None, resumed: AttemptState | None = None,
                 before: Observation | None = None) -> None:
        """`resumed` (with its `before` observation): continue this attempt from a cycle snapshot
        (a fork) with its history, target estimate, refusals and Monitor alerts."""
        self.ep, self.subgoal, self.index, self.attempt, self.monitor = episode, subgoal, index, attempt, monitor
        self.history: list[CycleRecord] = list(resumed.history) if resumed else []
        self.target = TargetTracker.from_state(resumed.tracker) if resumed else \
            TargetTracker(subgoal.target, relocate_every=episode.config.relocate_every_cycles)
        self.refusals = resumed.refusals if resumed else 0
        self.first_cycle = resumed.first_cycle if resumed else 0  # set as the first cycle begins
        self.before = before
        if resumed is not None and resumed.monitor is not None and monitor is not None:
            monitor.restore(resumed.monitor)

    def state(self) -> AttemptState:
        """What a cycle snapshot keeps of this attempt (`harness.snapshot`)."""
        assert self.before is not None
        return AttemptState(index=self.index, attempt=self.attempt, first_cycle=self.first_cycle,
                            history=list(self.history), refusals=self.refusals, tracker=self.target.state(),
                            monitor=self.monitor.state() if self.monitor else None, before=self.before.state)

    def run(self) -> AttemptEnd:
        ep, budgets = self.ep, self.ep.config.budgets
        before = self.before = self.before or ep.observe()
        if self.monitor:
            self.monitor.start()
        try:
            for _ in range(budgets.cycles_per_attempt - len(self.history)):
                ep.check_budgets()
                ep.hold_for_operator()
                if ep.operator.has_prompt():
                    return self._end("prompt_change", "", before)
                self.first_cycle = self.first_cycle or ep.cycles + 1
                ep.checkpoint(self)  # a cycle snapshot (a fork starts here)
                if self.monitor and self.monitor.sync:
                    self.monitor.scene_check()  # the synchronous schedule: the periodic check blocks the loop
                ep.cycles += 1
                now = ep.observe()
                alerts = self.monitor.evidence() if self.monitor else []
                if self.target.needs_locating(ep.cycles, len(alerts)):
                    self._locate(now, len(alerts))
                proposal: Proposal = ep.call(executor_request(
                    ep.instruction, self.subgoal, now, self.history, ep.config.envelope,
                    target=self.target.view(now.state.tool_pos_mm), memory_note=ep.memory_note(),
                    evidence=ep.evidence + alerts, history_len=ep.config.history_len))
                ep.log.emit(ProposalPayload(index=self.index, attempt=self.attempt, cycle=ep.cycles, proposal=proposal))
                record, refused, cancel_reason = self._execute(proposal)
                self.history.append(record)
                ep.progress(record.line())
                if cancel_reason == TAKEOVER_REASON:
                    continue  # the operator has the arm: the next cycle holds, then observes afresh
                if cancel_reason:
                    reason = "monitor_stop" if cancel_reason.startswith("monitor STOP") else "prompt_change"
                    if ep.operator.stop_requested is None:
                        return self._end(reason, proposal.assessment, before)
                    ep.check_operator()
                if refused:
                    self.refusals += 1
                    if self.refusals > budgets.executor_corrections:
                        return self._end("corrections", proposal.assessment, before)
                    continue
                self.refusals = 0
                if proposal.done:
                    return self._end("done", proposal.assessment, before)
            return self._end("cycle_budget", "", before)
        finally:
            if self.monitor:
                self.monitor.stop()

    def _end(self, reason: str, claim: str, before: Observation) -> AttemptEnd:
        alerts = self.monitor.evidence() if self.monitor else []
        changed = bool(self.monitor and any(a.category == "scene_changed" for a in self.monitor.alerts))
        return AttemptEnd(reason, claim, before, self.ep.observe(), alerts, changed)

    def _locate(self, obs: Observation, alerts: int) -> None:
        ep = self.ep
        cams = {name: f.camera for name, f in obs.frames.items()}
        asked = tuple(sorted(cams, key=lambda n: (cams[n].mounted != "fixed", n)))  # fixed views, then the wrist
        detections: Detections = ep.call(locator_request(self.subgoal.target, obs, asked))
        reading = split_detections(self.subgoal.target, detections, cams)
        estimate = self.target.update(ep.cycles, alerts, reading, obs)
        boxes = reading.target_boxes
        if estimate is None:
            ep.log.emit(TargetEstimatePayload(label=self.subgoal.target, located=False, boxes=boxes,
                                              other_labels=list(reading.other_labels)))
            return
        ep.log.emit(TargetEstimatePayload(other_labels=list(reading.other_labels),
            label=estimate.label, located=True, position_mm=estimate.position_mm, uncertainty_mm=estimate.uncertainty_mm,
            disagreement_mm=estimate.disagreement_mm, method=estimate.method, views=estimate.views, boxes=boxes,
            rays=[Ray(camera=c, origin=o, direction=d) for c, o, d in estimate.rays]))

    def _execute(self, proposal: Proposal) -> tuple[CycleRecord, bool, str]:
        ep = self.ep
        if proposal.command is None:
            return CycleRecord(ep.cycles, proposal.assessment, "nothing", "no motion"), False, ""
        if ep.operator.paused:  # proposed before the takeover, from a state the operator will change
            ep.hold_for_operator()
            return (CycleRecord(ep.cycles, proposal.assessment, "nothing", "dropped without running: the operator took over "
                                "the arm before it ran"), False, TAKEOVER_REASON)
        cancel = CancelToken()
        ep.operator.set_active(cancel)
        if self.monitor:
            self.monitor.set_batch(cancel)
        try:
            outcome = ep.controller.execute(proposal.command, cancel, self._on_action)
        except SafetyViolation as err:
            ep.log.emit(ProposalRejectedPayload(cycle=ep.cycles, error=str(err)))
            return CycleRecord(ep.cycles, proposal.assessment, "", "", error=str(err)), True, ""
        finally:
            ep.operator.set_active(None)
            if self.monitor:
                self.monitor.set_batch(None)
        actions = ", ".join(describe_action(a) for a in proposal.command.actions)
        if outcome.status == "fault":
            ep.fail("failed", "robot_fault", outcome.message)
        return (CycleRecord(ep.cycles, proposal.assessment, actions, outcome.summary()), False,
                cancel.reason if outcome.status == "cancelled" else "")

    def _on_action(self, phase: str, index: int, description: str, outcome: ActionOutcome | None) -> None:
        ep = self.ep
        if phase == "start":
            ep.log.emit(ActionStartPayload(cycle=ep.cycles, index=index, action=description))
            if self.monitor:
                self.monitor.motion_started(description, ep.sim_time())
            return
        assert outcome is not None
        ep.log.emit(ActionEndPayload.measured(ep.cycles, index, description, outcome))
        measured = f"{description}: {outcome.summary()}"
        ep.motion_log.append(measured)
        if self.monitor:
            self.monitor.motion_step(description, measured)


class EpisodeLike(Protocol):
    """The slice of an Episode that an Attempt uses."""

    config: EpisodeConfig
    instruction: str
    evidence: list[str]
    cycles: int
    log: EventLog
    operator: OperatorChannel
    controller: Controller
    progress: Callable[[str], None]

    motion_log: list[str]

    def observe(self) -> Observation: ...
    def sim_time(self) -> float: ...
    def call(self, request: VLMRequest[T]) -> T: ...
    def memory_note(self) -> str: ...
    def check_budgets(self) -> None: ...
    def check_operator(self) -> None: ...
    def hold_for_operator(self) -> bool: ...
    def fail(self, status: EndStatus, failure: FailureReason, detail: str) -> NoReturn: ...
    def checkpoint(self, attempt: Attempt) -> None: ...
