"""The object catalog: LIBERO's objects, receivers and fixtures as the tasks and the oracle know them.

Every entry is one converted LIBERO model (`sim/assets/libero/<model>/`, see its PROVENANCE.md),
named by its model name; `sim.scene` adds it with `sim.libero_assets.add_object`. What the
catalog adds to the model's own metadata (size, mass, kind) is what a person knows of such a
thing: its colour and look in words, whether and how a parallel gripper holds it (`grasp`), its
overall shape (`shape`, for turning the fingers across a box's narrow side), and for receivers
the region a placed object comes to rest in (`inner_half_mm`, `floor_top_mm`, measured from the
model's collision boxes). Dimensions are millimetres in the entry's own frame (x along its
length, y across, z up, origin at the centre of its footprint, bottom at z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from functools import cache
from typing import TYPE_CHECKING, Literal

from sim.errors import UnknownCatalogEntry
from sim.libero_assets import get_model, model_names

if TYPE_CHECKING:
    from sim.libero_assets import ObjectLook

Kind = Literal["object", "receiver", "fixture"]
Grasp = Literal["body", "rim"]
Shape = Literal["box", "round"]
Rgba = tuple[float, float, float, float]


@dataclass(frozen=True)
class CatalogEntry:
    """One catalog model. `kind`: "object" (something to pick up), "receiver" (something to put
    things in or on; free bodies that can be pushed and tipped), "fixture" (static base, moving
    parts). `grasp`: how the gripper holds it ("body": fingers across the whole object; "rim":
    one finger either side of a wall, for bowls too wide to span); None: not graspable."""

    name: str
    kind: Kind
    rgba: Rgba
    mass_kg: float
    half_extents_mm: tuple[float, float, float]
    description: str = ""
    grasp: Grasp | None = None
    shape: Shape = "box"
    inner_half_mm: tuple[float, float] | None = None
    floor_top_mm: float = 0.0
    round_inner: bool = False
    rim_radius_mm: float = 0.0
    wall_mm: float = 0.0
    stand_in: bool = False
    tags: tuple[str, ...] = field(default_factory=tuple)
    model: str = ""  # the converted model, when it differs from `name` (a variant)
    look: ObjectLook | None = None  # a LIBERO-PRO variant's colour and size (sim.libero_assets.ObjectLook)

    @property
    def asset(self) -> str:
        """The converted LIBERO model this entry is drawn and simulated with."""
        return self.model or self.name

    @property
    def graspable(self) -> bool:
        return self.grasp is not None

    @property
    def is_receiver(self) -> bool:
        return self.inner_half_mm is not None

    @property
    def height_mm(self) -> float:
        return 2.0 * self.half_extents_mm[2]

    @property
    def width_mm(self) -> float:
        """The width along y: what the fingers close on at yaw 0 (a rim grasp closes on a wall)."""
        return 2.0 * self.half_extents_mm[1]


@dataclass(frozen=True)
class _Known:
    """What the catalog knows of a model beyond its model.json."""

    description: str
    rgba: Rgba
    grasp: Grasp | None = None
    shape: Shape = "box"
    inner_half_mm: tuple[float, float] | None = None
    floor_top_mm: float = 0.0
    round_inner: bool = False
    rim_radius_mm: float = 0.0
    wall_mm: float = 0.0


# Receiver regions measured from each model's collision boxes (x, y extents of the free space
# between the walls; the top of the floor boxes); for rim grasps, the radius of the upper wall
# boxes' centres about their mean and their thickness. Colours: the median colour of the model's
# rendered pixels in the front view (on the wood table, turned 90 deg), what the dashboard's
# mirror draws and a colour-matching locator looks for.
_KNOWN: dict[str, _Known] = {
    "alphabet_soup": _Known("a can of alphabet soup with a red and white label", (0.28, 0.27, 0.25, 1), "body", "round"),
    "bbq_sauce": _Known("a bottle of bbq sauce with a brown label", (0.32, 0.11, 0.02, 1), "body"),
    "butter": _Known("a box of butter, blue and white", (0.43, 0.3, 0.24, 1), "body"),
    "chocolate_pudding": _Known("a box of chocolate pudding, brown", (0.31, 0.27, 0.25, 1), "body"),
    "cookies": _Known("a box of cookies, blue and red", (0.36, 0.27, 0.17, 1), "body"),
    "cream_cheese": _Known("a box of cream cheese, blue and white", (0.37, 0.38, 0.45, 1), "body"),
    "ketchup": _Known("a bottle of ketchup, red", (0.36, 0.24, 0.18, 1), "body"),
    "milk": _Known("a carton of milk, white and blue", (0.45, 0.3, 0.26, 1), "body"),
    "orange_juice": _Known("a carton of orange juice, orange", (0.44, 0.31, 0.12, 1), "body"),
    "salad_dressing": _Known("a bottle of salad dressing, green label", (0.29, 0.29, 0.22, 1), "body"),
    "tomato_sauce": _Known("a can of tomato sauce with a red label", (0.27, 0.24, 0.19, 1), "body", "round"),
    "wine_bottle": _Known("a dark wine bottle", (0.2, 0.19, 0.16, 1), "body", "round"),
    "ramekin": _Known("a white porcelain ramekin", (0.72, 0.73, 0.73, 1), "rim", "round", (33.0, 33.0), 7.0, True, 38.1, 5.2),
    "porcelain_mug": _Known("a white porcelain mug", (0.65, 0.65, 0.64, 1), "rim", "round", rim_radius_mm=41.0, wall_mm=4.9),
    "red_coffee_mug": _Known("a red coffee mug", (0.52, 0.05, 0.05, 1), "rim", "round", rim_radius_mm=33.1, wall_mm=6.9),
    "white_yellow_mug": _Known("a white and yellow mug", (0.65, 0.59, 0.3, 1), "rim", "round", rim_radius_mm=42.5,
                               wall_mm=8.2),
    "black_bowl": _Known("a black bowl", (0.06, 0.06, 0.07, 1), "rim", "round", (38.0, 38.0), 3.0, True, 46.9, 2.6),
    "red_bowl": _Known("a red bowl", (0.65, 0.11, 0.09, 1), "rim", "round", (28.0, 28.0), 4.0, True, 35.6, 1.9),
    "white_bowl": _Known("a white bowl", (0.8, 0.8, 0.78, 1), "rim", "round", (28.0, 28.0), 4.0, True, 35.6, 1.9),
    "plate": _Known("a white plate", (1.0, 1.0, 1.0, 1), None, "round", (58.0, 58.0), 18.9, True),
    "basket": _Known("a woven basket", (0.5, 0.41, 0.28, 1), None, "box", (60.0, 57.0), 17.7),
    "wooden_tray": _Known("a wooden tray", (0.47, 0.31, 0.16, 1), None, "box", (131.0, 76.0), 9.0),
    "wine_rack": _Known("a wooden wine rack", (0.82, 0.67, 0.52, 1)),
    "wooden_cabinet": _Known("a wooden cabinet with three drawers", (0.18, 0.16, 0.14, 1), None, "box", (100.0, 75.0),
                             218.4),  # things go on its top (LIBERO's top_side)
    "flat_stove": _Known("a flat electric stove with a knob", (0.38, 0.38, 0.38, 1)),
}


def _entry(name: str) -> CatalogEntry:
    m = get_model(name)
    k = _KNOWN.get(name) or _Known(m.description, (0.7, 0.7, 0.7, 1.0), "body" if m.kind == "object" else None)
    kind: Kind = "fixture" if m.kind == "fixture" else ("object" if m.kind == "object" else "receiver")
    half = (m.size_mm[0] / 2, m.size_mm[1] / 2, m.size_mm[2] / 2)
    return CatalogEntry(name=name, kind=kind, mass_kg=m.mass_kg, half_extents_mm=half, stand_in=m.stand_in,
                        **{f.name: getattr(k, f.name) for f in fields(k)})


@cache
def _catalog() -> dict[str, CatalogEntry]:
    return {n: _entry(n) for n in model_names()}


CATALOG: dict[str, CatalogEntry] = _catalog()
_VARIANTS: dict[str, CatalogEntry] = {}  # `<model>@<look>`, made on demand by variant_entry; CATALOG stays the models


def get_entry(name: str) -> CatalogEntry:
    try:
        return CATALOG[name] if name in CATALOG else _VARIANTS[name]
    except KeyError:
        raise UnknownCatalogEntry(f"unknown catalog entry {name!r}; valid: {', '.join(sorted(CATALOG))}") from None


PART_ENTRIES: dict[tuple[str, str], CatalogEntry] = {
    # the stove's burner as a place to put things (LIBERO's cook_region: 150 x 150 mm, its top 22 mm up)
    ("flat_stove", "burner"): CatalogEntry("flat_stove_burner", "receiver", (0.2, 0.2, 0.2, 1.0), 0.0,
                                           (75.0, 75.0, 11.0), "the stove's burner", None, "round", (55.0, 55.0),
                                           22.0, True),
}
"""Fixture parts (segmentation labels `<instance>_<part>`) that tasks put things on."""


def part_entry(model: str, part: str) -> CatalogEntry:
    try:
        return PART_ENTRIES[(model, part)]
    except KeyError:
        known = ", ".join(f"{m} {p}" for m, p in PART_ENTRIES)
        raise UnknownCatalogEntry(f"no catalog entry for the {part!r} of a {model}; known parts: {known}") from None


def variant_entry(model: str, look: ObjectLook | None) -> CatalogEntry:
    """The entry of `model` built with `look` (a LIBERO-PRO object variant), known to get_entry as
    `<model>@<look name>` (CATALOG itself lists the converted models only): its lengths scaled by the look's scale (its mass kept, as the look's)."""
    base = get_entry(model)
    if look is None:
        return base
    name = f"{model}@{look.name}"
    if name not in _VARIANTS:
        k = look.scale
        _VARIANTS[name] = replace(
            base, name=name, model=base.asset, look=look,
            half_extents_mm=tuple(v * k for v in base.half_extents_mm),  # type: ignore[arg-type]
            inner_half_mm=None if base.inner_half_mm is None else (base.inner_half_mm[0] * k, base.inner_half_mm[1] * k),
            floor_top_mm=base.floor_top_mm * k, rim_radius_mm=base.rim_radius_mm * k, wall_mm=base.wall_mm * k,
            rgba=look.rgba if look.rgba is not None and look.paint else base.rgba)
    return _VARIANTS[name]


def named_variant(name: str, model: str, look: ObjectLook, description: str) -> CatalogEntry:
    """A variant of `model` drawn with `look`, known to get_entry by a plain `name` of its own
    (`green_ketchup`): for tasks whose instruction names a colour, where the instance name is the
    catalog name. A tint colours the entry's `rgba` (what viewers draw it in) as it does the model.
    Registering the same name again returns the entry made first."""
    if name in CATALOG:
        raise ValueError(f"{name!r} is a catalog model already")
    if name not in _VARIANTS:
        entry = variant_entry(model, look)
        rgba = entry.rgba
        if look.rgba is not None and not look.paint:  # a tint multiplies: so does the colour viewers draw it in
            rgba = tuple(round(a * b, 3) for a, b in zip(entry.rgba, look.rgba, strict=True))  # type: ignore[assignment]
        _VARIANTS[name] = replace(entry, name=name, description=description, rgba=rgba)
    return _VARIANTS[name]


OBJECT_NAMES: tuple[str, ...] = tuple(n for n, e in CATALOG.items() if e.kind == "object")
RECEIVER_NAMES: tuple[str, ...] = tuple(n for n, e in CATALOG.items() if e.is_receiver and e.kind != "fixture")
FIXTURE_NAMES: tuple[str, ...] = tuple(n for n, e in CATALOG.items() if e.kind == "fixture")
