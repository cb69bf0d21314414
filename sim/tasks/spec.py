"""Tasks as data: an instruction, a seeded layout sampler and a success predicate."""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.catalog import get_entry
from sim.tasks.layout import Placement, sample_layout
from sim.tasks.predicates import Relation


@dataclass(frozen=True)
class TaskSpec:
    """A pick-and-place task of the LIBERO kind.

    `target` and `receiver` are catalog names (and instance names in the scene); `relation`
    says whether success means inside ("in") or on top of ("on") the receiver. `source` names
    the LIBERO task the task is modelled on.
    """

    id: str
    instruction: str
    suite: str
    target: str
    receiver: str
    relation: Relation
    distractors: tuple[str, ...] = ()
    source: str = ""
    tags: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        for name in (self.target, self.receiver, *self.distractors):
            get_entry(name)  # raises with the valid names
        if get_entry(self.target).kind != "object":
            raise ValueError(f"task {self.id}: target {self.target!r} is not a graspable object")
        if get_entry(self.receiver).kind != "receiver":
            raise ValueError(f"task {self.id}: receiver {self.receiver!r} is not a receiver")

    def layout(self, seed: int) -> list[Placement]:
        return sample_layout(seed, self.target, self.receiver, self.distractors)

    def describe(self) -> dict[str, object]:
        return {
            "id": self.id,
            "instruction": self.instruction,
            "suite": self.suite,
            "target": self.target,
            "receiver": self.receiver,
            "relation": self.relation,
            "distractors": list(self.distractors),
            "source": self.source,
        }
