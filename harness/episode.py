"""The episode loop (paper section 3.4).

Plan, then for each subgoal: attempts of observe -> (locate) -> propose -> execute -> record,
each under its own Monitor; an assessment at every attempt end (measured facts first, then the
Verifier); advance, retry or replan; a background Memory writer after each assessment; a
task-level check closes the plan. Operator commands arrive through an `OperatorChannel`.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable
from typing import NoReturn

from harness.attempt import Attempt, AttemptEnd
from harness.caller import CallAbandoned, RoleCaller
from harness.config import EpisodeConfig
from harness.controller import Controller
from harness.errors import VLMError
from harness.event_payloads import ForkedFrom
from harness.events import (
    EpisodeEndPayload,
    EpisodeStartPayload,
    EventLog,
    EventSink,
    FramePayload,
    ManifestPayload,
    OperatorCommandPayload,
    PlannedSubgoal,
    PlanPayload,
    PromptChangePayload,
    SubgoalEndPayload,
    SubgoalStartPayload,
    VerdictPayload,
    VerdictSource,
)
from harness.manifest import Manifest
from harness.memory_writer import MemoryWriter
from harness.monitor import AttemptMonitor
from harness.operator import OperatorChannel
from harness.result import EpisodeResult
from harness.robot import LiveView, Robot
from harness.roles.planner import Subgoal, planner_request
from harness.roles.replanner import replanner_request
from harness.roles.verifier import verifier_request
from harness.scene_source import SceneSource
from harness.snapshot import CheckpointSink, HarnessSnapshot, ResumePoint
from harness.state import Observation
from harness.status import EndStatus, FailureReason
from harness.takeover import hold
from harness.verification import measured_verdict
from harness.vlm.protocol import VLM, T, VLMRequest

# How old (robot time) a published observation may be for the Monitor to use it rather than ask
# for a fresh one. SimRobot publishes at 5 Hz while moving and once at the end of each step.
MONITOR_MAX_AGE_S = 0.25

FrameSink = Callable[[int, str, Observation], None]
ProgressFn = Callable[[str], None]


class EpisodeEnd(Exception):
    """Raised inside the loop to end the episode with a status and a named reason."""

    def __init__(self, status: EndStatus, failure: FailureReason | None, detail: str = "") -> None:
        super().__init__(detail or failure or status)
        self.status, self.failure, self.detail = status, failure, detail


class _Replan(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class Episode:
    """One episode of one instruction on one robot with one backend. Call `run()` once."""

    def __init__(self, robot: Robot, backend: VLM, instruction: str, config: EpisodeConfig | None = None, *,
                 episode_id: str | None = None, sinks: list[EventSink] | None = None,
                 operator: OperatorChannel | None = None, controller: Controller | None = None,
                 frame_sink: FrameSink | None = None, progress: ProgressFn | None = None,
                 per_role: dict[str, VLM] | None = None, sim_clock: Callable[[], float] | None = None,
                 monitor_period_s: float = 1.0, manifest: Manifest | None = None,
                 checkpoint: CheckpointSink | None = None, resume: ResumePoint | None = None) -> None:
        """`checkpoint`: called with a `HarnessSnapshot` at the top of every executor cycle;
        `resume`: start as a fork, from a snapshot of another episode (`harness.snapshot`)."""
        if not instruction.strip():
            raise ValueError("instruction must not be empty")
        self.robot = robot
        self.backend = backend
        self.instruction = instruction.strip()
        self.config = config or EpisodeConfig()
        self.id = episode_id or uuid.uuid4().hex[:12]
        self._sim_clock = sim_clock or (lambda: 0.0)
        self.log = EventLog(self.id, self._sim_clock, sinks)
        self.operator = operator or OperatorChannel()
        self.operator.bind(robot.halt)
        self.operator.on_command(self._on_operator_command)
        self._stopped = threading.Event()  # set by a stop or e-stop: model calls are abandoned at once
        self.operator.on_command(lambda kind, _text: self._stopped.set() if kind in ("stop", "estop") else None)
        self.controller = controller or Controller(robot, self.config.envelope)
        self.caller = RoleCaller(backend, self.log, per_role)
        self.frame_sink = frame_sink
        self._frames_lock = threading.Lock()
        self._last_emitted: Observation | None = None
        self.progress: ProgressFn = progress or (lambda _line: None)
        self.monitor_period_s = monitor_period_s
        self.cycles = 0
        self.replans = 0
        self.plan: list[Subgoal] = []
        self.done_count = 0
        self.evidence: list[str] = []
        self.motion_log: list[str] = []  # one measured line per executed action (Memory reads it)
        self._memory_cursor = 0
        self._motion_cursor = 0
        self._first_obs: Observation | None = None
        self._sync = self.config.schedule == "sync"
        self.memory = MemoryWriter(self.caller, self.log, self.instruction, sync=self._sync)
        self.manifest = manifest
        self._checkpoint, self._resume = checkpoint, resume
        self._t0 = 0.0

    # ---- public -----------------------------------------------------------------------
    def run(self) -> EpisodeResult:
        resume = self._resume  # a fork inherits the wall time its origin had used
        self._t0 = time.monotonic() - (resume.snapshot.elapsed_wall_s if resume else 0.0)
        origin = None if resume is None else ForkedFrom(episode_id=resume.origin.episode_id, cycle=resume.origin.cycle)
        self.log.emit(EpisodeStartPayload(instruction=self.instruction, backend=self.backend.name,
                                          oracle=self.backend.is_oracle, config=self.config, robot=self.robot.name,
                                          forked_from=origin))
        if self.manifest is not None:
            self.log.emit(ManifestPayload.of(self.manifest))
        self._describe_scene()
        status: EndStatus = "finished"
        failure: FailureReason | None = None
        detail = ""
        agent_done = False
        try:
            self._run_plan()
            agent_done = True
        except EpisodeEnd as end:
            status, failure, detail = end.status, end.failure, end.detail
        finally:
            self.memory.close()
        self.caller.seal()  # a monitor call still in flight is neither counted nor recorded
        result = EpisodeResult(
            episode_id=self.id, instruction=self.instruction, status=status, agent_done=agent_done,
            failure=failure, failure_detail=detail, cycles=self.cycles, vlm_calls=self.caller.calls,
            wall_time_s=round(time.monotonic() - self._t0, 3), sim_time_s=round(self._sim_clock(), 3),
            subgoals_done=self.done_count, subgoals_total=len(self.plan), replans=self.replans,
            backend=self.backend.name, oracle=self.backend.is_oracle,
        )
        self.log.emit(EpisodeEndPayload.of(result))
        self.log.close()
        return result

    def _describe_scene(self) -> None:
        """Embodiments that can describe their scene (a `SceneSource`) do so once, so viewers
        can draw without the embodiment."""
        if isinstance(self.robot, SceneSource):
            self.log.emit(self.robot.describe_scene())
            self.log.emit(self.robot.scene_poses())

    # ---- plan level -------------------------------------------------------------------
    def _run_plan(self) -> None:
        if self._resume is not None:
            self._restore(self._resume)
        else:
            self._first_obs = self.observe()
            self.plan = self._make_plan(self._first_obs)
        while True:
            try:
                if self.operator.has_prompt() and self._resume is None:  # a fork's own prompt ends its attempt first
                    self._apply_prompt_change()
                if self.done_count < len(self.plan):
                    self._run_subgoal(self.plan[self.done_count], self.done_count)
                    self.done_count += 1
                    continue
                self._task_check()
                return
            except _SubgoalRestart:
                continue
            except _Replan as replan:
                self._replan(replan.reason)

    def _task_check(self) -> None:
        if self.config.ablated("no-verifier"):
            return
        verdict = self.call(verifier_request(self.instruction, None, self._first_obs, self.observe(),
                                             "all subgoals done", self.evidence, self.memory.latest()))
        self.log.emit(VerdictPayload(scope="task", success=verdict.success, reason=verdict.reason, source="model"))
        if not verdict.success:
            self._maybe_replan("task_check_failed", f"the task-level check failed: {verdict.reason}")

    def _make_plan(self, obs: Observation) -> list[Subgoal]:
        if self.config.ablated("no-planner"):
            plan = [Subgoal(description=self.instruction, target="", success_criterion=f"the task is done: {self.instruction}")]
        else:
            plan = self.call(planner_request(self.instruction, obs)).subgoals
        self.log.emit(PlanPayload(subgoals=_planned(plan), replan=False, instruction=self.instruction))
        self.progress(f"plan: {' -> '.join(s.description for s in plan)}")
        return list(plan)

    def _maybe_replan(self, failure: FailureReason, reason: str) -> NoReturn:
        if self.config.ablated("no-replan") or self.config.ablated("no-planner"):
            raise EpisodeEnd("finished", failure, reason)
        raise _Replan(reason)

    def _replan(self, reason: str, previous_instruction: str = "", counts: bool = True) -> None:
        """Rewrite the unfinished plan. Failure-driven replans count against the budget;
        an operator's instruction change does not."""
        if counts:
            self.replans += 1
        if self.replans > self.config.budgets.replans:
            raise EpisodeEnd("finished", "replans_exhausted", f"replan {self.replans} needed ({reason})")
        finished, remaining = self.plan[:self.done_count], self.plan[self.done_count:]
        new = self.call(replanner_request(self.instruction, finished, remaining, reason, self.observe(),
                                          self.memory.latest(), self.evidence, previous_instruction)).subgoals
        self.plan = finished + list(new)
        self.log.emit(PlanPayload(subgoals=_planned(self.plan), replan=True, reason=reason, kept=len(finished),
                                  instruction=self.instruction))
        self.progress(f"replan ({reason}): {' -> '.join(s.description for s in new)}")

    def _apply_prompt_change(self) -> None:
        change = self.operator.take_prompt()
        if change is None:
            return
        old, self.instruction = self.instruction, change.instruction
        self.log.emit(PromptChangePayload(old=old, new=self.instruction))
        self.progress(f"instruction changed: {old!r} -> {self.instruction!r}")
        self.evidence.append(f"the operator changed the instruction from {old!r} to {self.instruction!r}")
        if self.config.ablated("no-planner"):
            self.plan = self.plan[:self.done_count] + [Subgoal(description=self.instruction, target="",
                                                               success_criterion=f"the task is done: {self.instruction}")]
            return
        # A prompt shift always goes back to the planner, with the old plan, memory and evidence.
        self._replan("the operator changed the instruction", previous_instruction=old, counts=False)

    def _run_subgoal(self, subgoal: Subgoal, index: int) -> None:
        budgets = self.config.budgets
        resume, self._resume = self._resume, None  # a fork re-enters its attempt once
        resumed = resume.snapshot.attempt if resume is not None else None
        for attempt in range(resumed.attempt if resumed else 1, budgets.attempts_per_subgoal + 1):
            self.log.emit(SubgoalStartPayload(index=index, attempt=attempt, description=subgoal.description,
                                              success_criterion=subgoal.success_criterion))
            monitor = None
            if not self.config.ablated("no-monitor"):
                monitor = AttemptMonitor(self.caller, self.log, self.observe_for_monitor, self.instruction, subgoal,
                                         f"{index}.{attempt}.{self.replans}", self.monitor_period_s, sync=self._sync)
            end = Attempt(episode=self, subgoal=subgoal, index=index, attempt=attempt, monitor=monitor, resumed=resumed,
                          before=resume.before if resume is not None and resumed is not None else None).run()
            resumed = None
            self.evidence.extend(end.alerts)
            if end.reason == "prompt_change":
                self.log.emit(SubgoalEndPayload(index=index, attempt=attempt, success=False,
                                                reason="instruction changed"))
                self._apply_prompt_change()
                raise _SubgoalRestart()
            ok, reason, source = self._assess(subgoal, end)
            self.log.emit(VerdictPayload(scope="subgoal", index=index, attempt=attempt, success=ok, reason=reason,
                                         source=source, attempt_end=end.reason))
            self.log.emit(SubgoalEndPayload(index=index, attempt=attempt, success=ok, reason=reason))
            self.evidence.append(f"subgoal {index + 1} attempt {attempt}: {'succeeded' if ok else 'failed'} ({reason})")
            self.progress(f"subgoal {index + 1}/{len(self.plan)} attempt {attempt}: {'ok' if ok else 'failed'} - {reason}")
            self._request_memory()
            if ok:
                return
            if end.scene_changed and attempt < budgets.attempts_per_subgoal:
                self._maybe_replan("attempts_exhausted", "the monitor reported a changed scene")
        self._maybe_replan("attempts_exhausted", f"subgoal '{subgoal.description}' failed "
                           f"{budgets.attempts_per_subgoal} attempts")

    def _assess(self, subgoal: Subgoal, end: AttemptEnd) -> tuple[bool, str, VerdictSource]:
        measured = measured_verdict(subgoal, end.before.state, end.now.state)
        if measured is not None and not measured.success:
            return False, measured.reason, "measured"
        if self.config.ablated("no-verifier"):
            return end.reason == "done", f"executor claim ({end.reason})", "executor"
        if end.reason in ("cycle_budget", "corrections"):
            return False, f"attempt ended: {end.reason}", "budget"
        claim = end.claim if end.reason == "done" else f"interrupted ({end.reason}): {'; '.join(end.alerts[-2:])}"
        verdict = self.call(verifier_request(self.instruction, subgoal, end.before, end.now, claim,
                                             self.evidence + end.alerts, self.memory.latest()))
        return verdict.success, verdict.reason, "model"

    def _request_memory(self) -> None:
        # The measured motion log since the last request, then what was concluded from it.
        new = self.motion_log[self._motion_cursor:] + self.evidence[self._memory_cursor:]
        self._motion_cursor, self._memory_cursor = len(self.motion_log), len(self.evidence)
        self.memory.request(new, [s.description for s in self.plan], self.instruction)

    def checkpoint(self, attempt: Attempt) -> None:
        """The top of an executor cycle: hand the loop's state to the checkpoint sink, if any."""
        if self._checkpoint is None:
            return
        assert self._first_obs is not None
        self._checkpoint(HarnessSnapshot(
            cycle=self.cycles + 1, seq=len(self.log.events), instruction=self.instruction, plan=list(self.plan),
            done_count=self.done_count, replans=self.replans, vlm_calls=self.caller.calls,
            elapsed_wall_s=round(time.monotonic() - self._t0, 3), evidence=list(self.evidence),
            motion_log=list(self.motion_log), memory_cursor=self._memory_cursor, motion_cursor=self._motion_cursor,
            memory=self.memory.state(), first_state=self._first_obs.state, attempt=attempt.state()))

    def _restore(self, point: ResumePoint) -> None:
        """A fork: the loop's state from `point`, announced by a plan event saying where it came from."""
        s = point.snapshot
        self.instruction, self.plan, self.done_count, self.replans = s.instruction, list(s.plan), s.done_count, s.replans
        self.cycles, self.caller.calls = s.cycle - 1, s.vlm_calls
        self.evidence, self.motion_log = list(s.evidence), list(s.motion_log)
        self._memory_cursor, self._motion_cursor = s.memory_cursor, s.motion_cursor
        self.memory.restore(s.memory)
        self._first_obs = point.first_obs
        self.log.emit(PlanPayload(subgoals=_planned(self.plan), replan=False, instruction=self.instruction,
                                  kept=self.done_count, reason=f"forked from episode {point.origin.episode_id} "
                                  f"at cycle {point.origin.cycle}"))
        self.progress(f"fork of {point.origin.episode_id} at cycle {point.origin.cycle}: subgoal "
                      f"{s.attempt.index + 1}/{len(self.plan)} attempt {s.attempt.attempt}")
        if point.instruction:
            self.operator.change_prompt(point.instruction)

    def _on_operator_command(self, kind: str, text: str) -> None:
        self.log.emit(OperatorCommandPayload(command=kind, text=text))

    # ---- plumbing used by Attempt ----------------------------------------------------
    def sim_time(self) -> float:
        return float(self._sim_clock())

    def memory_note(self) -> str:
        return self.memory.latest()

    def call(self, request: VLMRequest[T]) -> T:
        self.check_operator()
        try:
            value = self.caller.call(request, abandon=self._stopped).value
        except CallAbandoned:
            self.check_operator()  # the stop that abandoned the call ends the episode
            raise
        except VLMError as err:
            raise EpisodeEnd("failed", "vlm_error", f"{request.role}: {err}") from None
        self.check_operator()
        return value

    def observe(self) -> Observation:
        obs = self.robot.observe()
        self._emit_frames(obs)
        if obs.state.fault:
            raise EpisodeEnd("failed", "robot_fault", obs.state.fault)
        return obs

    def observe_for_monitor(self) -> Observation:
        """What the Monitor looks at: the latest published observation where the embodiment
        publishes while it moves (`LiveView`), else a fresh one. New observations are frames too,
        so viewers see the scene between cycles; one already emitted is not emitted again."""
        robot = self.robot
        obs = robot.observe_latest(MONITOR_MAX_AGE_S) if isinstance(robot, LiveView) else robot.observe()
        self._emit_frames(obs)
        return obs

    def emit_frames(self, obs: Observation) -> None:
        """Hand an observation's camera frames to the frame sink (a `frame` event each), unless it
        was the last one emitted; any thread (an embodiment's recorder calls it from its own)."""
        self._emit_frames(obs)

    def _emit_frames(self, obs: Observation) -> None:
        if self.frame_sink is None or not self.config.keyframe_every_cycle or self.log.closed:
            return
        with self._frames_lock:  # the main loop and the monitor thread both emit
            if obs is self._last_emitted:
                return
            self._last_emitted = obs
        for name in obs.frames:
            event = self.log.emit(FramePayload(camera=name, t_sim_frame=obs.frames[name].t_sim))
            self.frame_sink(event.seq, name, obs)

    def check_operator(self) -> None:
        if self.operator.estopped:
            raise EpisodeEnd("stopped", "emergency_stop", "emergency stop pressed")
        reason = self.operator.stop_requested
        if reason is not None:
            raise EpisodeEnd("stopped", "operator_stop", reason)

    def hold_for_operator(self) -> bool:
        """A defined point: hold while the operator has the arm (`harness.takeover`); whether one did."""
        return hold(self)

    def check_budgets(self) -> None:
        self.check_operator()
        elapsed = time.monotonic() - self._t0
        if elapsed > self.config.budgets.wall_clock_s:
            raise EpisodeEnd("finished", "wall_clock_budget", f"{elapsed:.0f} s > {self.config.budgets.wall_clock_s:.0f} s")

    def fail(self, status: EndStatus, failure: FailureReason, detail: str) -> NoReturn:
        raise EpisodeEnd(status, failure, detail)


def _planned(plan: list[Subgoal]) -> list[PlannedSubgoal]:
    return [PlannedSubgoal(description=s.description, target=s.target, success_criterion=s.success_criterion,
                           expects_holding=s.expects_holding) for s in plan]


class _SubgoalRestart(_Replan):
    """The instruction changed: the plan was already rewritten; continue from the new plan."""

    def __init__(self) -> None:
        super().__init__("")
