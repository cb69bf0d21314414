"""Success predicates with LIBERO's meaning, over measured simulator state (never the agent's claim).

LIBERO (`libero/envs/object_states`, `predicates`) defines:
- On(a, b), b an object: b's origin is not above a's, a and b touch, and their centres are
  within 30 mm in the horizontal plane (`check_ontop`).
- On(a, region), a region site: a's position, in the site's frame, lies over the site's extent
  and between the site's top - 5 mm and 100 mm above it; for a fixture's region (the cabinet's
  top, the stove's cooking zone), a also touches that fixture (`SiteObjectState.check_ontop`).
- In(a, region): a's position lies inside the site's box (its bottom lowered by 10 mm)
  (`in_box`); a site has no contact test.
MotorMind keeps these tests and adds, for every placement, that the object is released (no part
of the gripper touches it) and at rest: a task is done when the robot has let go. "a's position"
is the centre of a's bounding box (its origin in our frames is the bottom of its footprint; a
centre is what LIBERO's scanned-object origins approximate), so a bottle lying across a tray's
wall is judged by where its middle is. For a receiver without a LIBERO region (the bowls, the
tray), "in" is the paper's tray criterion (appendix F, success criteria), used for all of them:
the centre inside the receiver's oriented inner region (floor to wall top), the receiver bearing
the object's weight from below (`in_receiver`; a thing stacked on another in the tray, or lying
across its wall onto the table, is not in it), released and at rest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Relation = Literal["in", "on"]

REST_SPEED_MM_S = 15.0
SUPPORT_FRACTION = 0.5
""""In" a receiver: the receiver gives at least this share of the upward force that holds the object
up (of all its contacts' together, not of its weight: a box still settling in the tray is held up by
the tray alone while the force on it swings around its weight)."""
ONTOP_XY_MM = 30.0  # LIBERO check_ontop: 0.03 m
UNDER_BELOW_MM = 5.0  # LIBERO under(): total_size[2] - 0.005
UNDER_ABOVE_MM = 100.0  # LIBERO under(): other_height = 0.10
IN_BOX_LOWER_MM = 10.0  # LIBERO in_box(): lb[2] -= 0.01


def quat_matrix(q: tuple[float, float, float, float]) -> NDArray[np.float64]:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@dataclass(frozen=True)
class BodyState:
    """What a predicate needs of one body: its origin (bottom centre of its footprint, mm), its
    orientation, half height, speed (mm/s), whether any gripper part touches it, and the names of
    the other items ("table", "robot") it touches."""

    pos_mm: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    half_height_mm: float = 0.0
    speed_mm_s: float = 0.0
    touching_gripper: bool = False
    contacts: frozenset[str] = field(default_factory=frozenset)
    support_n: Mapping[str, float] = field(default_factory=dict)
    """Upward force (N) each thing it touches exerts on it; `weight_n` its weight (N)."""
    weight_n: float = 0.0

    @property
    def center_mm(self) -> NDArray[np.float64]:
        return np.asarray(self.pos_mm, float) + quat_matrix(self.quat_wxyz)[:, 2] * self.half_height_mm

    @property
    def yaw_deg(self) -> float:
        w, x, y, z = self.quat_wxyz
        return math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


@dataclass(frozen=True)
class RegionBox:
    """An oriented box region (a LIBERO site, a table region, a receiver's inside): centre (mm),
    rotation (world from region), half sizes (mm), and the fixture or object it belongs to
    (`owner`, None for the table's regions)."""

    name: str
    center_mm: tuple[float, float, float]
    rotation: tuple[tuple[float, ...], ...]
    half_mm: tuple[float, float, float]
    owner: str | None = None

    def local(self, point_mm: NDArray[np.float64]) -> NDArray[np.float64]:
        r = np.asarray(self.rotation, float)
        return r.T @ (np.asarray(point_mm, float) - np.asarray(self.center_mm, float))

    def contains(self, point_mm: NDArray[np.float64], lower_mm: float = IN_BOX_LOWER_MM) -> bool:
        """LIBERO's in_box: inside the box, its bottom lowered by `lower_mm` (world z)."""
        r = np.abs(np.asarray(self.rotation, float))
        ext = r @ np.asarray(self.half_mm, float)  # LIBERO takes |R| @ size as the world-axis extent
        c = np.asarray(self.center_mm, float)
        lo, hi = c - ext, c + ext
        lo[2] -= lower_mm
        p = np.asarray(point_mm, float)
        return bool(np.all(p > lo) and np.all(p < hi))

    def contains_oriented(self, point_mm: NDArray[np.float64], lower_mm: float = IN_BOX_LOWER_MM) -> bool:
        """Inside the box in its own frame (a turned tray's footprint, not its world-axis
        extent), its bottom lowered by `lower_mm`."""
        d = self.local(point_mm)
        hx, hy, hz = self.half_mm
        return bool(abs(d[0]) < hx and abs(d[1]) < hy and -hz - lower_mm < d[2] < hz)

    def under(self, point_mm: NDArray[np.float64]) -> bool:
        """LIBERO's under: over the box's extent, between its top - 5 mm and 100 mm above that."""
        d = self.local(point_mm)
        hx, hy, hz = self.half_mm
        return bool(hz - UNDER_BELOW_MM < d[2] < hz + UNDER_ABOVE_MM and abs(d[0]) < hx and abs(d[1]) < hy)


@dataclass(frozen=True)
class PlacementCheck:
    """One placement test: where it is (`inside`: the relation holds), released, at rest, and why."""

    inside: bool
    released: bool
    at_rest: bool
    detail: str = ""

    @property
    def success(self) -> bool:
        return self.inside and self.released and self.at_rest

    def explain(self) -> str:
        if self.success:
            return "placed, released and at rest" + (f" ({self.detail})" if self.detail else "")
        missing = [name for name, ok in (("placed", self.inside), ("released", self.released),
                                         ("at rest", self.at_rest)) if not ok]
        return "not " + ", not ".join(missing) + (f" ({self.detail})" if self.detail else "")


def _finish(obj: BodyState, ok: bool, detail: str) -> PlacementCheck:
    return PlacementCheck(ok, not obj.touching_gripper, obj.speed_mm_s <= REST_SPEED_MM_S, detail)


def on_object(obj: BodyState, obj_name: str, receiver: BodyState, receiver_name: str) -> PlacementCheck:
    """LIBERO's On(obj, receiver) for an object receiver (check_ontop), released and at rest."""
    dxy = math.dist(obj.center_mm[:2], receiver.center_mm[:2])
    touching = receiver_name in obj.contacts
    above = receiver.pos_mm[2] <= obj.pos_mm[2]
    ok = touching and above and dxy < ONTOP_XY_MM
    why = [] if ok else [w for w, bad in ((f"not touching the {receiver_name}", not touching),
                                          ("below it", not above),
                                          (f"centres {dxy:.0f} mm apart (LIBERO: < {ONTOP_XY_MM:.0f})",
                                           dxy >= ONTOP_XY_MM)) if bad]
    return _finish(obj, ok, "; ".join(why) if why else f"centres {dxy:.0f} mm apart")


def on_region(obj: BodyState, region: RegionBox) -> PlacementCheck:
    """LIBERO's On(obj, region site): over the region, just above it, touching its owner fixture."""
    over = region.under(obj.center_mm if region.owner is not None else np.asarray(obj.pos_mm, float))
    touching = region.owner is None or region.owner in obj.contacts
    ok = over and touching
    why = [w for w, bad in ((f"not over {region.name}", not over),
                            (f"not touching the {region.owner}", not touching)) if bad]
    return _finish(obj, ok, "; ".join(why) if why else f"over {region.name}")


def in_region(obj: BodyState, region: RegionBox) -> PlacementCheck:
    """LIBERO's In(obj, region site): the object's centre inside the region's box."""
    inside = region.contains(obj.center_mm)
    return _finish(obj, inside, f"inside {region.name}" if inside else f"centre not inside {region.name}")


def in_receiver(obj: BodyState, region: RegionBox) -> PlacementCheck:
    """In a receiver's own inside (a bowl, the tray; `receiver_inside`), as the paper scores a tray
    placement: the object's centre inside the oriented region, the receiver bearing its weight
    from below (at least `SUPPORT_FRACTION` of the upward force on it), released and at rest."""
    assert region.owner is not None
    inside = region.contains_oriented(obj.center_mm)
    share = support_share(obj, region.owner)
    supported = bool(share >= SUPPORT_FRACTION)
    ok = inside and supported
    why = [w for w, bad in ((f"centre not inside {region.name}", not inside),
                            (f"the {region.owner} gives {share:.0%} of what holds it up (needs {SUPPORT_FRACTION:.0%})",
                             not supported)) if bad]
    return _finish(obj, ok, "; ".join(why) if why else f"inside {region.name}, borne by the {region.owner}")


def on_table(obj: BodyState) -> PlacementCheck:
    """Left on the table: the table gives at least `SUPPORT_FRACTION` of what holds it up (not in a
    receiver, not on another object, not held), released and at rest."""
    share = support_share(obj, "table")
    ok = bool(share >= SUPPORT_FRACTION)
    return _finish(obj, ok, f"the table gives {share:.0%} of what holds it up"
                   + ("" if ok else f" (needs {SUPPORT_FRACTION:.0%})"))


def support_share(obj: BodyState, by: str) -> float:
    """The share of the upward force on `obj` (all its contacts' together) that `by` gives; 0 when
    nothing holds it up (in the air)."""
    total = sum(max(0.0, f) for f in obj.support_n.values())
    return max(0.0, obj.support_n.get(by, 0.0)) / total if total > 1e-6 else 0.0


def receiver_inside(name: str, receiver: BodyState, inner_half_mm: tuple[float, float], floor_top_mm: float,
                    height_mm: float) -> RegionBox:
    """A receiver's inside as a region: its inner extent, from its floor to its top."""
    rot = quat_matrix(receiver.quat_wxyz)
    half_z = max(1.0, (height_mm - floor_top_mm) / 2)
    c = np.asarray(receiver.pos_mm, float) + rot @ np.array([0.0, 0.0, floor_top_mm + half_z])
    return RegionBox(f"the inside of the {name}", (float(c[0]), float(c[1]), float(c[2])),
                     tuple(tuple(float(v) for v in row) for row in rot), (inner_half_mm[0], inner_half_mm[1], half_z),
                     owner=name)
