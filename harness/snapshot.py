"""The harness's part of a cycle snapshot: everything the episode loop needs to continue from the
top of one executor cycle (plan, memory, evidence, counters, the attempt in progress).

`Episode` hands a `HarnessSnapshot` to its `checkpoint` sink at the top of every executor cycle
(after the budget and prompt checks, before the cycle's observation); the embodiment's side adds
its own state (`sim.episode_snapshot`). A fork (`ResumePoint`) starts an `Episode` from one: the
loop re-enters the same attempt of the same subgoal with the same history, target estimate,
Monitor alerts and memory, and runs the attempt's remaining cycles. Observations are not stored
here (images are large): the embodiment re-renders the attempt's `before` and the episode's first
observation from its own snapshots and the measured `RobotState`s stored here replace theirs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from harness.grounding import TargetEstimate
from harness.roles.executor import CycleRecord
from harness.roles.subgoal import Subgoal
from harness.state import Observation, RobotState

SNAPSHOT_FORMAT = 1


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class AlertState(_Frozen):
    role: str
    level: str
    category: str
    message: str
    attempt_key: str


class MonitorState(_Frozen):
    """The attempt's Monitor: its alerts so far and the measured motion lines it has seen."""

    alerts: list[AlertState] = Field(default_factory=list)
    recent: list[str] = Field(default_factory=list)


class MemoryState(_Frozen):
    """The Memory writer: the accepted note, the log it folds in, and any request still pending
    (`requested` > `covered`: a write was due or in flight; a fork makes it again)."""

    note: str = ""
    plan: list[str] = Field(default_factory=list)
    instruction: str = ""
    lines: list[str] = Field(default_factory=list)
    covered: int = 0
    requested: int = 0


class TrackerState(_Frozen):
    """An attempt's target tracker (`harness.targeting.TargetTracker`)."""

    label: str
    relocate_every: int = 0
    asked: bool = False
    alerts_seen: int = 0
    located_cycle: int = -1
    estimate: TargetEstimate | None = None
    reading_boxes: dict[str, tuple[float, float, float, float]] | None = None
    """The last Locator reading's target boxes per camera (None: no reading yet)."""
    reading_others: list[str] = Field(default_factory=list)


class AttemptState(_Frozen):
    """The subgoal attempt in progress: which one, since which cycle, and what it has done."""

    index: int = Field(ge=0)
    attempt: int = Field(ge=1)
    first_cycle: int = Field(ge=1, description="the executor cycle this attempt began with")
    history: list[CycleRecord] = Field(default_factory=list)
    refusals: int = 0
    tracker: TrackerState
    monitor: MonitorState | None = None
    before: RobotState = Field(description="the measured state at the attempt's start (its `before`)")


class HarnessSnapshot(_Frozen):
    """The loop's state at the top of executor cycle `cycle` (1-based): that cycle has not run."""

    format: int = SNAPSHOT_FORMAT
    cycle: int = Field(ge=1)
    seq: int = Field(ge=0, description="the event log's length when taken: the seq of the next event")
    instruction: str
    plan: list[Subgoal]
    done_count: int = 0
    replans: int = 0
    vlm_calls: int = 0
    elapsed_wall_s: float = 0.0
    evidence: list[str] = Field(default_factory=list)
    motion_log: list[str] = Field(default_factory=list)
    memory_cursor: int = 0
    motion_cursor: int = 0
    memory: MemoryState = MemoryState()
    first_state: RobotState = Field(description="the measured state of the episode's first observation")
    attempt: AttemptState


CheckpointSink = Callable[[HarnessSnapshot], None]
"""Called on the episode's main thread at the top of every executor cycle."""


@dataclass(frozen=True)
class ForkOrigin:
    """Which stored episode and cycle a fork starts from."""

    episode_id: str
    cycle: int


@dataclass(frozen=True)
class ResumePoint:
    """Where a forked `Episode` starts: the harness snapshot and the two observations it refers to,
    re-rendered by the embodiment (their measured states replaced by the snapshot's)."""

    snapshot: HarnessSnapshot
    first_obs: Observation
    before: Observation
    origin: ForkOrigin
    instruction: str | None = None
    """A new instruction from the fork point on, given as an operator's prompt change at once (the
    resumed attempt ends, and the Replanner rewrites the plan from the current state)."""


__all__ = ["SNAPSHOT_FORMAT", "AlertState", "AttemptState", "CheckpointSink", "ForkOrigin", "HarnessSnapshot",
           "MemoryState", "MonitorState", "ResumePoint", "TrackerState"]
