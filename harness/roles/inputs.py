"""What each role is asked, as data: one model per role beside the prose the model reads.

Real models read only the messages a role builder renders. A backend that answers from
structure (the oracle, `harness.testing.ScriptedVLM`, a user's test double) reads these fields
instead of string keys, so a renamed field is a type error in every backend at once.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from harness.roles.subgoal import Subgoal
from harness.state import RobotState, Vec3


class _Input(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class PlannerInput(_Input):
    role: Literal["planner"] = "planner"
    instruction: str


class ReplannerInput(_Input):
    role: Literal["replanner"] = "replanner"
    instruction: str
    reason: str
    finished: tuple[Subgoal, ...] = ()
    remaining: tuple[Subgoal, ...] = ()
    previous_instruction: str = ""


class TargetView(_Input):
    """What grounding says about the subgoal's target, as the Executor is told it this cycle.

    `offset_mm` is target minus tool, from the tool pose measured for this cycle (never a pose
    from an earlier cycle). `located` is False when the Locator's boxes could not be turned
    into a position (fewer than two views, no depth); the position fields are then None.
    """

    label: str
    located: bool
    position_mm: Vec3 | None = None
    offset_mm: Vec3 | None = None
    uncertainty_mm: float | None = None
    disagreement_mm: float | None = None
    views: tuple[str, ...] = ()
    cycle_located: int = 0
    """The executor cycle whose images the estimate comes from."""


class ExecutorInput(_Input):
    """Everything the Executor's prompt states, as fields: a backend that acts on these (the
    perception-mode oracle) knows exactly what a model is told, nothing more."""

    role: Literal["executor"] = "executor"
    instruction: str
    subgoal: Subgoal
    robot: RobotState
    target: TargetView | None = None
    memory_note: str = ""
    evidence: tuple[str, ...] = ()
    history: tuple[str, ...] = ()
    last_error: str = ""

    @property
    def first_cycle(self) -> bool:
        """True on the first cycle of an attempt (no history yet)."""
        return not self.history


class MonitorInput(_Input):
    role: Literal["motion_supervisor", "scene_monitor"]
    instruction: str
    subgoal: Subgoal
    running: str = ""
    recent: tuple[str, ...] = ()
    motions: int = 0
    finished: bool = False
    """True when `running` has already completed (the synchronous schedule's after-action check)."""


class VerifierInput(_Input):
    role: Literal["verifier"] = "verifier"
    instruction: str
    subgoal: Subgoal | None = None
    claim: str = ""
    memory_note: str = ""
    has_before: bool = False


class MemoryInput(_Input):
    role: Literal["memory"] = "memory"
    instruction: str
    log: tuple[str, ...] = ()
    last_note: str = ""


class LocatorInput(_Input):
    role: Literal["locator"] = "locator"
    target: str
    cameras: tuple[str, ...] = ()

