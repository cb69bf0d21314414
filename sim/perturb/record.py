"""What `apply` returns: the perturbed problem, what goes beside it into the scene, and a record
of exactly what changed (for run logs and results)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from sim.bddl import BddlProblem
from sim.perturb.spec import PerturbKind
from sim.perturb.variants import EnvironmentVariant, ObjectVariant


@dataclass(frozen=True)
class PlacementSwap:
    """Two instances exchanged their `:init` placements (rendered atoms, before and after)."""

    first: str
    second: str
    first_before: str
    first_after: str
    second_before: str
    second_after: str


@dataclass(frozen=True)
class PerturbationRecord:
    """One applied condition. `changed` names what differs from the base task, from: language,
    goal, obj_of_interest, init (the problem) and objects, environment (the scene)."""

    task: str
    kind: PerturbKind
    index: int
    description: str
    changed: tuple[str, ...]
    instruction_before: str
    instruction_after: str
    goal_before: str
    goal_after: str
    obj_of_interest_before: tuple[str, ...]
    obj_of_interest_after: tuple[str, ...]
    swaps: tuple[PlacementSwap, ...] = ()
    replacements: tuple[tuple[str, str], ...] = ()  # (instance, variant name)
    environment: str | None = None  # the EnvironmentVariant's name
    notes: tuple[str, ...] = ()  # approximations and data repairs that apply to this condition

    @property
    def spec_text(self) -> str:
        return f"{self.kind}:{self.index}"

    def to_json(self) -> dict[str, object]:
        return {
            "task": self.task, "perturb": self.spec_text, "kind": self.kind, "index": self.index,
            "description": self.description, "changed": list(self.changed),
            "instruction": {"before": self.instruction_before, "after": self.instruction_after},
            "goal": {"before": self.goal_before, "after": self.goal_after},
            "obj_of_interest": {"before": list(self.obj_of_interest_before), "after": list(self.obj_of_interest_after)},
            "swaps": [vars(s).copy() for s in self.swaps],
            "replacements": {inst: v for inst, v in self.replacements},
            "environment": self.environment, "notes": list(self.notes),
        }


@dataclass(frozen=True)
class Perturbed:
    """The perturbed task: `problem` to map and check goals against; `object_variants` (instance ->
    variant) and `environment` for the scene builder (`sim.perturb.scene`); `record` for the log."""

    problem: BddlProblem
    record: PerturbationRecord
    object_variants: Mapping[str, ObjectVariant] = field(default_factory=dict)
    environment: EnvironmentVariant | None = None
