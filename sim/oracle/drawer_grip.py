"""Gripping a vessel that stands beside an open drawer, without the gripper meeting the drawer.

libero_goal's "open the top drawer and put the bowl inside" sets the black bowl on the table in
front of the cabinet, where the open top drawer reaches out over part of it (the bowl's centre
~20 mm behind the drawer's front, just past its side; the drawer's bottom 147 mm up, the bowl
50 mm tall). Two things then go wrong with a plain rim grasp (`perception.rim_pick`):

- the gripper's housing (90 mm along the fingers' closing axis, 60 mm across, its bottom 87 mm
  above the tool point) comes down beside the drawer's front corner and stalls on it, unless the
  rim point is chosen so that the housing stays clear (`grip_side`);
- the bowl, lifted straight up, meets the drawer's bottom with its edge and is knocked out of the
  fingers: it must first be slid out from under the drawer, held just off the table
  (`slide_out`).

Both work in the drawer's frame (`DrawerFrame`): its origin the estimated handle bar's centre of
the drawer this Executor opened (`FixtureExecutor.opened`), its axes the cabinet model's (x along
the bar, y the model's y: the drawer opens towards -y), turned by the cabinet's placement yaw.
The drawer's footprint there is prior knowledge of LIBERO's wooden cabinet (`DRAWER_FOOTPRINT_MM`),
like a catalog size; nothing here reads a pose from the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Rect = tuple[float, float, float, float]  # x_lo, x_hi, y_lo, y_hi (mm, in the drawer's frame)

DRAWER_FOOTPRINT_MM: tuple[Rect, ...] = (
    (-103.0, 115.0, 38.0, 364.0),  # the open drawer, from its front panel to its back
    (-121.0, 134.0, 190.0, 381.0),  # the cabinet's body behind it (wider than its drawers)
    (-44.0, 44.0, -8.0, 43.0),  # the handle bar on its posts, in front of the panel (into it)
)
"""What of an open drawer and its cabinet a gripper must stay clear of, seen from above, in the
drawer's frame about its handle bar's centre with the drawer pulled out `OPENED_MM` (LIBERO's
wooden cabinet, read off the converted model's collision boxes: the panel 38 mm behind the bar's
centre, the drawer 218 mm across and not centred on its bar; the same for every level)."""
HOUSING_HALF_MM = (45.0, 30.0)
"""The gripper housing's half extent along the fingers' closing axis and across it (`sim.gripper`)."""
CLEARANCE_WANTED_MM = 20.0
"""A grip side whose housing clears the drawer by this much is as good as any other; among those,
the one nearest the side towards the robot is chosen (the shortest reach)."""
SLIDE_MARGIN_MM = 12.0
"""How far outside the drawer's footprint the vessel's rim ends after `slide_out`."""
LIFT_OFF_MM = 12.0
"""The vessel is held this high off the table while it slides out (its rim stays far below a top or
middle drawer's bottom)."""
SIDES = 24  # candidate grip sides, 15 deg apart


@dataclass(frozen=True)
class DrawerFrame:
    """An open drawer's frame in the world: origin the handle bar's centre (xy, mm), turned by
    the cabinet's placement yaw."""

    origin_xy: tuple[float, float]
    yaw_deg: float

    def to_local(self, p_xy: np.ndarray) -> np.ndarray:
        """World xy points (..., 2) into the drawer's frame."""
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        d = np.asarray(p_xy, float) - np.asarray(self.origin_xy, float)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    def clearances_mm(self, p_xy: np.ndarray) -> np.ndarray:
        """Each world xy point's distance to the drawer's footprint, negative inside it."""
        q = self.to_local(np.atleast_2d(p_xy))
        best = np.full(len(q), math.inf)
        for x_lo, x_hi, y_lo, y_hi in DRAWER_FOOTPRINT_MM:
            dx = np.maximum(x_lo - q[:, 0], q[:, 0] - x_hi)
            dy = np.maximum(y_lo - q[:, 1], q[:, 1] - y_hi)
            outside = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
            best = np.minimum(best, np.where((dx <= 0) & (dy <= 0), np.maximum(dx, dy), outside))
        return best

    def clearance_mm(self, p_xy: np.ndarray) -> float:
        """The least distance of world xy points to the drawer's footprint, negative inside it."""
        return float(self.clearances_mm(p_xy).min())


def _unit(angle_rad: float) -> np.ndarray:
    return np.array([math.cos(angle_rad), math.sin(angle_rad)])


def housing_outline(tool_xy: np.ndarray, axis_xy: np.ndarray, step_mm: float = 5.0) -> np.ndarray:
    """Points along the housing's outline seen from above, with the tool point at `tool_xy` and the
    fingers' closing axis along `axis_xy` (a unit vector)."""
    u = np.asarray(axis_xy, float)
    v = np.array([-u[1], u[0]])
    a, b = HOUSING_HALF_MM
    corners = [tool_xy + sa * a * u + sb * b * v for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    pts = []
    for p, q in zip(corners, corners[1:] + corners[:1], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(q - p)) / step_mm))
        pts += [p + (q - p) * k / n for k in range(n)]
    return np.array(pts)


