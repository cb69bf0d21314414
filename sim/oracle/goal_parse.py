"""Read a free-text instruction against the scene's item names (the oracle's privileged parse)."""

from __future__ import annotations

import re

from sim.catalog import get_entry
from sim.tasks.predicates import Relation

ALIASES: dict[str, tuple[str, ...]] = {
    "ketchup_bottle": ("ketchup",),
    "wooden_tray": ("tray",),
    "bbq_sauce": ("barbecue sauce", "bbq"),
    "chocolate_pudding": ("pudding",),
    "alphabet_soup": ("soup",),
    "cream_cheese": ("cheese",),
    "salad_dressing": ("dressing",),
}


def _phrases(name: str) -> tuple[str, ...]:
    return (name.replace("_", " "), *ALIASES.get(name, ()))


def parse_goal(text: str, items: list[str]) -> tuple[str, str, Relation] | None:
    """(target, receiver, relation) for an instruction such as 'put the mug on the plate instead',
    or None when it does not name one graspable object and one receiver in this scene. When
    several are named, the last object mentioned before the receiver and the last receiver win
    ('leave the X, put the Y in the Z' picks Y and Z); text after 'instead of' is ignored."""
    low = " " + re.sub(r"[^a-z ]", " ", text.lower()) + " "
    low = re.split(r" instead of | rather than | not in the | not on the ", low)[0] + " "
    found: list[tuple[int, str]] = []
    for name in items:
        positions = [m.start() for p in _phrases(name) for m in re.finditer(rf" {re.escape(p)} ", low)]
        if positions:
            found.append((max(positions), name))
    found.sort()
    receivers = [(i, n) for i, n in found if get_entry(n).kind == "receiver"]
    if not receivers:
        return None
    r_pos, receiver = receivers[-1]
    objects = [(i, n) for i, n in found if get_entry(n).kind == "object" and i < r_pos] or \
              [(i, n) for i, n in found if get_entry(n).kind == "object"]
    if not objects:
        return None
    before = low[:r_pos]
    relation: Relation = "on" if before.rstrip().endswith((" on the", " onto the", " on top of the", " on")) else "in"
    return objects[-1][1], receiver, relation
