"""The composed scene steps cleanly (no warnings, no NaNs) and the catalog is well formed."""

from __future__ import annotations

import mujoco
import numpy as np

import sim  # noqa: F401  (sets MUJOCO_GL)
from sim.armsim import ArmSim
from sim.catalog import CATALOG, OBJECT_NAMES, RECEIVER_NAMES
from sim.scene import Placement, build_scene


def full_scene() -> list[Placement]:
    spots = [(280, -400 + 100 * k) for k in range(len(OBJECT_NAMES))]  # footprint circles must not overlap
    out = [Placement(n, f"{n}_1", x, y, 15.0 * k) for k, (n, (x, y)) in enumerate(zip(OBJECT_NAMES, spots, strict=True))]
    for k, (n, (x, y)) in enumerate(zip(RECEIVER_NAMES, [(520, -400), (520, -130), (520, 120), (560, 420)], strict=True)):
        out.append(Placement(n, f"{n}_1", x, y, 10.0 * k))
    return out


def test_catalog_is_graspable_and_distinct() -> None:
    assert len(OBJECT_NAMES) >= 7 and len(RECEIVER_NAMES) >= 4
    for name in OBJECT_NAMES:
        e = CATALOG[name]
        assert 35.0 <= e.width_mm <= 60.0, name
        assert 0.05 <= e.mass_kg <= 0.5, name
    for name in RECEIVER_NAMES:
        e = CATALOG[name]
        assert e.inner_half_mm is not None and min(e.inner_half_mm) * 2 >= 150.0, name
        assert e.height_mm <= 70.0, name
    colours = [tuple(round(c, 2) for c in e.rgba) for e in CATALOG.values()]
    assert len(set(colours)) == len(colours)


def test_scene_steps_without_warnings_or_nans() -> None:
    scene = build_scene(full_scene())
    arm = ArmSim(scene)  # resets to home and settles 0.3 s
    for _ in range(10):  # 0.5 s more
        arm.physics_step()
    d = arm.data
    assert not np.isnan(d.qpos).any() and not np.isnan(d.qvel).any()
    assert all(int(w.number) == 0 for w in d.warning), [int(w.number) for w in d.warning]
    for name, item in scene.items.items():
        if item.qvel_adr >= 0:
            assert np.linalg.norm(d.qvel[item.qvel_adr:item.qvel_adr + 3]) < 0.01, name
            assert abs(d.xpos[item.body_id][2]) < 0.002, name  # resting on the table
    pos, mat = arm.tcp()
    assert np.allclose(pos, [0.472, 0.0, 0.360], atol=0.002)
    assert mat[2, 2] < -0.999
    assert int(mujoco.mjtCone.mjCONE_ELLIPTIC) == int(scene.model.opt.cone)
