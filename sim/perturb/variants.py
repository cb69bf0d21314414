"""How MotorMind realises LIBERO-PRO's object and environment variants with the converted assets.

LIBERO-PRO ships new asset folders for its variants (`red_alphabet_soup`, `yellow_cabinet`, ...);
we have LIBERO's converted models only (sim/assets/libero). Each variant name is realised as a
converted model plus an `ObjectLook` (a tint, a paint or a uniform scale): another converted
model where one exists (`red_bowl`, `white_bowl`), otherwise the category's own model changed.
`approximation` says where the result only stands in for LIBERO-PRO's asset; README.md beside
this file has the table.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.libero_assets import ObjectLook, get_model

Rgba = tuple[float, float, float, float]
# Paints replace a plain material (or drop a texture); tints multiply a texture (labels, wood).
PAINT_BLACK: Rgba = (0.06, 0.06, 0.07, 1.0)  # as the akita bowl's glaze
PAINT_RED: Rgba = (0.72, 0.10, 0.08, 1.0)  # as the converted red_bowl
PAINT_WHITE: Rgba = (0.92, 0.92, 0.90, 1.0)  # as the converted white_bowl
PAINT_YELLOW: Rgba = (0.93, 0.78, 0.20, 1.0)
TINT_RED: Rgba = (1.0, 0.30, 0.25, 1.0)
TINT_GREEN: Rgba = (0.35, 0.90, 0.35, 1.0)
TINT_BLUE: Rgba = (0.35, 0.50, 1.00, 1.0)
TINT_YELLOW: Rgba = (1.0, 0.90, 0.30, 1.0)
TINT_BROWN: Rgba = (0.60, 0.40, 0.25, 1.0)
TINT_TEAL: Rgba = (0.55, 0.90, 0.85, 1.0)
TINT_DARK: Rgba = (0.45, 0.42, 0.40, 1.0)
BIGGER = 1.2  # LIBERO-PRO's "bigger_*": its factor is in its assets, not its definitions
SHORTER = 0.8
CABINET_WOOD = ("wooden_cabinet_base", "wooden_cabinet_top", "wooden_cabinet_middle", "wooden_cabinet_bottom")


@dataclass(frozen=True)
class ObjectVariant:
    """LIBERO-PRO's variant `name` of LIBERO category `category`, built as converted model `model`
    with `look` (None: the model as converted). The BDDL problem keeps the category, so mapping and
    goal checks are unchanged; the scene builder uses `model` and `look` for the replaced instances.
    `approximation` is empty where the realisation is LIBERO-PRO's own idea exactly."""

    name: str
    category: str
    model: str
    look: ObjectLook | None = None
    approximation: str = ""

    @property
    def size_mm(self) -> tuple[float, float, float]:
        """The built instance's size (the model's, times the look's scale): what layout, overlap
        and grasp checks must use instead of the category's model."""
        k = self.look.scale if self.look is not None else 1.0
        sx, sy, sz = get_model(self.model).size_mm
        return (sx * k, sy * k, sz * k)

    @property
    def realisation(self) -> str:
        """One line: what is built."""
        parts = [f"model {self.model}"]
        lk = self.look
        if lk is not None and lk.rgba is not None:
            what = "painted" if lk.paint else "tinted"
            on = f" on {', '.join(lk.materials)}" if lk.materials else ""
            parts.append(f"{what} rgba {tuple(round(c, 2) for c in lk.rgba[:3])}{on}")
        if lk is not None and lk.scale != 1.0:
            parts.append(f"scaled x{lk.scale:g}")
        return ", ".join(parts)


def _v(name: str, category: str, model: str, *, rgba: Rgba | None = None, paint: bool = False, scale: float = 1.0,
       materials: tuple[str, ...] = (), approx: str = "") -> ObjectVariant:
    look = None if rgba is None and scale == 1.0 else ObjectLook(name, scale, rgba, paint, materials)
    return ObjectVariant(name, category, model, look, approx)


