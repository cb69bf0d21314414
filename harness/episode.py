"""The episode loop (paper section 3.4): plan, then per subgoal attempts of observe -> propose ->
execute -> record, an assessment at every attempt end, and advance, retry or end."""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass

from harness.actions import Proposal, describe_action
from harness.caller import RoleCaller
from harness.config import EpisodeConfig
from harness.controller import Controller
from harness.errors import SafetyViolation, VLMError
from harness.events import EventLog, EventSink
from harness.operator import OperatorChannel
from harness.result import EpisodeResult, EpisodeStatus
from harness.robot import ActionOutcome, CancelToken, Robot
from harness.roles.executor import CycleRecord, executor_request
from harness.roles.planner import Subgoal, planner_request
from harness.roles.verifier import verifier_request
from harness.state import Observation
from harness.verification import measured_verdict
from harness.vlm.protocol import VLM

FrameSink = Callable[[int, str, Observation], None]
ProgressFn = Callable[[str], None]


class _End(Exception):
    def __init__(self, status: EpisodeStatus, failure: str | None, detail: str = "") -> None:
        super().__init__(detail or failure or status)
        self.status, self.failure, self.detail = status, failure, detail


@dataclass
class _AttemptEnd:
    reason: str  # "done" | "cycle_budget" | "corrections" | "blocked"
    claim: str
    before: Observation
    now: Observation


