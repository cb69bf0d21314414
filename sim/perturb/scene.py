"""Scene hooks for a perturbed task: build replaced instances, restyle the arena."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco

from sim.errors import SceneError
from sim.libero_assets import add_object, add_texture_material
from sim.perturb.variants import EnvironmentVariant, ObjectVariant

TABLE_GEOM = "table"
FLOOR_GEOM = "floor"


def add_instance(spec: mujoco.MjSpec, model: str, instance: str, pos: Sequence[float] = (0.0, 0.0, 0.0),
                 yaw_deg: float = 0.0, *, variant: ObjectVariant | None = None,
                 parent: mujoco.MjsBody | None = None) -> mujoco.MjsBody:
    """`sim.libero_assets.add_object`, with the variant's model and look when `variant` is given
    (`Perturbed.object_variants.get(instance)`), `model` otherwise."""
    if variant is None:
        return add_object(spec, model, instance, pos, yaw_deg, parent=parent)
    return add_object(spec, variant.model, instance, pos, yaw_deg, parent=parent, look=variant.look)


def apply_environment(spec: mujoco.MjSpec, variant: EnvironmentVariant) -> None:
    """Restyle a `sim.scene.build_spec` arena: the work surface geom `table` (and the floor plane
    `floor` where the variant gives a floor texture). Call before compiling; raises SceneError
    when the spec lacks those geoms."""
    table = spec.geom(TABLE_GEOM)
    floor = spec.geom(FLOOR_GEOM)
    missing = [n for n, g in ((TABLE_GEOM, table), (FLOOR_GEOM, floor)) if g is None]
    if missing:
        raise SceneError(f"environment {variant.name!r} restyles the geoms {TABLE_GEOM!r} and {FLOOR_GEOM!r} of "
                         f"sim.scene's arena; this spec lacks {', '.join(repr(m) for m in missing)}")
    assert table is not None and floor is not None
    rep = variant.table_repeat
    table.material = add_texture_material(spec, variant.table_texture, name=f"perturb/{variant.name}/table",
                                          texrepeat=(rep, rep))
    table.rgba = list(variant.table_rgba)  # a geom's non-default rgba multiplies its material's texture
    if variant.floor_texture is not None:
        floor.material = add_texture_material(spec, variant.floor_texture, name=f"perturb/{variant.name}/floor",
                                              texrepeat=(2.0, 2.0))
        floor.rgba = list(variant.floor_rgba)
