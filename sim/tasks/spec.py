"""Tasks as data: an instruction, a seeded layout sampler and a success predicate."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

from harness.config import Budgets
from sim.catalog import get_entry
from sim.conveyor import ConveyorSpec
from sim.tasks.intervention_spec import InterventionSpec
from sim.tasks.layout import Placement, conveyor_layout, sample_layout, seed_riders
from sim.tasks.predicates import Relation

if TYPE_CHECKING:
    from sim.bddl.mapping import GoalTree, MappedTask
    from sim.robot import Clock
    from sim.tasks.predicates import RegionBox

BASE_WALL_CLOCK_S = Budgets().wall_clock_s  # the base suites: the paper's 450 s setting
ONLINE_WALL_CLOCK_S = 600.0  # the online (adaptive) suites: "a 600 s wall-clock budget" (appendix F)
ONLINE_SUITES = frozenset({"scene_shift", "prompt_shift", "dynamic_manipulation", "dynamic_reasoning"})
"""The paper's online evaluation (appendix F): its episodes run on the realtime clock by default."""
SETTLE_STEPS = 10  # control periods the scene gets to come to rest before it is judged (appendix F: 10 ...)
DYNAMIC_SETTLE_STEPS = 32  # ... and 32 for the dynamic suites


@dataclass(frozen=True)
class TaskSpec:
    """A pick-and-place task of the LIBERO kind.

    `target` and `receiver` are catalog names (and instance names in the scene); `relation`
    says whether success means inside ("in") or on top of ("on") the receiver. `source` names
    the LIBERO task the task is modelled on.

    Adaptive tasks (paper appendix F) add `interventions` (triggered scene or prompt shifts, see
    sim.tasks.interventions), a `second_receiver` and `extra_targets` that the layout places
    because an intervention can redirect the goal to them.

    `wall_clock_s` is the task's episode budget, used when the episode's config sets none
    (`sim.env.episode_config`): 450 s for the base suites, 600 s for the online suites.

    A LIBERO task (`libero` set: the mapped BDDL problem, see sim.tasks.libero) takes its scene,
    layout and goal from the problem: `target` and `receiver` are then instance names (or, for
    the receiver, a region name), `items` its fixtures and objects, and success is the BDDL goal
    (`goal_tree`) judged with LIBERO's predicates. `perturbation` records what a LIBERO-PRO
    condition changed (None: the base condition).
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
    interventions: tuple[InterventionSpec, ...] = ()
    second_receiver: str | None = None
    extra_targets: tuple[str, ...] = ()
    wall_clock_s: float = BASE_WALL_CLOCK_S
    libero: MappedTask | None = field(default=None, compare=False, repr=False)
    perturbation: dict[str, object] | None = field(default=None, compare=False)
    looks: dict[str, object] = field(default_factory=dict, compare=False, repr=False)
    environment: object | None = field(default=None, compare=False, repr=False)
    conveyor: ConveyorSpec | None = field(default=None, compare=False)
    settle_steps: int = SETTLE_STEPS
    """Control periods (50 ms) the scene settles after the episode before the predicate judges it."""
    """A belt the target and the distractors ride (its riders are placed per seed: `belt`)."""

    def __post_init__(self) -> None:
        if not self.wall_clock_s > 0:
            raise ValueError(f"task {self.id}: wall_clock_s must be > 0, not {self.wall_clock_s!r}")
        if self.libero is not None:
            return  # validated by the BDDL reader and sim.tasks.libero
        for name in self.items:
            get_entry(name)  # raises with the valid names
        if not get_entry(self.target).graspable:
            raise ValueError(f"task {self.id}: target {self.target!r} is not a graspable object")
        if not get_entry(self.receiver).is_receiver:
            raise ValueError(f"task {self.id}: receiver {self.receiver!r} is not a receiver")
        if self.second_receiver is not None and not get_entry(self.second_receiver).is_receiver:
            raise ValueError(f"task {self.id}: second receiver {self.second_receiver!r} is not a receiver")
        for name in self.extra_targets:
            if not get_entry(name).graspable:
                raise ValueError(f"task {self.id}: extra target {name!r} is not a graspable object")
        if len(set(self.items)) != len(self.items):
            raise ValueError(f"task {self.id}: an item appears twice in {self.items}")
        for iv in self.interventions:
            missing = iv.items() - set(self.items)
            if missing:
                raise ValueError(f"task {self.id}: intervention {iv.describe()!r} names {sorted(missing)}, "
                                 f"which the layout does not place")

    @property
    def clock(self) -> Clock:
        """The clock an episode of this task runs on unless told: "realtime" (physics keeps running
        while the models think) for the online suites, "paused" for the base suites."""
        return "realtime" if self.suite in ONLINE_SUITES else "paused"

    @property
    def arena(self) -> str:
        return self.libero.arena if self.libero is not None else "table"

    @property
    def initial_joints(self) -> dict[str, float]:
        """Fixture joints at the start (a LIBERO task's `(:init (Open ...))`)."""
        if self.libero is None:
            return {}
        from sim.tasks.libero_layout import initial_joints

        return initial_joints(self.libero)

    @property
    def goal_tree(self) -> GoalTree | None:
        """The BDDL goal of a LIBERO task; None for a target/receiver/relation task."""
        return self.libero.goal if self.libero is not None else None

    @cached_property
    def workspace_regions(self) -> dict[str, RegionBox]:
        """A LIBERO task's table regions (for goals such as On(plate, stove_front_region))."""
        if self.libero is None:
            return {}
        from sim.tasks.libero_layout import workspace_boxes

        return workspace_boxes(self.libero)

    @property
    def items(self) -> tuple[str, ...]:
        """Every item the layout places (instance names; they equal catalog names outside LIBERO tasks)."""
        if self.libero is not None:
            return tuple(i.name for i in (*self.libero.fixtures, *self.libero.objects))
        second = (self.second_receiver,) if self.second_receiver else ()
        return (self.target, self.receiver, *second, *self.extra_targets, *self.distractors)

    def layout(self, seed: int) -> list[Placement]:
        if self.libero is not None:
            from sim.tasks.libero_layout import sample_bddl_layout

            return sample_bddl_layout(self.libero, seed)
        belt = self.belt(seed)
        if belt is not None:
            return conveyor_layout(seed, belt, (self.receiver, *((self.second_receiver,) if self.second_receiver else ())))
        if self.second_receiver is None and not self.extra_targets:
            return sample_layout(seed, self.target, self.receiver, self.distractors)
        return sample_layout(seed, self.target, self.receiver, self.distractors,
                             second_receiver=self.second_receiver, extra_targets=self.extra_targets)

    def belt(self, seed: int) -> ConveyorSpec | None:
        """The task's belt with its riders (the target, the extra targets and the distractors)
        where `seed` starts them; None for a task without one."""
        if self.conveyor is None:
            return None
        return seed_riders(self.conveyor, (self.target, *self.extra_targets, *self.distractors), seed)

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
            "interventions": [iv.describe() for iv in self.interventions],
            "wall_clock_s": self.wall_clock_s,
            "goal": None if self.libero is None else self.libero.describe()["goal_text"],
            "perturbation": self.perturbation,
        }
