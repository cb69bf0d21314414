"""Local subgoals of a pick-and-place episode, each with a measure over privileged simulator
state: how far from done (`remaining`, mm, lower is better) and whether its criterion holds.

The phases of moving a target T onto/into a receiver R: reach above T, lower the open fingers
around T, close on T, lift T, carry T over R, put T down on/in R and let go. `active(snap)` says
which phase a state is in; counterfactual subgoals name another object of the scene (reach it,
carry T over it) or the opposite phase (lift while lowering). Every label the builder writes is
decided from these measures on `WorldSnapshot`s, never from the images.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from sim.world import WorldSnapshot

Kind = Literal["reach", "descend", "grasp", "lift", "carry", "place"]
PHASES: tuple[Kind, ...] = ("reach", "descend", "grasp", "lift", "carry", "place")
ALIGNED_MM = 20.0  # tool over an object (horizontal)
OVER_MM = 30.0  # held object over the receiver (horizontal)
LIFTED_MM = 30.0  # held object this far above where it rested
ADVANCE_MM = 10.0  # a measure that improved this much advanced its subgoal
WORSE_MM = 10.0  # a measure that got this much worse did not (counterfactual negatives)


def words(name: str) -> str:
    """'akita_black_bowl_1' -> 'akita black bowl'; 'wine_rack_1_top_region' -> 'wine rack top'."""
    text = re.sub(r"_\d+(?=_|$)", "", name).removesuffix("_region").removesuffix("_side")
    return text.replace("_", " ")


def center(snap: WorldSnapshot, name: str) -> tuple[float, float, float]:
    """An object's centre, or a region's (mm)."""
    if name in snap.objects:
        c = snap.obj(name).body().center_mm
        return float(c[0]), float(c[1]), float(c[2])
    region = snap.regions.get(name) or snap.regions.get(f"{name}_region")
    if region is None:
        raise KeyError(f"{name!r} is neither a scene object nor a region")
    return region.center_mm


def top_mm(snap: WorldSnapshot, name: str) -> float:
    o = snap.obj(name)
    return o.position_mm[2] + 2.0 * o.half_extents_mm[2]


def aligned_mm(snap: WorldSnapshot, name: str) -> float:
    """How near (horizontally) the tool must be to an object's centre to be over it: wide objects
    (a bowl, grasped at its rim) allow their half width."""
    hx, hy, _ = snap.obj(name).half_extents_mm
    return max(ALIGNED_MM, min(hx, hy) + 10.0)


def xy_dist(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


@dataclass(frozen=True)
class LocalSubgoal:
    """One local subgoal: its text, its observable criterion, and its measures."""

    kind: Kind
    target: str
    receiver: str = ""
    relation: str = "on"
    rest_z_mm: float = 0.0  # the target's resting height (lift)
    placed: Callable[[WorldSnapshot], bool] | None = None  # place: the task's predicate
    receiver_label: str = ""  # what the text calls the receiver (its measure may use a region)

    @property
    def key(self) -> str:
        return f"{self.kind}:{self.target}" + (f":{self.receiver}" if self.receiver else "")

    @property
    def text(self) -> str:
        t, r = words(self.target), words(self.receiver_label or self.receiver)
        return {"reach": f"move the open gripper above the {t}",
                "descend": f"lower the open gripper around the {t}",
                "grasp": f"close the gripper on the {t}",
                "lift": f"lift the {t} off the table",
                "carry": f"carry the {t} over the {r}",
                "place": f"put the {t} down {self.relation} the {r} and let go of it"}[self.kind]

    @property
    def criterion(self) -> str:
        t, r = words(self.target), words(self.receiver_label or self.receiver)
        return {"reach": f"the open, empty gripper is directly above the {t}",
                "descend": f"the {t} is between the open fingers",
                "grasp": f"the {t} is held between the closed fingers",
                "lift": f"the {t} is held clear of the table",
                "carry": f"the {t} is held directly above the {r}",
                "place": f"the {t} rests {self.relation} the {r}, released by the gripper"}[self.kind]

    def remaining(self, s: WorldSnapshot) -> float:
        """How far from done, in mm (lower is better)."""
        if self.kind == "reach":
            return xy_dist(s.tcp_pos_mm, center(s, self.target))
        if self.kind == "descend":
            return s.tcp_pos_mm[2] - top_mm(s, self.target)
        if self.kind == "grasp":
            return 0.0 if s.holding == self.target else s.gripper_gap_mm
        if self.kind == "lift":
            return -center(s, self.target)[2]
        if self.kind == "carry":
            return xy_dist(center(s, self.target), center(s, self.receiver))
        return center(s, self.target)[2] + (0.0 if s.holding != self.target else 100.0)

    def done(self, s: WorldSnapshot) -> bool:
        held = s.holding == self.target
        if self.kind == "reach":
            return s.holding is None and self.remaining(s) < aligned_mm(s, self.target) and s.tcp_pos_mm[2] > top_mm(s, self.target)
        if self.kind == "descend":
            return s.holding is None and xy_dist(s.tcp_pos_mm, center(s, self.target)) < aligned_mm(s, self.target) \
                and s.tcp_pos_mm[2] < top_mm(s, self.target) - 10.0
        if self.kind == "grasp":
            return held
        if self.kind == "lift":
            o = s.obj(self.target)
            return held and "table" not in o.contacts and o.position_mm[2] > self.rest_z_mm + LIFTED_MM
        if self.kind == "carry":
            return held and self.remaining(s) < OVER_MM
        return self.placed is not None and self.placed(s)

    def advanced(self, s0: WorldSnapshot, s1: WorldSnapshot) -> bool:
        """Whether t0 -> t1 clearly advanced it (the measure improved, or its criterion came true)."""
        if self.done(s1) and not self.done(s0):
            return True
        if self.kind == "grasp":
            return False
        if self.kind == "descend" and xy_dist(s1.tcp_pos_mm, center(s1, self.target)) > OVER_MM:
            return False
        return self.remaining(s0) - self.remaining(s1) >= ADVANCE_MM

    def regressed(self, s0: WorldSnapshot, s1: WorldSnapshot) -> bool:
        """Whether t0 -> t1 clearly did not advance it: the measure got worse by WORSE_MM, and
        its criterion did not come true."""
        return not self.done(s1) and self.remaining(s1) - self.remaining(s0) >= WORSE_MM


class Phases:
    """The phases of one pick-and-place task (`placed`: the task's own predicate)."""

    def __init__(self, target: str, receiver: str, relation: str, rest_z_mm: float,
                 placed: Callable[[WorldSnapshot], bool], receiver_label: str = "") -> None:
        self.target, self.receiver = target, receiver
        self.by_kind = {k: LocalSubgoal(k, target, receiver if k in ("carry", "place") else "", relation,
                                        rest_z_mm, placed if k == "place" else None,
                                        receiver_label if k in ("carry", "place") else "") for k in PHASES}

    def active(self, s: WorldSnapshot) -> LocalSubgoal | None:
        """The phase a state is in (None once the task's predicate holds)."""
        p = self.by_kind
        if p["place"].done(s):
            return None
        if s.holding != self.target:
            if xy_dist(s.tcp_pos_mm, center(s, self.target)) > aligned_mm(s, self.target):
                return p["reach"]
            return p["grasp"] if p["descend"].done(s) else p["descend"]
        if not p["lift"].done(s) and p["carry"].remaining(s) > OVER_MM:
            return p["lift"]
        return p["place"] if p["carry"].done(s) else p["carry"]

    def counterfactuals(self, s: WorldSnapshot, others: list[str]) -> list[LocalSubgoal]:
        """Subgoals a transition may be paired with that it does not serve: reaching for another
        object, carrying the target over another object, lifting another object, and lifting
        the target (against a descent). The builder keeps one only where its measure says so."""
        out = [LocalSubgoal("reach", o) for o in others if o in s.objects]
        out += [LocalSubgoal("carry", self.target, o) for o in others]
        out += [LocalSubgoal("lift", o, rest_z_mm=s.obj(o).position_mm[2]) for o in others if o in s.objects]
        out.append(self.by_kind["lift"])
        return out
