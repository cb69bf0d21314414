"""Seeded layout samplers: where a task's objects start on the table (mm, base frame)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sim.catalog import get_entry
from sim.conveyor import ConveyorSpec, Rider
from sim.errors import SimError
from sim.scene import Placement, footprint_gap_mm


@dataclass(frozen=True)
class Region:
    """An axis-aligned rectangle on the table (mm) that a placement is sampled from."""

    x: tuple[float, float]
    y: tuple[float, float]

    def mirrored(self) -> Region:
        return Region(self.x, (-self.y[1], -self.y[0]))


# Regions inside the arm's comfortable reach with the tool pointing down.
RECEIVER_REGION = Region((400.0, 470.0), (150.0, 210.0))
TARGET_REGION = Region((340.0, 480.0), (-200.0, -70.0))
DISTRACTOR_REGION = Region((300.0, 560.0), (-260.0, 260.0))
# Two-receiver layouts (prompt shift): one receiver on each side, the target in front of the robot.
PAIR_RECEIVER_REGION = Region((460.0, 510.0), (165.0, 200.0))
PAIR_TARGET_REGION = Region((320.0, 360.0), (-30.0, 30.0))
PAIR_CLEARANCE_MM = 15.0


def footprint_radius_mm(catalog: str) -> float:
    hx, hy, _ = get_entry(catalog).half_extents_mm
    return math.hypot(hx, hy)


def sample_layout(seed: int, target: str, receiver: str, distractors: tuple[str, ...],
                  yaw_jitter_deg: float = 15.0, clearance_mm: float = 25.0, *,
                  second_receiver: str | None = None, extra_targets: tuple[str, ...] = ()) -> list[Placement]:
    """Place receiver, target and distractors without overlaps. The receiver's side (left or
    right of the robot) and every pose follow from `seed`, so a seed reproduces a scene.

    `second_receiver` (prompt-shift tasks that redirect the destination): the two receivers go
    to opposite sides and the target between them, in front of the robot, with a smaller
    clearance. `extra_targets` (objects an intervention may make the target) are sampled from
    the target's region right after it. Without either, layouts are exactly as before."""
    rng = np.random.default_rng(seed)
    flip = bool(rng.integers(0, 2))
    placed: list[Placement] = []
    if second_receiver is None:
        rec_region = RECEIVER_REGION.mirrored() if flip else RECEIVER_REGION
        tgt_region = TARGET_REGION.mirrored() if flip else TARGET_REGION
        plan = [(receiver, rec_region, 0.0), (target, tgt_region, yaw_jitter_deg)]
    else:
        clearance_mm = min(clearance_mm, PAIR_CLEARANCE_MM)
        near, far = (PAIR_RECEIVER_REGION.mirrored(), PAIR_RECEIVER_REGION) if flip else \
            (PAIR_RECEIVER_REGION, PAIR_RECEIVER_REGION.mirrored())
        tgt_region = PAIR_TARGET_REGION
        plan = [(receiver, near, 0.0), (second_receiver, far, 0.0), (target, tgt_region, yaw_jitter_deg)]
    plan += [(e, tgt_region, yaw_jitter_deg) for e in extra_targets]
    plan += [(d, DISTRACTOR_REGION, yaw_jitter_deg) for d in distractors]
    for catalog, region, jitter in plan:
        placed.append(_sample_one(rng, catalog, region, jitter, placed, clearance_mm))
    return placed


def _sample_one(rng: np.random.Generator, catalog: str, region: Region, jitter: float,
                placed: list[Placement], clearance_mm: float, tries: int = 400) -> Placement:
    r = footprint_radius_mm(catalog)
    for _ in range(tries):
        x = float(rng.uniform(*region.x))
        y = float(rng.uniform(*region.y))
        if all(math.hypot(x - p.x_mm, y - p.y_mm) > r + footprint_radius_mm(p.catalog) + clearance_mm for p in placed):
            yaw = float(rng.uniform(-jitter, jitter)) if jitter > 0 else 0.0
            return Placement(catalog, catalog, round(x, 1), round(y, 1), round(yaw, 1))
    raise SimError(f"could not place {catalog!r} without overlap in x {region.x}, y {region.y}")


