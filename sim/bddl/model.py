"""The typed, frozen model of a LIBERO BDDL problem (what `sim.bddl.parser` builds).

Names are LIBERO's: instance names (`akita_black_bowl_1`), categories (`akita_black_bowl`),
region names as LIBERO's parser keys them, `<target>_<region>` (`main_table_plate_region`,
`wooden_cabinet_1_top_region`). Lengths are LIBERO's metres in the frame of the region's target
(the table's centre for `main_table`, the floor origin for `floor`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Predicate = Literal["On", "In", "Open", "Close", "TurnOn", "TurnOff"]
PREDICATE_ARITY: dict[Predicate, int] = {"On": 2, "In": 2, "Open": 1, "Close": 1, "TurnOn": 1, "TurnOff": 1}
"""The predicates the reader understands (LIBERO matches them case-insensitively: `Turnon`)."""

InstanceKind = Literal["fixture", "object"]


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle x0 y0 x1 y1 (LIBERO's `:ranges` entry), x0 <= x1, y0 <= y1."""

    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    @property
    def corners(self) -> tuple[tuple[float, float], ...]:
        return ((self.x0, self.y0), (self.x1, self.y0), (self.x1, self.y1), (self.x0, self.y1))

    def shifted(self, dx: float, dy: float) -> Rect:
        return Rect(self.x0 + dx, self.y0 + dy, self.x1 + dx, self.y1 + dy)

    def scaled(self, k: float) -> Rect:
        return Rect(self.x0 * k, self.y0 * k, self.x1 * k, self.y1 * k)

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.x0, self.y0, self.x1, self.y1)


@dataclass(frozen=True)
class Region:
    """One `:regions` entry. `name` is the local name (`top_region`), `target` the fixture or
    object it belongs to (`wooden_cabinet_1`, `main_table`). `ranges` are rectangles in the
    target's frame (only workspace regions have them); `yaw_rotation` is LIBERO's (lo, hi) yaw
    range in radians, None when absent; `extra` keeps other keys (`:rgba`) as raw words."""

    name: str
    target: str
    ranges: tuple[Rect, ...] = ()
    yaw_rotation: tuple[float, float] | None = None
    extra: tuple[tuple[str, tuple[str, ...]], ...] = ()
    line: int = 0

    @property
    def full_name(self) -> str:
        """The name atoms use: `<target>_<name>`, as LIBERO's parser keys its regions."""
        return f"{self.target}_{self.name}"


@dataclass(frozen=True)
class Instance:
    """A fixture or object: instance name and LIBERO category (`akita_black_bowl`)."""

    name: str
    category: str
    kind: InstanceKind


@dataclass(frozen=True)
class Atom:
    predicate: Predicate
    args: tuple[str, ...]
    line: int = 0

    def render(self) -> str:
        return f"({self.predicate} {' '.join(self.args)})"


@dataclass(frozen=True)
class And:
    items: tuple[Formula, ...]

    def render(self) -> str:
        return "(And " + " ".join(f.render() for f in self.items) + ")"


@dataclass(frozen=True)
class Or:
    items: tuple[Formula, ...]

    def render(self) -> str:
        return "(Or " + " ".join(f.render() for f in self.items) + ")"


@dataclass(frozen=True)
class Not:
    item: Formula

    def render(self) -> str:
        return f"(Not {self.item.render()})"


Formula = Atom | And | Or | Not


def atoms_of(formula: Formula) -> tuple[Atom, ...]:
    """Every atom in a formula, in order."""
    if isinstance(formula, Atom):
        return (formula,)
    if isinstance(formula, Not):
        return atoms_of(formula.item)
    return tuple(a for item in formula.items for a in atoms_of(item))


@dataclass(frozen=True)
class DroppedRegion:
    """A region whose target the file never declares and that nothing references (LIBERO's goal
    files carry `bowl_drainer_1` regions without a bowl drainer; LIBERO finds no site for them
    and skips them). Kept so the summary can say what was left out."""

    region: Region
    reason: str


@dataclass(frozen=True)
class BddlProblem:
    source: str
    problem_name: str
    domain: str
    language: str
    regions: tuple[Region, ...]
    fixtures: tuple[Instance, ...]
    objects: tuple[Instance, ...]
    obj_of_interest: tuple[str, ...]
    init: tuple[Atom, ...]
    goal: Formula
    dropped_regions: tuple[DroppedRegion, ...] = ()
    extra_sections: tuple[str, ...] = ()

    @property
    def instances(self) -> tuple[Instance, ...]:
        return self.fixtures + self.objects

    def instance(self, name: str) -> Instance | None:
        return next((i for i in self.instances if i.name == name), None)

    def region(self, full_name: str) -> Region | None:
        return next((r for r in self.regions if r.full_name == full_name), None)

    @property
    def goal_atoms(self) -> tuple[Atom, ...]:
        return atoms_of(self.goal)
