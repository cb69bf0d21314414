"""The judge: a task's goal (a BDDL goal tree, or target/receiver/relation) over a WorldSnapshot.

Placements use `sim.tasks.predicates` (LIBERO's On and In, plus released and at rest);
articulations read the fixture's joint against LIBERO's thresholds (`ARTICULATION`).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.bddl.mapping import AllOf, AnyOf, GoalSpec, GoalTree, NoneOf
from sim.catalog import get_entry
from sim.fixtures import DRAWER_CLOSED_Q_M, DRAWER_LEVELS, DRAWER_OPEN_Q_M, KNOB_JOINT, KNOB_OFF_RAD, KNOB_ON_RAD
from sim.tasks.predicates import (
    PlacementCheck,
    RegionBox,
    in_receiver,
    in_region,
    on_object,
    on_region,
    receiver_inside,
)
from sim.world import WorldSnapshot

DRAWER_JOINTS = {f"{level}_region": f"{level}_level" for level in DRAWER_LEVELS}
"""A cabinet drawer region -> its slide joint."""
ARTICULATION: dict[str, dict[str, tuple[str, float]]] = {
    # LIBERO's WoodenCabinet: open when the slide is below -0.14 m, closed above 0.0 m (range -0.16..0.01)
    "wooden_cabinet": {"open": ("<", DRAWER_OPEN_Q_M), "closed": (">", DRAWER_CLOSED_Q_M)},
    # LIBERO's FlatStove: on at a knob angle of 0.5 rad or more, off below 0.0 rad (range -0.005..2.1)
    "flat_stove": {"on": (">=", KNOB_ON_RAD), "off": ("<", KNOB_OFF_RAD)},
}


@dataclass(frozen=True)
class GoalCheck:
    """The verdict on a whole goal, with one line per atom."""

    success: bool
    lines: tuple[str, ...]

    def explain(self) -> str:
        return "; ".join(self.lines)


def simple_goal(target: str, receiver: str, relation: str, snap: WorldSnapshot) -> GoalSpec:
    """A target/receiver/relation goal (the own and adaptive suites' goals, and instruction
    changes) as a goal atom on the receiver: On it, or in it by `in_receiver` (the paper's tray
    criterion). LIBERO's BDDL goals keep LIBERO's In(region) (`check_placement` on a region)."""
    del snap  # the receiver's region is looked up when the goal is judged
    return GoalSpec("in" if relation == "in" else "on", object=target, receiver=receiver)


def check_placement(snap: WorldSnapshot, spec: GoalSpec, workspace: dict[str, RegionBox] | None = None) -> PlacementCheck:
    assert spec.object is not None
    obj = snap.obj(spec.object)
    if spec.receiver is not None:
        rec = snap.obj(spec.receiver)
        if spec.relation == "on":
            return on_object(obj.body(), obj.name, rec.body(), rec.name)
        return in_receiver(obj.body(), receiver_region(snap, spec.receiver))
    assert spec.region is not None
    region = snap.regions.get(spec.region) or (workspace or {}).get(spec.region)
    if region is None:
        known = sorted({*snap.regions, *(workspace or {})})
        raise ValueError(f"goal names region {spec.region!r}, which the scene does not have; regions: {', '.join(known)}")
    return on_region(obj.body(), region) if spec.relation == "on" else in_region(obj.body(), region)


def receiver_region(snap: WorldSnapshot, receiver: str) -> RegionBox:
    """A receiver's inside: its LIBERO contain region where its model has one (the basket, the
    tray), else its catalog inner region from floor to wall top (the bowls)."""
    region = snap.regions.get(f"{receiver}_contain_region")
    if region is not None:
        return region
    rec = snap.obj(receiver)
    entry = get_entry(rec.catalog)
    if entry.inner_half_mm is None:
        raise ValueError(f"{receiver} ({rec.catalog}) has no inside to be in")
    return receiver_inside(rec.name, rec.body(), entry.inner_half_mm, entry.floor_top_mm, entry.height_mm)


def articulation_joint(subject: str) -> tuple[str, str]:
    """(fixture instance, joint name `<instance>/<joint>`) that a BDDL articulation subject reads:
    a drawer region's slide (`wooden_cabinet_1_top_region`), else the fixture's knob (`flat_stove_1`)."""
    for site, joint in DRAWER_JOINTS.items():
        if subject.endswith("_" + site):
            owner = subject[: -len(site) - 1]
            return owner, f"{owner}/{joint}"
    return subject, f"{subject}/{KNOB_JOINT}"


def articulation_state(snap: WorldSnapshot, subject: str) -> tuple[str, float, str]:
    """(fixture model, joint value, joint name) of a drawer region or a switchable fixture."""
    owner, name = articulation_joint(subject)
    if name not in snap.joints:
        raise ValueError(f"{subject!r}: no joint {name!r} in the scene; fixture joints: {', '.join(sorted(snap.joints))}")
    return get_entry(snap.obj(owner).catalog).asset, snap.joints[name], name  # a variant reads as its model


def check_articulation(snap: WorldSnapshot, spec: GoalSpec) -> tuple[bool, str]:
    assert spec.subject is not None and spec.state is not None
    model, q, joint = articulation_state(snap, spec.subject)
    op, limit = ARTICULATION[model][spec.state]
    ok = {"<": q < limit, ">": q > limit, ">=": q >= limit}[op]
    return ok, f"{spec.subject} {'is' if ok else 'is not'} {spec.state} ({joint} = {q:.3f}, LIBERO: {op} {limit:g})"


def judge_tree(snap: WorldSnapshot, tree: GoalTree, workspace: dict[str, RegionBox] | None = None) -> GoalCheck:
    """LIBERO's goal semantics: And of atoms (Or, Not as written)."""
    if isinstance(tree, GoalSpec):
        if tree.relation == "articulation":
            ok, line = check_articulation(snap, tree)
            return GoalCheck(ok, (line,))
        check = check_placement(snap, tree, workspace)
        return GoalCheck(check.success, (f"{tree.describe()}: {check.explain()}",))
    if isinstance(tree, NoneOf):
        inner = judge_tree(snap, tree.item, workspace)
        return GoalCheck(not inner.success, tuple(f"not: {line}" for line in inner.lines))
    parts = [judge_tree(snap, item, workspace) for item in tree.items]
    ok = all(p.success for p in parts) if isinstance(tree, AllOf) else any(p.success for p in parts)
    assert isinstance(tree, AllOf | AnyOf)
    return GoalCheck(ok, tuple(line for p in parts for line in p.lines))
