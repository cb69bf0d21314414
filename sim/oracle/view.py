"""What the oracle reads: a privileged, read-only view of the simulator state (mm, degrees)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from sim.catalog import CatalogEntry
from sim.tasks.predicates import BodyState, Relation

if TYPE_CHECKING:
    from sim.tasks.judge import GoalCheck
    from sim.world import WorldSnapshot


@dataclass(frozen=True)
class ObjectView:
    name: str
    entry: CatalogEntry
    pos_mm: tuple[float, float, float]
    yaw_deg: float
    speed_mm_s: float
    touching_gripper: bool

    @property
    def label(self) -> str:
        return self.name.replace("_", " ")

    @property
    def top_mm(self) -> float:
        return self.pos_mm[2] + self.entry.height_mm

    def body(self) -> BodyState:
        h = math.radians(self.yaw_deg) / 2
        return BodyState(self.pos_mm, (math.cos(h), 0.0, 0.0, math.sin(h)), self.entry.half_extents_mm[2],
                         self.speed_mm_s, self.touching_gripper)


@dataclass(frozen=True)
class OracleScene:
    """Ground truth at one instant: every scene item, the tool point, the gripper."""

    objects: dict[str, ObjectView]
    tcp_mm: tuple[float, float, float]
    finger_axis: tuple[float, float, float]  # world direction the fingers close along
    gap_mm: float
    holding: str | None  # the object held between both pads, if any
    t_sim: float
    world: WorldSnapshot | None = None  # the full privileged snapshot, for the task's own judge
    judged: GoalCheck | None = None  # the task's predicate on this snapshot (the goal in force)

    def obj(self, name: str) -> ObjectView:
        return self.objects[name]

    def placement(self, target: str, receiver: str, relation: Relation) -> GoalCheck:
        """The task's own predicate for this placement (privileged: the oracle's Verifier)."""
        from sim.tasks.judge import judge_tree, simple_goal

        fixture = receiver in self.objects and self.objects[receiver].entry.kind == "fixture"
        if self.judged is not None and (receiver not in self.objects or target not in self.objects or fixture):
            # a region, a fixture part or a fixture (on the cabinet is on its top region, not within
            # 30 mm of its origin): the task's own goal says what counts
            return self.judged
        assert self.world is not None, "an OracleScene built without its WorldSnapshot cannot judge placements"
        return judge_tree(self.world, simple_goal(target, receiver, relation, self.world))

    def tallest_top_mm(self, exclude: tuple[str, ...] = ()) -> float:
        tops = [o.top_mm for n, o in self.objects.items() if n not in exclude]
        return max(tops, default=0.0)

    def xy_distance(self, name: str) -> float:
        o = self.objects[name]
        return math.hypot(o.pos_mm[0] - self.tcp_mm[0], o.pos_mm[1] - self.tcp_mm[1])