def grip_side(centre_xy: np.ndarray, rim_radius_mm: float, frame: DrawerFrame) -> tuple[np.ndarray, float]:
    """The side (a unit xy vector from the vessel's centre) of the rim point to grip, and the
    housing's clearance from the drawer there (mm): the candidate nearest the robot (the base at
    the origin) among those clear by `CLEARANCE_WANTED_MM`, else the clearest."""
    c = np.asarray(centre_xy, float)
    towards_robot = -c / max(1e-9, float(np.linalg.norm(c)))
    scored = []
    for k in range(SIDES):
        u = _unit(2.0 * math.pi * k / SIDES)
        clear = frame.clearance_mm(housing_outline(c + rim_radius_mm * u, u))
        scored.append((min(clear, CLEARANCE_WANTED_MM), float(u @ towards_robot), u, clear))
    _, _, u, clear = max(scored, key=lambda s: (s[0], s[1]))
    return u, clear


def slide_out(centre_xy: np.ndarray, radius_mm: float, frame: DrawerFrame, max_mm: float = 150.0) -> np.ndarray | None:
    """The shortest horizontal move (xy, mm) that takes a vessel of footprint radius `radius_mm`
    `SLIDE_MARGIN_MM` clear of the drawer's footprint; zero if it is clear already, None if no
    move up to `max_mm` does (the vessel is not beside the drawer but deep under or in it)."""
    c = np.asarray(centre_xy, float)
    need = radius_mm + SLIDE_MARGIN_MM
    if frame.clearance_mm(c) >= need:
        return np.zeros(2)
    dists = np.arange(2.0, max_mm + 1e-9, 2.0)
    units = np.array([_unit(math.pi * k / SIDES) for k in range(2 * SIDES)])
    ends = c + dists[None, :, None] * units[:, None, :]  # every direction x every distance, at once
    clear = frame.clearances_mm(ends.reshape(-1, 2)).reshape(len(units), len(dists)) >= need
    best: np.ndarray | None = None
    for u, ok in zip(units, clear, strict=True):  # per direction its first clear distance; the shortest wins
        first = np.flatnonzero(ok)
        if first.size and (best is None or dists[first[0]] < float(np.linalg.norm(best))):
            best = dists[first[0]] * u
    return best


def lift_moves(centre_xy: np.ndarray, radius_mm: float, frame: DrawerFrame, tool_xy: np.ndarray,
               axis_xy: np.ndarray, lift_mm: float = 100.0) -> list[tuple[float, float, float]]:
    """The moves after the fingers close on a vessel beside the drawer: off the table, out from
    under the drawer (its x and y legs in the order that keeps the housing clearer at the corner),
    then up the rest of `lift_mm`. A plain lift where the vessel is clear already, or where no
    short slide clears it."""
    out = slide_out(centre_xy, radius_mm, frame)
    if out is None or not out.any():
        return [(0.0, 0.0, lift_mm)]
    t = np.asarray(tool_xy, float)
    corners = {"xy": t + np.array([out[0], 0.0]), "yx": t + np.array([0.0, out[1]])}
    order = max(corners, key=lambda k: frame.clearance_mm(housing_outline(corners[k], axis_xy)))
    legs = [(float(out[0]), 0.0, 0.0), (0.0, float(out[1]), 0.0)]
    if order == "yx":
        legs.reverse()
    return [(0.0, 0.0, LIFT_OFF_MM), *[leg for leg in legs if abs(leg[0]) + abs(leg[1]) >= 1.0],
            (0.0, 0.0, lift_mm - LIFT_OFF_MM)]