class Episode:
    """One episode of one instruction on one robot with one backend. Call `run()` once."""

    def __init__(self, robot: Robot, backend: VLM, instruction: str, config: EpisodeConfig | None = None, *,
                 episode_id: str | None = None, sinks: list[EventSink] | None = None,
                 operator: OperatorChannel | None = None, controller: Controller | None = None,
                 frame_sink: FrameSink | None = None, progress: ProgressFn | None = None,
                 per_role: dict[str, VLM] | None = None, sim_clock: Callable[[], float] | None = None) -> None:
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
        self.controller = controller or Controller(robot, self.config.envelope)
        self.caller = RoleCaller(backend, self.log, per_role)
        self.frame_sink = frame_sink
        self.progress = progress or (lambda _line: None)
        self.cycles = 0
        self.replans = 0
        self.plan: list[Subgoal] = []
        self.done_count = 0
        self.evidence: list[str] = []
        self._t0 = 0.0

    # ---- public -----------------------------------------------------------------------
    def run(self) -> EpisodeResult:
        self._t0 = time.monotonic()
        self.log.emit("episode_start", instruction=self.instruction, backend=self.backend.name,
                      oracle=self.backend.is_oracle, config=self.config.model_dump(mode="json"),
                      robot=self.robot.name)
        status: EpisodeStatus = "finished"
        failure: str | None = None
        detail = ""
        agent_done = False
        try:
            self._run_plan()
            agent_done = True
        except _End as end:
            status, failure, detail = end.status, end.failure, end.detail
        result = EpisodeResult(
            episode_id=self.id, instruction=self.instruction, status=status, agent_done=agent_done,
            failure=failure, failure_detail=detail, cycles=self.cycles, vlm_calls=self.caller.calls,
            wall_time_s=round(time.monotonic() - self._t0, 3), sim_time_s=round(self._sim_clock(), 3),
            subgoals_done=self.done_count, subgoals_total=len(self.plan), replans=self.replans,
            backend=self.backend.name, oracle=self.backend.is_oracle,
        )
        self.log.emit("episode_end", **result.model_dump(mode="json"))
        return result

    # ---- plan level -------------------------------------------------------------------
    def _run_plan(self) -> None:
        obs = self._observe()
        self.plan = self._make_plan(obs)
        while self.done_count < len(self.plan):
            subgoal = self.plan[self.done_count]
            if self._run_subgoal(subgoal, self.done_count):
                self.done_count += 1
                continue
            raise _End("finished", "attempts_exhausted", f"subgoal '{subgoal.description}' failed "
                       f"{self.config.budgets.attempts_per_subgoal} attempts")
        if not self.config.ablated("no-verifier"):
            obs = self._observe()
            verdict = self._call(verifier_request(self.instruction, None, None, obs, "all subgoals done", self.evidence))
            self.log.emit("verdict", scope="task", success=verdict.success, reason=verdict.reason, source="model")
            if not verdict.success:
                raise _End("finished", "task_check_failed", verdict.reason)

    def _make_plan(self, obs: Observation) -> list[Subgoal]:
        if self.config.ablated("no-planner"):
            plan = [Subgoal(description=self.instruction, target="", success_criterion=f"the task is done: {self.instruction}")]
        else:
            plan = self._call(planner_request(self.instruction, obs)).subgoals
        self.log.emit("plan", subgoals=[s.model_dump() for s in plan], replan=False)
        self.progress(f"plan: {' -> '.join(s.description for s in plan)}")
        return list(plan)

    def _run_subgoal(self, subgoal: Subgoal, index: int) -> bool:
        budgets = self.config.budgets
        for attempt in range(1, budgets.attempts_per_subgoal + 1):
            self.log.emit("subgoal_start", index=index, attempt=attempt, description=subgoal.description,
                          success_criterion=subgoal.success_criterion)
            end = self._run_attempt(subgoal, index, attempt)
            ok, reason, source = self._assess(subgoal, end)
            self.log.emit("verdict", scope="subgoal", index=index, attempt=attempt, success=ok, reason=reason,
                          source=source, attempt_end=end.reason)
            self.log.emit("subgoal_end", index=index, attempt=attempt, success=ok, reason=reason)
            self.evidence.append(f"subgoal {index + 1} attempt {attempt}: {'succeeded' if ok else 'failed'} ({reason})")
            self.progress(f"subgoal {index + 1}/{len(self.plan)} attempt {attempt}: {'ok' if ok else 'failed'} - {reason}")
            if ok:
                return True
        return False

    def _assess(self, subgoal: Subgoal, end: _AttemptEnd) -> tuple[bool, str, str]:
        measured = measured_verdict(subgoal, end.before.state, end.now.state)
        if measured is not None and not measured.success:
            return False, measured.reason, "measured"
        if self.config.ablated("no-verifier"):
            return end.reason == "done", f"executor claim ({end.reason})", "executor"
        if end.reason != "done":
            return False, f"attempt ended: {end.reason}", "budget"
        verdict = self._call(verifier_request(self.instruction, subgoal, end.before, end.now, end.claim, self.evidence))
        return verdict.success, verdict.reason, "model"

    # ---- attempt level ----------------------------------------------------------------
    def _run_attempt(self, subgoal: Subgoal, index: int, attempt: int) -> _AttemptEnd:
        budgets = self.config.budgets
        history: list[CycleRecord] = []
        before = self._observe()
        now = before
        refusals = 0
        for _ in range(budgets.cycles_per_attempt):
            self._check_budgets()
            self.cycles += 1
            now = self._observe()
            request = executor_request(self.instruction, subgoal, now, history, self.config.envelope,
                                       evidence=self.evidence, history_len=self.config.history_len)
            proposal: Proposal = self._call(request)
            self.log.emit("proposal", index=index, attempt=attempt, cycle=self.cycles,
                          proposal=proposal.model_dump(mode="json"))
            record, refused = self._execute(proposal)
            history.append(record)
            self.progress(record.line())
            if refused:
                refusals += 1
                if refusals > budgets.executor_corrections:
                    return _AttemptEnd("corrections", proposal.assessment, before, self._observe())
                continue
            refusals = 0
            if proposal.done:
                return _AttemptEnd("done", proposal.assessment, before, self._observe())
        return _AttemptEnd("cycle_budget", "", before, self._observe())

    def _execute(self, proposal: Proposal) -> tuple[CycleRecord, bool]:
        if proposal.command is None:
            return CycleRecord(self.cycles, proposal.assessment, "nothing", "no motion"), False
        cancel = CancelToken()
        self.operator.set_active(cancel)
        try:
            outcome = self.controller.execute(proposal.command, cancel, self._on_action)
        except SafetyViolation as err:
            self.log.emit("proposal_rejected", cycle=self.cycles, error=str(err))
            return CycleRecord(self.cycles, proposal.assessment, "", "", error=str(err)), True
        finally:
            self.operator.set_active(None)
        actions = ", ".join(describe_action(a) for a in proposal.command.actions)
        if outcome.status == "fault":
            raise _End("failed", "robot_fault", outcome.message)
        self._check_operator()
        return CycleRecord(self.cycles, proposal.assessment, actions, outcome.summary()), False

    def _on_action(self, phase: str, index: int, description: str, outcome: ActionOutcome | None) -> None:
        if phase == "start":
            self.log.emit("action_start", cycle=self.cycles, index=index, action=description)
            return
        assert isinstance(outcome, ActionOutcome)
        self.log.emit("action_end", cycle=self.cycles, index=index, action=description, status=outcome.status,
                      moved_mm=list(outcome.moved_mm), rotated_deg=outcome.rotated_deg,
                      gripper_width_mm=outcome.gripper_width_mm, holding=outcome.holding,
                      duration_s=outcome.duration_s, message=outcome.message)

    # ---- plumbing ---------------------------------------------------------------------
    def _call(self, request):  # type: ignore[no-untyped-def]
        self._check_operator()
        try:
            value = self.caller.call(request).value
        except VLMError as err:
            raise _End("failed", "vlm_error", f"{request.role}: {err}") from None
        self._check_operator()
        return value

    def _observe(self) -> Observation:
        obs = self.robot.observe()
        if self.frame_sink is not None and self.config.keyframe_every_cycle:
            for name in obs.frames:
                event = self.log.emit("frame", camera=name, t_sim_frame=obs.frames[name].t_sim)
                self.frame_sink(event.seq, name, obs)
        if obs.state.fault:
            raise _End("failed", "robot_fault", obs.state.fault)
        return obs

    def _check_operator(self) -> None:
        if self.operator.estopped:
            raise _End("stopped", "emergency_stop", "emergency stop pressed")
        reason = self.operator.stop_requested
        if reason is not None:
            raise _End("stopped", "operator_stop", reason)

    def _check_budgets(self) -> None:
        self._check_operator()
        elapsed = time.monotonic() - self._t0
        if elapsed > self.config.budgets.wall_clock_s:
            raise _End("finished", "wall_clock_budget", f"{elapsed:.0f} s > {self.config.budgets.wall_clock_s:.0f} s")

