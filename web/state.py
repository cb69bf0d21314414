"""What an episode looks like at one moment, folded from its events (live or replayed).

`EpisodeState.apply(event)` is a pure reducer over typed events (`harness.events.Event`); a
wire record (the JSON the server sends and stores) is parsed into one first, upgraded if it
was written by an older event schema. So the live view and a replay at time t are the same
state built from the same record, and every handler reads typed payload fields.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from harness.actions import Action, MoveAction, describe_action
from harness.events import (
    ActionEndPayload,
    ActionStartPayload,
    AlertPayload,
    BodyPose,
    EpisodeEndPayload,
    EpisodeStartPayload,
    Event,
    EventSchemaError,
    FramePayload,
    InterventionPayload,
    MemoryNotePayload,
    OperatorCommandPayload,
    PlanPayload,
    PromptChangePayload,
    ProposalPayload,
    ProposalRejectedPayload,
    SceneDescriptionPayload,
    ScenePosesPayload,
    SubgoalEndPayload,
    SubgoalStartPayload,
    TakeoverPayload,
    TargetEstimatePayload,
    VerdictPayload,
    VLMCallPayload,
    parse_event,
)
from harness.geometry import AXIS_VECTORS, MOVE_VECTORS
from harness.status import TERMINAL_STATUSES

TERMINAL: tuple[str, ...] = TERMINAL_STATUSES
LOG_LEN = 30


def action_path(start_mm: Sequence[float], actions: Sequence[Action]) -> list[list[float]]:
    """Tool waypoints (mm, base frame) of a proposed batch: `start` then one point per move."""
    points = [[float(v) for v in start_mm]]
    for action in actions:
        if not isinstance(action, MoveAction):
            continue
        vec = MOVE_VECTORS[action.direction] if action.direction else AXIS_VECTORS.get(str(action.axis))
        if vec is None:
            continue
        last = points[-1]
        points.append([last[i] + vec[i] * action.distance_mm for i in range(3)])
    return points


@dataclass
class Subgoal:
    description: str
    target: str
    status: str = "pending"  # pending | active | done | failed
    attempts: int = 0
    reason: str = ""


@dataclass(frozen=True)
class ProposalLine:
    """One Executor answer (or a refused one) as the proposal panel shows it."""

    cycle: int
    assessment: str
    done: bool
    actions: list[str]


@dataclass
class EpisodeState:
    episode_id: str = ""
    instruction: str = ""
    status: str = "waiting"
    end: EpisodeEndPayload | None = None
    failure: str | None = None
    failure_detail: str = ""
    t_wall: float = 0.0
    t_sim: float = 0.0
    last_seq: int = -1
    scene: SceneDescriptionPayload | None = None
    scene_seq: int = -1
    poses: dict[str, BodyPose] = field(default_factory=dict)
    poses_seq: int = -1
    poses_t_sim: float = -1.0  # the sim time of the latest poses (the live stream's may be newer)
    tool_mm: list[float] | None = None
    plan: list[Subgoal] = field(default_factory=list)
    replans: int = 0
    plan_reason: str = ""
    cycles: int = 0
    proposals: deque[ProposalLine] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    path_mm: list[list[float]] = field(default_factory=list)
    path_seq: int = -1
    actions: deque[str] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    alerts: deque[AlertPayload] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    verdicts: deque[VerdictPayload] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    memory_note: str = ""
    latency: dict[str, list[float]] = field(default_factory=dict)  # role -> [calls, total_s, last_s, failures]
    target: TargetEstimatePayload | None = None
    target_seq: int = -1
    frames: dict[str, int] = field(default_factory=dict)  # camera -> seq of its latest frame event
    operator_log: deque[str] = field(default_factory=lambda: deque(maxlen=LOG_LEN))
    unreadable: int = 0  # records this dashboard could not read (e.g. from a newer event schema)
    backend: str = ""
    oracle: bool = False

    def apply(self, event: Event | Mapping[str, Any]) -> None:
        if not isinstance(event, Event):
            record = event
            try:
                event = parse_event(record)
            except (ValidationError, EventSchemaError) as err:
                self.unreadable += 1
                self.operator_log.append(f"unreadable event {record.get('seq')}: {str(err).splitlines()[0]}")
                return
        if event.seq <= self.last_seq:
            return
        self.last_seq, seq = event.seq, event.seq
        self.episode_id = event.episode_id
        self.t_wall, self.t_sim = event.t_wall, event.t_sim
        p = event.payload
        match p:
            case EpisodeStartPayload():
                self.instruction, self.backend, self.oracle = p.instruction, p.backend, p.oracle
                self.status = "running"
            case SceneDescriptionPayload():
                self.scene, self.scene_seq = p, seq
            case ScenePosesPayload():
                self._on_poses(p, seq)
            case PlanPayload():
                self.plan = [Subgoal(s.description, s.target) for s in p.subgoals]
                if p.replan:
                    self.replans += 1
                    self.plan_reason = p.reason
                if p.instruction:
                    self.instruction = p.instruction
            case SubgoalStartPayload():
                sg = self._subgoal(p.index)
                if sg is not None:
                    sg.status, sg.attempts = "active", p.attempt
            case SubgoalEndPayload():
                sg = self._subgoal(p.index)
                if sg is not None:
                    sg.status, sg.reason = ("done" if p.success else "failed"), p.reason
                self.path_mm, self.path_seq = [], seq
            case ProposalPayload():
                self._on_proposal(p, seq)
            case ProposalRejectedPayload():
                self.proposals.append(ProposalLine(p.cycle, f"rejected: {p.error}", False, []))
            case ActionStartPayload():
                self.actions.append(f"▶ {p.action}")
            case ActionEndPayload():
                self.actions.append(f"■ {p.action}: {p.status}")
                if "tcp" not in self.poses and self.tool_mm is not None:
                    self.tool_mm = [a + b for a, b in zip(self.tool_mm, p.moved_mm, strict=True)]
            case AlertPayload():
                if p.level != "none":
                    self.alerts.append(p)
                if p.level == "stop":
                    self.path_mm, self.path_seq = [], seq
            case VerdictPayload():
                self.verdicts.append(p)
            case MemoryNotePayload():
                if p.ok and p.note:
                    self.memory_note = p.note
            case VLMCallPayload():
                self._on_vlm_call(p)
            case TargetEstimatePayload():
                self.target, self.target_seq = p, seq
            case FramePayload():
                self.frames[p.camera] = seq
            case PromptChangePayload():
                self.instruction = p.new
                self.operator_log.append(f"prompt: {p.new}")
            case OperatorCommandPayload():
                self.operator_log.append(f"{p.command} {p.text}".strip())
            case InterventionPayload():
                self.operator_log.append(f"intervention: {p.description}")
            case TakeoverPayload():
                self.operator_log.append(_takeover_line(p))
            case EpisodeEndPayload():
                self.end, self.status = p, p.status
                self.failure, self.failure_detail = p.failure, p.failure_detail
                self.path_mm, self.path_seq = [], seq

    # ---- the handlers with more than a line or two ------------------------------------------
    def _on_poses(self, p: ScenePosesPayload, seq: int) -> None:
        self.poses.update(p.bodies)
        self.poses_seq, self.poses_t_sim = seq, self.t_sim
        tcp = self.poses.get("tcp")
        if tcp is not None:
            self.tool_mm = list(tcp.pos_mm)

    def _subgoal(self, index: int) -> Subgoal | None:
        return self.plan[index] if 0 <= index < len(self.plan) else None

    def _on_proposal(self, p: ProposalPayload, seq: int) -> None:
        actions = list(p.proposal.command.actions) if p.proposal.command is not None else []
        self.cycles = max(self.cycles, p.cycle)
        self.proposals.append(ProposalLine(p.cycle, p.proposal.assessment, p.proposal.done,
                                           [describe_action(a) for a in actions]))
        self.path_mm = action_path(self.tool_mm, actions) if self.tool_mm is not None and actions else []
        self.path_seq = seq

    def _on_vlm_call(self, p: VLMCallPayload) -> None:
        stats = self.latency.setdefault(p.role, [0, 0.0, 0.0, 0])
        latency = p.latency_s or 0.0
        stats[0] += 1
        stats[1] += latency
        stats[2] = latency
        if not p.ok:
            stats[3] += 1

    def set_status(self, status: str, detail: Mapping[str, Any] | None = None) -> None:
        """A status message from the service (it outranks the record: a crash has no episode_end).
        `detail` is the message itself: its `failure` and `failure_detail` fill in for a missing end."""
        self.status = status
        if detail is not None and self.end is None and status in TERMINAL:
            failure = detail.get("failure")
            self.failure = None if failure is None else str(failure)
            self.failure_detail = str(detail.get("failure_detail") or "")

    @property
    def ended(self) -> bool:
        return self.status in TERMINAL


def _takeover_line(p: TakeoverPayload) -> str:
    """The operator log's line for a takeover event."""
    if p.phase == "jog":
        return f"jog {p.action}: " + ("accepted" if p.accepted else f"refused ({p.message})")
    return f"takeover {p.phase}: {p.message}".rstrip(": ")
