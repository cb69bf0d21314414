"""Success predicates over simulator state: inside or on a receiver, released, at rest.

They read measured simulator state only, never the agent's claims.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from sim.catalog import get_entry

Relation = Literal["in", "on"]

REST_SPEED_MM_S = 15.0
_INSIDE_MARGIN_MM = 3.0


@dataclass(frozen=True)
class BodyState:
    """What a predicate needs of one body (mm, degrees, mm/s)."""

    pos_mm: tuple[float, float, float]
    yaw_deg: float
    speed_mm_s: float
    touching_gripper: bool


@dataclass(frozen=True)
class PlacementCheck:
    inside: bool
    released: bool
    at_rest: bool

    @property
    def success(self) -> bool:
        return self.inside and self.released and self.at_rest

    def explain(self) -> str:
        if self.success:
            return "inside the receiver, released and at rest"
        missing = [name for name, ok in (("inside the receiver", self.inside), ("released", self.released),
                                         ("at rest", self.at_rest)) if not ok]
        return "not " + ", not ".join(missing)


def in_receiver_frame(obj: BodyState, receiver: BodyState) -> tuple[float, float, float]:
    """The object's position in the receiver's own frame (receiver origin at its floor centre)."""
    dx = obj.pos_mm[0] - receiver.pos_mm[0]
    dy = obj.pos_mm[1] - receiver.pos_mm[1]
    c, s = math.cos(math.radians(-receiver.yaw_deg)), math.sin(math.radians(-receiver.yaw_deg))
    return (c * dx - s * dy, s * dx + c * dy, obj.pos_mm[2] - receiver.pos_mm[2])


def check_placement(obj_catalog: str, obj: BodyState, receiver_catalog: str, receiver: BodyState,
                    relation: Relation) -> PlacementCheck:
    """Is the object's footprint centre within the receiver's inner region, its bottom resting
    on (not far above) the receiver floor, released by the gripper, and at rest?

    `obj.pos_mm` is the object's origin, the centre of its footprint (bottom face).
    """
    rec = get_entry(receiver_catalog)
    half_h = get_entry(obj_catalog).half_extents_mm[2]
    x, y, z_bottom = in_receiver_frame(obj, receiver)
    assert rec.inner_half_mm is not None, f"{receiver_catalog} is not a receiver"
    ix, iy = rec.inner_half_mm
    if rec.round_inner:
        within = math.hypot(x, y) <= ix - _INSIDE_MARGIN_MM
    else:
        within = abs(x) <= ix - _INSIDE_MARGIN_MM and abs(y) <= iy - _INSIDE_MARGIN_MM
    floor = rec.floor_top_mm
    # "in": resting inside, bottom near the floor (it may lean on a wall: allow half its height).
    # "on": resting on the receiver's top surface (a plate's floor is its top).
    tolerance = max(15.0, half_h) if relation == "in" else 15.0
    resting_height = floor - 5.0 <= z_bottom <= floor + tolerance
    return PlacementCheck(inside=within and resting_height, released=not obj.touching_gripper,
                          at_rest=obj.speed_mm_s <= REST_SPEED_MM_S)
