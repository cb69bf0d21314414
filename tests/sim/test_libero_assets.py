"""The converted LIBERO assets (sim/assets/libero): each loads, rests on a plane, is the size LIBERO
models, can be grasped, fits the size budget; two instances of one model coexist; six HOPE
packages render with their labels at 640x480."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL)
from harness.robot import CancelToken, GripperStep, TranslateStep, WaitStep
from sim.armsim import ArmSim
from sim.cameras import CameraRig
from sim.catalog import get_entry
from sim.errors import SceneError, UnknownCatalogEntry
from sim.gripper import MAX_GAP_M
from sim.libero_assets import ASSET_DIR, COLLISION_GROUP, VISUAL_GROUP, add_object, get_model, model_names
from sim.libero_table import CLOSE_CAMERA, HOPE_SIX, build_libero_spec
from sim.motion import MotionExecutor, SpeedLimits
from sim.scene import Scene, SceneItem
from sim.xarm6 import set_model_options

HOPE = ("alphabet_soup", "bbq_sauce", "butter", "chocolate_pudding", "cookies", "cream_cheese", "ketchup", "milk",
        "orange_juice", "salad_dressing", "tomato_sauce")
NEEDED = HOPE + ("ramekin", "plate", "black_bowl", "red_bowl", "white_bowl", "basket", "wine_bottle", "wine_rack",
                 "wooden_tray", "porcelain_mug", "red_coffee_mug", "white_yellow_mug", "wooden_cabinet", "flat_stove")
# Collision extents in mm as the libero-assets README lists them (LIBERO's own frame; ours may be tilted upright).
README_EXTENTS = {
    "alphabet_soup": (62, 76, 62), "bbq_sauce": (47, 29, 107), "butter": (76, 40, 17), "chocolate_pudding": (80, 46, 27),
    "cookies": (62, 83, 19), "cream_cheese": (81, 43, 18), "ketchup": (56, 146, 37), "milk": (53, 131, 53),
    "orange_juice": (53, 131, 53), "salad_dressing": (53, 146, 36), "tomato_sauce": (62, 76, 62), "ramekin": (89, 89, 42),
    "wine_bottle": (43, 44, 157),
}
BUDGET_BYTES = 30 * 1024 * 1024
SIZE = (640, 480)


def test_every_needed_model_is_converted() -> None:
    missing = sorted(set(NEEDED) - set(model_names()))
    assert not missing, f"not converted: {missing}"
    assert (ASSET_DIR / "LICENSE").is_file() and "MIT" in (ASSET_DIR / "LICENSE").read_text()
    provenance = (ASSET_DIR / "PROVENANCE.md").read_text()
    for name in ("black_bowl", "basket"):
        assert get_model(name).stand_in, name
        assert name in provenance
    assert not get_model("ketchup").stand_in


def test_unknown_model_lists_valid_names() -> None:
    with pytest.raises(UnknownCatalogEntry, match="ketchup"):
        get_model("ketchupp")


def _plane_spec() -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    set_model_options(spec)
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], condim=4,
                            friction=[0.8, 0.01, 0.0005])
    return spec


@pytest.mark.parametrize("name", NEEDED)
def test_rests_on_a_plane(name: str) -> None:
    """0.5 s on a plane: no NaN, no MuJoCo warning, upright, at rest on its bottom (z = 0)."""
    spec = _plane_spec()
    add_object(spec, name, f"{name}_1", (0.0, 0.0, 0.002), 30.0)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(int(0.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert [int(w.number) for w in data.warning] == [0] * len(data.warning), name
    body = model.body(f"{name}_1").id
    z_axis = data.xmat[body].reshape(3, 3)[:, 2]
    assert z_axis[2] > 0.99, f"{name} tipped: z axis {z_axis}"
    assert abs(data.xpos[body][2]) < 0.003, f"{name} origin at z {data.xpos[body][2]:.4f} m"
    if get_model(name).kind != "fixture":
        jnt = model.joint(f"{name}_1/free")
        speed = np.linalg.norm(data.qvel[model.jnt_dofadr[jnt.id]:model.jnt_dofadr[jnt.id] + 6])
        assert speed < 0.02, f"{name} still moving at {speed:.3f}"
        assert abs(model.body_subtreemass[body] - get_model(name).mass_kg) < 1e-6


@pytest.mark.parametrize("name", NEEDED)
def test_geoms_follow_the_contract(name: str) -> None:
    """Visual geoms never collide; collision geoms are hidden from cameras and use condim >= 4."""
    spec = _plane_spec()
    add_object(spec, name, "x")
    model = spec.compile()
    vis = [g for g in range(model.ngeom) if model.geom_group[g] == VISUAL_GROUP]
    col = [g for g in range(model.ngeom) if model.geom_group[g] == COLLISION_GROUP and model.geom_contype[g]]
    assert vis and col
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in vis)
    assert all(model.geom_condim[g] >= 4 for g in col)
    meshes = [int(model.geom_dataid[g]) for g in vis if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_MESH)]
    for mid in meshes:  # a few thousand vertices at most (MuJoCo counts three per textured triangle)
        assert model.mesh_facenum[mid] <= 5000, (name, model.mesh(mid).name, model.mesh_facenum[mid])


@pytest.mark.parametrize("name", [n for n in NEEDED if get_model(n).graspable])
def test_graspable_within_the_gripper_opening(name: str) -> None:
    m = get_model(name)
    opening_mm = MAX_GAP_M * 1000.0
    if m.meta["grasp"] == "side":
        assert m.min_side_mm < opening_mm - 10.0, (name, m.size_mm)
    else:  # rim: a mug wider than the opening is held by its wall; some wall box must fit between the fingers
        walls = [2 * min(c["size"]) * 1000.0 for c in m.meta["bodies"][0]["collisions"]]
        assert min(walls) < 20.0, (name, walls)
    assert 0.05 <= m.mass_kg <= 0.5, (name, m.mass_kg)


@pytest.mark.parametrize("name", sorted(README_EXTENTS))
def test_size_matches_libero_collision_extents(name: str) -> None:
    ours = sorted(get_model(name).size_mm)
    theirs = sorted(float(v) for v in README_EXTENTS[name])
    assert np.allclose(ours, theirs, atol=3.0), (name, ours, theirs)
    assert np.allclose(sorted(get_model(name).meta["libero_collision_extents_mm"]), theirs, atol=3.0)


def test_total_size_under_budget() -> None:
    total = sum(p.stat().st_size for p in (ASSET_DIR.parent).rglob("*") if p.is_file())
    assert total < BUDGET_BYTES, f"sim/assets holds {total / 1e6:.1f} MB"
    for tex in ASSET_DIR.rglob("*.png"):
        header = tex.read_bytes()[16:24]
        width, height = int.from_bytes(header[:4], "big"), int.from_bytes(header[4:], "big")
        assert max(width, height) <= 1024, tex


def test_two_instances_of_one_model_coexist() -> None:
    spec = _plane_spec()
    add_object(spec, "black_bowl", "black_bowl_1", (0.0, 0.0, 0.001))
    add_object(spec, "black_bowl", "black_bowl_2", (0.25, 0.0, 0.001), 45.0)
    with pytest.raises(SceneError, match="black_bowl_2"):
        add_object(spec, "black_bowl", "black_bowl_2", (0.5, 0.0, 0.001))
    model = spec.compile()
    assert model.nmesh == 1  # the mesh is shared, the bodies are not
    data = mujoco.MjData(model)
    for _ in range(250):
        mujoco.mj_step(model, data)
    a, b = model.body("black_bowl_1").id, model.body("black_bowl_2").id
    assert a != b
    assert np.allclose(data.xpos[a][:2], (0.0, 0.0), atol=0.003)
    assert np.allclose(data.xpos[b][:2], (0.25, 0.0), atol=0.003)
    assert {model.joint("black_bowl_1/free").id, model.joint("black_bowl_2/free").id} == {0, 1}


def _render(spec: mujoco.MjSpec) -> tuple[mujoco.MjModel, np.ndarray, np.ndarray, float]:
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rig = CameraRig(model)
    try:
        rig.rgb(data, CLOSE_CAMERA, SIZE)
        t0 = time.perf_counter()
        for _ in range(3):
            rgb = rig.rgb(data, CLOSE_CAMERA, SIZE)
        ms = (time.perf_counter() - t0) / 3 * 1000.0
        seg = rig.segmentation(data, CLOSE_CAMERA, SIZE)
    finally:
        rig.close()
    return model, rgb, seg, ms


def test_renders_six_hope_packages_with_their_labels(tmp_path: Path) -> None:
    """640x480 of today's scene with six converted HOPE packages on the wood table: each is seen,
    and its printed texture changes its pixels (against the same scene with the textures taken
    off); prints the render time."""
    import cv2

    model, rgb, seg, ms = _render(build_libero_spec(HOPE_SIX))
    print(f"render 640x480 of six HOPE packages, shadows off: {ms:.1f} ms")
    cv2.imwrite(str(tmp_path / "hope.png"), rgb[:, :, ::-1])
    plain_spec = build_libero_spec(HOPE_SIX)
    for mat in plain_spec.materials:
        if mat.name.startswith("libero/") and not mat.name.startswith("libero/textures/"):
            mat.textures = [""] * int(mujoco.mjtTextureRole.mjNTEXROLE)
    _, plain, _, _ = _render(plain_spec)
    assert rgb.shape == (480, 640, 3)
    for _, instance, *_ in HOPE_SIX:
        mask = np.isin(seg, np.nonzero(model.geom_bodyid == model.body(instance).id)[0])
        assert mask.sum() > 1500, f"{instance}: {mask.sum()} px"
        diff = np.abs(rgb[mask].astype(float) - plain[mask].astype(float)).mean()
        assert diff > 30.0, f"{instance}: the texture changes its pixels by only {diff:.1f}"
        assert rgb[mask].astype(float).std(axis=0).max() > 15.0, instance
    ketchup = np.isin(seg, np.nonzero(model.geom_bodyid == model.body("ketchup").id)[0])
    r, g, b = rgb[ketchup].astype(float).mean(axis=0)
    assert r > g + 30 and r > b + 30, (r, g, b)  # the red bottle


def test_model_json_matches_its_files() -> None:
    for name in model_names():
        meta = json.loads((ASSET_DIR / name / "model.json").read_text())
        for body in meta["bodies"]:
            for vis in body["visuals"]:
                if vis["type"] == "mesh":
                    assert (ASSET_DIR / name / vis["mesh"]).is_file()
                if vis["material"]["texture"]:
                    assert (ASSET_DIR / name / vis["material"]["texture"]).is_file()


# ---- physical grasps with the xArm gripper (friction only), through the arm's own motion executor

GRASP_CASES = ("ketchup", "milk", "alphabet_soup", "cream_cheese", "butter", "bbq_sauce", "salad_dressing", "wine_bottle")


def _arm_on_libero_table(model_name: str, x_mm: float = 450.0, y_mm: float = 0.0) -> tuple[ArmSim, MotionExecutor]:
    model = build_libero_spec([(model_name, "obj", x_mm, y_mm, 0.0)]).compile()
    bid = model.body("obj").id
    jnt = model.joint("obj/free").id
    entry = get_entry(model_name)  # the catalog's entry for the model: held_by_contact counts graspable items only
    assert entry.graspable and entry.asset == model_name
    item = SceneItem("obj", entry, bid, tuple(int(g) for g in np.nonzero(model.geom_bodyid == bid)[0]),
                     int(model.jnt_qposadr[jnt]), int(model.jnt_dofadr[jnt]), -1)
    scene = Scene(model=model, placements=(), items={"obj": item}, table_geom=model.geom("table").id)
    arm = ArmSim(scene)
    return arm, MotionExecutor(arm, SpeedLimits(), threading.Event())


@pytest.mark.parametrize("name", GRASP_CASES)
def test_the_xarm_gripper_picks_and_holds_it(name: str) -> None:
    """Tool down, fingers across the object's y side, close, lift 100 mm, hold 1 s: the object
    comes up with the gripper, held by both pads, without slipping."""
    arm, ex = _arm_on_libero_table(name)
    try:
        height = get_model(name).size_mm[2]
        obj = arm.model.body("obj").id
        p0 = arm.data.xpos[obj].copy() * 1000.0
        tcp = arm.tcp()[0] * 1000.0
        # Pads span 5 mm below the TCP to 31 mm above; the housing starts 87 mm above it.
        grasp_z = max(7.0, min(0.5 * height, height - 45.0), height - 75.0)

        def go(dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> None:
            out = ex.execute(TranslateStep((dx, dy, dz), 100.0), CancelToken())
            assert out.status == "completed", out

        assert ex.execute(GripperStep(86.0), CancelToken()).status == "completed"
        go(p0[0] - tcp[0], p0[1] - tcp[1], 0.0)
        go(dz=grasp_z - arm.tcp()[0][2] * 1000.0)
        out = ex.execute(GripperStep(0.0), CancelToken())
        assert out.status == "completed" and out.holding, out
        assert 5.0 < out.gripper_width_mm < get_model(name).size_mm[1] + 3.0, out  # stopped on it, not closed
        go(dz=100.0)
        z_lift = arm.data.xpos[obj][2] * 1000.0
        assert z_lift - p0[2] > 80.0, f"{name} rose only {z_lift - p0[2]:.0f} mm"
        assert arm.held_by_contact() == "obj"
        assert ex.execute(WaitStep(1.0), CancelToken()).holding
        assert abs(arm.data.xpos[obj][2] * 1000.0 - z_lift) < 3.0, "slipped while held"
    finally:
        arm.rig.close()


def test_fixtures_keep_liberos_joints() -> None:
    """The cabinet's three drawers slide along y within LIBERO's range and a pull opens one; the
    stove's knob turns on a hinge. The fixtures' bases stay put."""
    spec = _plane_spec()
    add_object(spec, "wooden_cabinet", "cab", (0.0, 0.0, 0.0))
    add_object(spec, "flat_stove", "stove", (0.6, 0.0, 0.0))
    model = spec.compile()
    data = mujoco.MjData(model)
    drawers = [model.joint(f"cab/{n}_level") for n in ("top", "middle", "bottom")]
    for j in drawers:
        assert int(model.jnt_type[j.id]) == int(mujoco.mjtJoint.mjJNT_SLIDE)
        assert np.allclose(model.jnt_range[j.id], (-0.16, 0.01))
    knob = model.joint("stove/button")
    assert int(model.jnt_type[knob.id]) == int(mujoco.mjtJoint.mjJNT_HINGE)
    assert np.allclose(model.jnt_range[knob.id], (-0.005, 2.1))  # radians, whatever unit the spec reads
    top = drawers[0]
    data.qfrc_applied[model.jnt_dofadr[top.id]] = -20.0  # pull the top drawer out
    data.qfrc_applied[model.jnt_dofadr[knob.id]] = 1.0  # turn the knob (damping 1 N m s: ~1 rad/s)
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert [int(w.number) for w in data.warning] == [0] * len(data.warning)
    q_top = data.qpos[model.jnt_qposadr[top.id]]
    assert -0.165 < q_top < -0.10, q_top
    for j in drawers[1:]:
        assert abs(data.qpos[model.jnt_qposadr[j.id]]) < 0.01
    assert 0.5 < data.qpos[model.jnt_qposadr[knob.id]] <= 2.1 + 0.01
    assert np.allclose(data.xpos[model.body("cab").id], (0.0, 0.0, 0.0))
