"""The composed scene steps cleanly (no warnings, no NaNs) and the catalog is well formed."""

from __future__ import annotations

import mujoco
import numpy as np

import sim  # noqa: F401  (sets MUJOCO_GL)
from sim.armsim import ArmSim
from sim.catalog import CATALOG, OBJECT_NAMES, RECEIVER_NAMES, get_entry
from sim.gripper import MAX_GAP_M
from sim.scene import Placement, build_scene
from sim.tasks import list_tasks

# Every catalog model once, fixtures included, clear of each other and of the arm's home pose
# (turned-rectangle / circle footprints at least 15 mm apart; the x < 620 mm band in front of the
# robot left free for the arm).
FULL_SCENE = (
    ("wine_rack", 260, -450), ("wooden_cabinet", 260, 460), ("flat_stove", 260, 230), ("wooden_tray", 260, -220),
    ("basket", 490, 520), ("plate", 480, -540), ("white_yellow_mug", 480, -380), ("porcelain_mug", 480, 360),
    ("black_bowl", 480, -240), ("red_coffee_mug", 490, 220), ("ramekin", 550, -150), ("red_bowl", 580, -460),
    ("white_bowl", 580, -300), ("alphabet_soup", 580, 310), ("tomato_sauce", 580, 160),
    ("chocolate_pudding", 600, -590), ("cream_cheese", 600, 400), ("butter", 610, -380), ("milk", 620, 600),
    ("orange_juice", 620, 530), ("ketchup", 460, -150), ("wine_bottle", 590, 240), ("salad_dressing", 610, -220),
    ("bbq_sauce", 610, -530), ("cookies", 620, 100),
)


def full_scene() -> list[Placement]:
    return [Placement(n, f"{n}_1", float(x), float(y)) for n, x, y in FULL_SCENE]


def test_the_full_scene_holds_every_catalog_model() -> None:
    assert sorted(n for n, _, _ in FULL_SCENE) == sorted(CATALOG)


def test_catalog_is_graspable_and_distinct() -> None:
    assert len(OBJECT_NAMES) >= 7 and len(RECEIVER_NAMES) >= 4
    open_mm = MAX_GAP_M * 1000.0
    for name in OBJECT_NAMES:
        e = CATALOG[name]
        assert e.graspable and e.kind == "object", name
        assert 0.05 <= e.mass_kg <= 0.5, name
        if e.grasp == "body":  # the open fingers span it with room to spare
            assert 15.0 <= e.width_mm <= open_mm - 12.0, name
        else:  # by the rim: one finger either side of a thin wall inside the footprint
            assert e.grasp == "rim" and e.shape == "round", name
            assert 0.0 < e.wall_mm <= 10.0 and 0.0 < e.rim_radius_mm < max(e.half_extents_mm[:2]), name
    for name in RECEIVER_NAMES:
        e = CATALOG[name]
        assert e.inner_half_mm is not None, name
        assert all(0.0 < i < h for i, h in zip(e.inner_half_mm, e.half_extents_mm[:2], strict=True)), name
        assert 0.0 <= e.floor_top_mm <= e.height_mm + 0.5, name  # the floor is inside it (a plate's: its top)
    for task in list_tasks("pick_place") + list_tasks("scene_shift") + list_tasks("prompt_shift"):
        if task.libero is not None:  # a LIBERO scene's instances and regions (checked by the BDDL reader)
            continue
        rec, tgt = CATALOG[task.receiver], CATALOG[task.target]
        assert rec.inner_half_mm is not None
        if task.relation == "in":  # the target lies inside the inner region on its narrow side at least
            assert min(tgt.half_extents_mm[:2]) < min(rec.inner_half_mm), task.id
    descriptions = [e.description for e in CATALOG.values()]
    assert len(set(descriptions)) == len(descriptions)
    for task in list_tasks():  # what one scene shows is told apart by colour (the streamed scene's rgba)
        models = {p.catalog for p in task.layout(0)}
        colours = {tuple(round(c, 2) for c in get_entry(m).rgba) for m in models}
        assert len(colours) == len(models), task.id


def test_scene_steps_without_warnings_or_nans() -> None:
    scene = build_scene(full_scene())
    arm = ArmSim(scene)  # resets to home and settles 0.3 s
    for _ in range(10):  # 0.5 s more
        arm.physics_step()
    d = arm.data
    assert not np.isnan(d.qpos).any() and not np.isnan(d.qvel).any()
    assert all(int(w.number) == 0 for w in d.warning), [int(w.number) for w in d.warning]
    free = 0
    for name, item in scene.items.items():
        if item.qvel_adr >= 0:
            free += 1
            assert np.linalg.norm(d.qvel[item.qvel_adr:item.qvel_adr + 3]) < 0.01, name
            assert abs(d.xpos[item.body_id][2]) < 0.002, name  # resting on the table
    assert free == len(CATALOG) - sum(e.kind == "fixture" for e in CATALOG.values())
    pos, mat = arm.tcp()
    assert np.allclose(pos, [0.472, 0.0, 0.360], atol=0.002)
    assert mat[2, 2] < -0.999
    assert int(mujoco.mjtCone.mjCONE_ELLIPTIC) == int(scene.model.opt.cone)
