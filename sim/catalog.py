"""The object catalog: graspable objects and receivers from the paper's (LIBERO-like) tasks.

Dimensions are millimetres in the entry's own frame (x along its length, y across, z up, origin
at the centre of its footprint on the table). Graspable objects are 35-60 mm wide along y, the
gripper's closing direction at yaw 0 with the tool pointing down. Receivers are static (mocap)
bodies made of a floor and low walls; `inner_half_mm` and `floor_top_mm` describe the region
an "inside" test uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from sim.errors import UnknownCatalogEntry

Kind = Literal["object", "receiver"]
Rgba = tuple[float, float, float, float]


@dataclass(frozen=True)
class Part:
    """One geom: `shape` box (half sizes x, y, z) or cylinder (radius, half height), centre in mm."""

    shape: Literal["box", "cylinder"]
    half_mm: tuple[float, ...]
    pos_mm: tuple[float, float, float]
    yaw_deg: float = 0.0
    rgba: Rgba | None = None


@dataclass(frozen=True)
class CatalogEntry:
    name: str
    kind: Kind
    parts: tuple[Part, ...]
    rgba: Rgba
    mass_kg: float
    half_extents_mm: tuple[float, float, float]
    description: str = ""
    inner_half_mm: tuple[float, float] | None = None
    floor_top_mm: float = 0.0
    round_inner: bool = False
    tags: tuple[str, ...] = field(default_factory=tuple)

    @property
    def height_mm(self) -> float:
        return 2.0 * self.half_extents_mm[2]

    @property
    def width_mm(self) -> float:
        """The width along y: what the fingers close on at yaw 0."""
        return 2.0 * self.half_extents_mm[1]


def _box_object(name: str, x: float, y: float, h: float, mass: float, rgba: Rgba, desc: str) -> CatalogEntry:
    return CatalogEntry(name, "object", (Part("box", (x / 2, y / 2, h / 2), (0, 0, h / 2)),), rgba, mass, (x / 2, y / 2, h / 2), desc)


def _can(name: str, d: float, h: float, mass: float, rgba: Rgba, desc: str) -> CatalogEntry:
    return CatalogEntry(name, "object", (Part("cylinder", (d / 2, h / 2), (0, 0, h / 2)),), rgba, mass, (d / 2, d / 2, h / 2), desc)


def _tray(name: str, ix: float, iy: float, wall_h: float, t: float, rgba: Rgba, desc: str) -> CatalogEntry:
    floor = 6.0
    parts = [Part("box", (ix / 2 + t, iy / 2 + t, floor / 2), (0, 0, floor / 2))]
    zc = floor + wall_h / 2
    parts += [Part("box", (ix / 2 + t, t / 2, wall_h / 2), (0, s * (iy / 2 + t / 2), zc)) for s in (1, -1)]
    parts += [Part("box", (t / 2, iy / 2, wall_h / 2), (s * (ix / 2 + t / 2), 0, zc)) for s in (1, -1)]
    half = (ix / 2 + t, iy / 2 + t, (floor + wall_h) / 2)
    return CatalogEntry(name, "receiver", tuple(parts), rgba, 2.0, half, desc, (ix / 2, iy / 2), floor)


def _round(name: str, inner_d: float, wall_h: float, t: float, floor: float, rgba: Rgba, desc: str, n: int = 12) -> CatalogEntry:
    r_in = inner_d / 2
    seg = 2 * (r_in + t) * math.tan(math.pi / n) + 2.0  # chord of the ring, slightly overlapping
    parts = [Part("cylinder", (r_in + t, floor / 2), (0, 0, floor / 2))]
    for k in range(n):
        a = 2 * math.pi * k / n
        rc = r_in + t / 2
        parts.append(Part("box", (t / 2, seg / 2, wall_h / 2), (rc * math.cos(a), rc * math.sin(a), floor + wall_h / 2), math.degrees(a)))
    half = (r_in + t, r_in + t, (floor + wall_h) / 2)
    return CatalogEntry(name, "receiver", tuple(parts), rgba, 1.5, half, desc, (r_in, r_in), floor, round_inner=True)


CATALOG: dict[str, CatalogEntry] = {}


def register(entry: CatalogEntry) -> CatalogEntry:
    """Add an entry to the catalog (names are unique)."""
    if entry.name in CATALOG:
        raise ValueError(f"catalog entry {entry.name!r} already registered")
    CATALOG[entry.name] = entry
    return entry


def get_entry(name: str) -> CatalogEntry:
    try:
        return CATALOG[name]
    except KeyError:
        raise UnknownCatalogEntry(f"unknown catalog entry {name!r}; valid: {', '.join(sorted(CATALOG))}") from None


_MUG = CatalogEntry(
    "mug", "object",
    (Part("cylinder", (29.0, 40.0), (0, 0, 40.0)), Part("box", (9.0, 5.0, 25.0), (36.0, 0, 42.0))),
    (0.15, 0.35, 0.85, 1.0), 0.25, (45.0, 29.0, 40.0), "a blue mug with a handle along +x",
)
for _e in (
    _box_object("ketchup_bottle", 55, 42, 140, 0.30, (0.85, 0.08, 0.08, 1.0), "a red ketchup bottle"),
    _box_object("cream_cheese", 75, 50, 35, 0.10, (0.70, 0.80, 0.98, 1.0), "a light blue cream cheese box"),
    _box_object("butter", 90, 45, 30, 0.12, (0.98, 0.88, 0.30, 1.0), "a yellow butter box"),
    _can("alphabet_soup", 54, 80, 0.30, (0.98, 0.50, 0.10, 1.0), "an orange alphabet soup can"),
    _box_object("milk", 55, 55, 140, 0.25, (0.97, 0.97, 0.97, 1.0), "a white milk carton"),
    _can("bbq_sauce", 50, 130, 0.30, (0.35, 0.14, 0.05, 1.0), "a dark brown bbq sauce bottle"),
    _MUG,
    _box_object("chocolate_pudding", 60, 42, 40, 0.10, (0.55, 0.20, 0.65, 1.0), "a purple chocolate pudding box"),
    _can("salad_dressing", 45, 120, 0.25, (0.20, 0.70, 0.25, 1.0), "a green salad dressing bottle"),
    _tray("basket", 200, 160, 50, 8, (0.80, 0.62, 0.35, 1.0), "a tan basket"),
    _round("bowl", 160, 45, 6, 6, (0.45, 0.85, 0.85, 1.0), "a cyan bowl"),
    _round("plate", 200, 12, 5, 8, (0.96, 0.78, 0.80, 1.0), "a pink plate", n=16),
    _tray("wooden_tray", 220, 160, 30, 10, (0.50, 0.30, 0.14, 1.0), "a dark wooden tray"),
):
    register(_e)

OBJECT_NAMES: tuple[str, ...] = tuple(n for n, e in CATALOG.items() if e.kind == "object")
RECEIVER_NAMES: tuple[str, ...] = tuple(n for n, e in CATALOG.items() if e.kind == "receiver")