# ---- conveyor tasks ------------------------------------------------------------------------------
RIDER_SPACING_MM = 150.0  # between riders' nominal starts along the belt (two mugs side by side fit)
RIDER_FIRST_MM = 70.0
RIDER_JITTER_MM = (15.0, 20.0, 20.0)  # along, across (mm), yaw (deg)
BELT_RECEIVER_Y_MM = (150.0, 190.0)  # a receiver beside the belt, this far to the left or right


def seed_riders(belt: ConveyorSpec, names: tuple[str, ...], seed: int) -> ConveyorSpec:
    """`belt` carrying `names` in an order and at places that follow from `seed` (the order is
    `belt.order`, downstream first, where it is given): nominal starts `RIDER_SPACING_MM` apart
    from `RIDER_FIRST_MM`, jittered along, across and in yaw."""
    rng = np.random.default_rng(seed)
    order = [names[i] for i in rng.permutation(len(names))]
    if belt.order:
        if sorted(belt.order) != sorted(names):
            raise SimError(f"the belt's order {belt.order} does not name its riders {names}")
        order = list(reversed(belt.order))  # slots run from the belt's start (upstream)
    ja, jc, jy = RIDER_JITTER_MM
    across = max(0.0, min(jc, belt.width_mm / 2 - 40.0))
    riders = tuple(Rider(n, round(min(belt.length_mm, RIDER_FIRST_MM + k * RIDER_SPACING_MM + float(rng.uniform(-ja, ja))), 1),
                         round(float(rng.uniform(-across, across)), 1), round(float(rng.uniform(-jy, jy)), 1))
                   for k, n in enumerate(order))
    return replace(belt, riders=riders)  # the belt's other facts (its order, its yellow line) stay


def conveyor_layout(seed: int, belt: ConveyorSpec, receivers: tuple[str, ...], clearance_mm: float = 25.0) -> list[Placement]:
    """The riders where the belt starts them, and the receivers on the table on the robot's side of
    the belt (left or right by `seed`; a second receiver on the other side): long side along the
    belt, their far edge `clearance_mm` short of the belt's near edge (farther back where a rider
    sticks out over it: a mug's handle), `BELT_RECEIVER_Y_MM` out."""
    rng = np.random.default_rng(seed + 7919)
    placed = []
    for r in belt.riders:
        x, y = belt.point_mm(r.start_mm, r.offset_mm)
        placed.append(Placement(r.name, r.name, round(x, 1), round(y, 1), r.yaw_deg))
    near_edge = min(belt.point_mm(0.0, -belt.width_mm / 2)[0], belt.point_mm(0.0, belt.width_mm / 2)[0])
    flip = bool(rng.integers(0, 2))
    for k, name in enumerate(receivers):
        hx, hy, _ = get_entry(name).half_extents_mm
        yaw = 90.0 if hx > hy else 0.0  # its long side along the belt (x is across it)
        half_across = hy if yaw else hx
        x = near_edge - clearance_mm - half_across - float(rng.uniform(0.0, 10.0))
        y = float(rng.uniform(*BELT_RECEIVER_Y_MM)) * (-1.0 if flip != bool(k % 2) else 1.0)
        for back in np.arange(0.0, 81.0, 5.0):  # back towards the robot, past what sticks out over the edge
            p = Placement(name, name, round(x - float(back), 1), round(y, 1), yaw)
            if all(footprint_gap_mm(p, q) >= clearance_mm for q in placed):
                break
        else:
            raise SimError(f"{name!r} does not fit beside the belt at ({x:.0f}, {y:.0f}) mm")
        placed.append(p)
    return placed
