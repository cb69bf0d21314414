"""What each role is asked, as data: one model per role beside the prose the model reads.

Real models read only the messages a role builder renders. A backend that answers from
structure (the oracle, `harness.testing.ScriptedVLM`, a user's test double) reads these fields
instead of string keys, so a renamed field is a type error in every backend at once.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from harness.roles.subgoal import Subgoal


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


class ExecutorInput(_Input):
    role: Literal["executor"] = "executor"
    instruction: str
    subgoal: Subgoal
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


class VerifierInput(_Input):
    role: Literal["verifier"] = "verifier"
    instruction: str
    subgoal: Subgoal | None = None

    @property
    def task_level(self) -> bool:
        """True for the task-level completion check (no subgoal)."""
        return self.subgoal is None


class MemoryInput(_Input):
    role: Literal["memory"] = "memory"
    instruction: str
    log: tuple[str, ...] = ()
    last_note: str = ""


class LocatorInput(_Input):
    role: Literal["locator"] = "locator"
    target: str
    cameras: tuple[str, ...] = ()


RoleInput = PlannerInput | ReplannerInput | ExecutorInput | MonitorInput | VerifierInput | MemoryInput | LocatorInput