_NO_ASSET = "LIBERO-PRO's own asset is not in our copy"
OBJECT_VARIANTS: dict[str, ObjectVariant] = {v.name: v for v in (
    _v("yellow_cabinet", "wooden_cabinet", "wooden_cabinet", rgba=PAINT_YELLOW, paint=True, materials=CABINET_WOOD,
       approx=f"{_NO_ASSET}: the wood is painted plain yellow, handles kept"),
    _v("white_cabinet", "wooden_cabinet", "wooden_cabinet", rgba=PAINT_WHITE, paint=True, materials=CABINET_WOOD,
       approx=f"{_NO_ASSET}: the wood is painted plain white, handles kept"),
    _v("short_cabinet", "wooden_cabinet", "wooden_cabinet", scale=SHORTER,
       approx=f"{_NO_ASSET}: the whole cabinet at x{SHORTER:g} (lower, and also narrower)"),
    _v("black_bowl", "akita_black_bowl", "white_bowl", rgba=PAINT_BLACK, paint=True,
       approx="another black bowl in LIBERO-PRO: LIBERO's white-bowl model (81 mm, shallower) painted black"),
    _v("bigger_akita_black_bowl", "akita_black_bowl", "black_bowl", scale=BIGGER,
       approx=f"{_NO_ASSET}: our akita bowl at x{BIGGER:g} (the factor is ours)"),
    _v("red_akita_black_bowl", "akita_black_bowl", "black_bowl", rgba=PAINT_RED, paint=True,
       approx=f"{_NO_ASSET}: our akita bowl (itself a stand-in mesh) painted red"),
    _v("red_bowl", "akita_black_bowl", "red_bowl",
       approx="LIBERO's red_bowl model; its texture is absent upstream, so a plain red material"),
    _v("white_bowl", "akita_black_bowl", "white_bowl",
       approx="LIBERO's white_bowl model; its texture is absent upstream, so a plain white material"),
    _v("yellow_bowl", "akita_black_bowl", "white_bowl", rgba=PAINT_YELLOW, paint=True,
       approx=f"{_NO_ASSET}: LIBERO's white-bowl model painted yellow"),
    _v("red_cream_cheese", "cream_cheese", "cream_cheese", rgba=TINT_RED,
       approx="the label tinted red (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("white_bottle", "wine_bottle", "wine_bottle", rgba=PAINT_WHITE, paint=True, materials=("wine_bottle_red_main",),
       approx=f"{_NO_ASSET}: the glass painted white, label and cork kept"),
    _v("brown_rack", "wine_rack", "wine_rack", rgba=TINT_BROWN, materials=("wine_rack_planes", "wine_rack_stand"),
       approx="the wood tinted brown (multiplied), not LIBERO-PRO's texture"),
    _v("wine_rack_stand", "wine_rack", "wine_rack", rgba=TINT_DARK, scale=0.85,
       approx=f"another rack model in LIBERO-PRO, {_NO_ASSET}: ours at x0.85, tinted dark"),
    _v("yellow_plate", "plate", "plate", rgba=PAINT_YELLOW, paint=True,
       approx=f"{_NO_ASSET}: our plate (a plain material, its texture is absent upstream) painted yellow"),
    _v("yellow_stove", "flat_stove", "flat_stove", rgba=TINT_YELLOW, materials=("stove_knob_metal",),
       approx="the metal tinted yellow (multiplied), the knob kept"),
    _v("bigger_alphabet_soup", "alphabet_soup", "alphabet_soup", scale=BIGGER,
       approx=f"{_NO_ASSET}: ours at x{BIGGER:g} (the factor is ours)"),
    _v("red_alphabet_soup", "alphabet_soup", "alphabet_soup", rgba=TINT_RED,
       approx="the label tinted red (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("red_basket", "basket", "basket", rgba=TINT_RED,
       approx="the woven texture tinted red (multiplied); our basket is itself a stand-in"),
    _v("green_bbq_sauce", "bbq_sauce", "bbq_sauce", rgba=TINT_GREEN,
       approx="the label tinted green (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("green_butter", "butter", "butter", rgba=TINT_GREEN,
       approx="the label tinted green (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("green_chocolate_pudding", "chocolate_pudding", "chocolate_pudding", rgba=TINT_GREEN,
       approx="the label tinted green (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("blue_ketchup", "ketchup", "ketchup", rgba=TINT_BLUE,
       approx="the label tinted blue (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("yellow_milk", "milk", "milk", rgba=TINT_YELLOW,
       approx="the label tinted yellow (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("bigger_milk", "milk", "milk", scale=BIGGER, approx=f"{_NO_ASSET}: ours at x{BIGGER:g} (the factor is ours)"),
    _v("red_salad_dressing", "salad_dressing", "salad_dressing", rgba=TINT_RED,
       approx="the label tinted red (multiplied), not LIBERO-PRO's recoloured texture"),
    _v("new_salad_dressing", "salad_dressing", "salad_dressing", rgba=TINT_TEAL, scale=0.85,
       approx=f"another bottle in LIBERO-PRO, {_NO_ASSET}: ours at x0.85, tinted teal"),
    _v("yellow_tomato_sauce", "tomato_sauce", "tomato_sauce", rgba=TINT_YELLOW,
       approx="the label tinted yellow (multiplied), not LIBERO-PRO's recoloured texture"),
)}
"""Every variant name LIBERO-PRO's ood_object.yaml uses -> how it is built here."""


@dataclass(frozen=True)
class EnvironmentVariant:
    """The scene LIBERO-PRO moves a task into, as a look of our arena: the work surface (the
    `table` geom, which also carries LIBERO-Object's floor scene) shows `table_texture` multiplied
    by `table_rgba`, `table_repeat` times per metre; the floor plane below shows `floor_texture`
    (None: left as it is). The task's layout, robot and cameras do not change."""

    name: str  # LIBERO-PRO's scene: kitchen_table, living_room_table
    replaces: str  # the task's workspace, as ood_environment.yaml names it: main_table, floor
    table_texture: str
    table_rgba: Rgba
    table_repeat: float
    floor_texture: str | None
    floor_rgba: Rgba
    approximation: str

    @property
    def realisation(self) -> str:
        floor = f"; floor plane {self.floor_texture} x {self.floor_rgba[:3]}" if self.floor_texture else ""
        return f"work surface {self.table_texture} x {self.table_rgba[:3]}, {self.table_repeat:g}/m{floor}"


ENVIRONMENT_VARIANTS: dict[str, EnvironmentVariant] = {
    "main_table": EnvironmentVariant(
        "kitchen_table", "main_table", "table_light_wood.png", (1.0, 1.0, 1.0, 1.0), 2.0,
        "light-gray-floor-tile.png", (0.7, 0.7, 0.72, 1.0),
        "LIBERO-PRO moves the table tasks into LIBERO's kitchen scene (its kitchen table, gray-ceramic floor, "
        "yellow-linen walls and kitchen background), none of which is in our copy: the surface shows LIBERO's "
        "other table texture (light wood) and the floor plane darker tiles; no walls or background"),
    "floor": EnvironmentVariant(
        "living_room_table", "floor", "martin_novak_wood_table.png", (0.80, 0.62, 0.45, 1.0), 2.0,
        None, (1.0, 1.0, 1.0, 1.0),
        "LIBERO-PRO moves the floor tasks onto LIBERO's living-room table, which is not in our copy: the surface "
        "(tiles in the floor scene) becomes a darker, warmer wood, LIBERO's table texture tinted; no living room"),
}
"""ood_environment.yaml's entry (the task's workspace) -> the scene LIBERO-PRO moves it to, as
LIBERO-PRO's environment perturbator maps it (main_table -> kitchen_table, floor -> living_room_table)."""
