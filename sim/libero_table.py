"""Today's scene (sim.scene: the xArm6, the table, the cameras) with converted LIBERO objects on a
wood-textured table: the world the render benchmark and the asset tests draw.

Placements are (model, instance, x_mm, y_mm, yaw_deg) in the robot base frame, like sim.scene's.
Not a task: the BDDL work composes its own scenes from `sim.libero_assets.add_object`.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco

from sim.cameras import look_at_quat
from sim.libero_assets import add_object, add_texture_material
from sim.scene import build_spec

# Six HOPE packages in front of the robot, turned so their labels face the front camera (+x).
HOPE_SIX: tuple[tuple[str, str, float, float, float], ...] = (
    ("ketchup", "ketchup", 430.0, -150.0, 90.0),
    ("milk", "milk", 430.0, -50.0, 180.0),
    ("alphabet_soup", "alphabet_soup", 430.0, 50.0, 90.0),
    ("bbq_sauce", "bbq_sauce", 430.0, 140.0, 90.0),
    ("cream_cheese", "cream_cheese", 560.0, -90.0, 90.0),
    ("butter", "butter", 560.0, 60.0, 90.0),
)
CLOSE_CAMERA = "libero_close"
CLOSE_EYE_M = (0.98, 0.0, 0.36)
CLOSE_TARGET_M = (0.47, 0.0, 0.04)
CLOSE_FOVY = 45.0
TABLE_TEXTURE = "martin_novak_wood_table.png"


def set_shadows(spec: mujoco.MjSpec, shadowsize: int) -> None:
    """Shadows from the scene's top light with a `shadowsize` map; 0 turns them off."""
    spec.visual.quality.shadowsize = int(shadowsize)
    for light in spec.lights:
        light.castshadow = int(shadowsize > 0)


def build_libero_spec(placements: Sequence[tuple[str, str, float, float, float]] = HOPE_SIX, *,
                      textured_table: bool = True, shadowsize: int = 0) -> mujoco.MjSpec:
    """sim.scene's spec (no catalog objects) with converted LIBERO objects at `placements`, the
    table drawn with LIBERO's wood texture, and a close camera `libero_close` over the objects."""
    spec = build_spec([])
    if textured_table:
        spec.geom("table").material = add_texture_material(spec, TABLE_TEXTURE, texrepeat=(2.0, 2.0))
        spec.geom("table").rgba = [1.0, 1.0, 1.0, 1.0]
    for model, instance, x_mm, y_mm, yaw in placements:
        add_object(spec, model, instance, (x_mm / 1000.0, y_mm / 1000.0, 0.0005), yaw)
    spec.worldbody.add_camera(name=CLOSE_CAMERA, pos=list(CLOSE_EYE_M),
                              quat=look_at_quat(CLOSE_EYE_M, CLOSE_TARGET_M, (0, 0, 1)), fovy=CLOSE_FOVY)
    set_shadows(spec, shadowsize)
    return spec
