"""LIBERO-PRO's perturbed conditions (sim.perturb): every variant of the 30 tasks applies to its
shipped BDDL file and maps; each kind changes its part and nothing else; object variants change
the object's pixels and nothing around it; environment variants change the work surface; bad
specs and no-op perturbations are refused with what is valid."""

from __future__ import annotations

import importlib.util
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import cast

import mujoco
import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL)
from sim.bddl import BddlProblem, load_bddl, parse_goal
from sim.bddl.mapping import MODEL_NAMES, map_problem
from sim.errors import SceneError
from sim.libero_assets import ObjectLook, add_object, get_model
from sim.perturb import (
    ENVIRONMENT_VARIANTS,
    KINDS,
    OBJECT_VARIANTS,
    PerturbError,
    PerturbKind,
    PerturbSpec,
    add_instance,
    apply,
    apply_environment,
    available,
    parse_perturb,
    task_perturbations,
    task_stems,
    variants,
)

ROOT = Path(__file__).resolve().parents[2]
BDDL_DIR = ROOT / "sim" / "tasks" / "bddl"
PRO_DIR = ROOT.parent / "shared" / "reference" / "libero-pro"
YAML_FILES = {"lan": "ood_language.yaml", "object": "ood_object.yaml", "swap": "ood_spatial_relation.yaml",
              "task": "ood_task.yaml", "environment": "ood_environment.yaml"}
STEMS = sorted(p.stem for p in BDDL_DIR.glob("*/*.bddl"))
ORANGE_JUICE = "pick_up_the_orange_juice_and_place_it_in_the_basket"
# LIBERO-PRO lists `milk` variants for the orange-juice task, whose scene has no milk.
KNOWN_REFUSED = {(ORANGE_JUICE, "object:0"), (ORANGE_JUICE, "object:1")}
SPATIAL = "pick_up_the_black_bowl_between_the_plate_and_the_ramekin_and_place_it_on_the_plate"
STOVE = "turn_on_the_stove"


def problem_of(stem: str) -> BddlProblem:
    return load_bddl(BDDL_DIR / task_perturbations(stem).suite / f"{stem}.bddl")


# ---- the data ------------------------------------------------------------------------------

def test_the_30_shipped_tasks_have_definitions() -> None:
    assert len(STEMS) == 30
    assert list(task_stems()) == STEMS


def test_totals_over_the_30_tasks() -> None:
    """Counted from LIBERO-PRO's five files: 3 paraphrases a task, 104 (category, variant) pairs,
    111 swap pairs, 34 new tasks, one workspace each."""
    totals = {k: sum(available(s)[k] for s in STEMS) for k in KINDS}
    assert totals == {"base": 30, "lan": 90, "object": 104, "swap": 111, "task": 34, "environment": 30}


def _yaml_counts(kind: str, entry: object) -> int:
    if isinstance(entry, list):
        return len(entry)
    assert isinstance(entry, dict)
    if kind in ("object", "swap"):
        return sum(len(v) for v in entry.values())
    return len(entry)


def test_available_matches_libero_pro_yaml() -> None:
    yaml = pytest.importorskip("yaml")
    if not PRO_DIR.is_dir():
        pytest.skip("no LIBERO-PRO reference copy beside the repo")
    for kind, name in YAML_FILES.items():
        data = yaml.safe_load((PRO_DIR / "perturbations" / name).read_text(encoding="utf-8"))
        seen = 0
        for tasks in data.values():
            for stem, entry in tasks.items():
                assert available(stem)[cast(PerturbKind, kind)] == _yaml_counts(kind, entry), (kind, stem)
                seen += 1
        assert seen == 30, kind


def test_shipped_data_is_what_the_converter_writes() -> None:
    pytest.importorskip("yaml")
    if not PRO_DIR.is_dir():
        pytest.skip("no LIBERO-PRO reference copy beside the repo")
    spec = importlib.util.spec_from_file_location("convert_pro", ROOT / "scripts" / "convert_libero_pro_perturbations.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--reference", str(PRO_DIR), "--check"]) == 0
    assert mod.repair_parentheses("(On a b))") == "(On a b)"


def test_every_variant_name_is_realised_and_documented() -> None:
    used = {(cat, v) for s in STEMS for cat, v in task_perturbations(s).objects}
    for cat, name in used:
        assert name in OBJECT_VARIANTS, name
        assert OBJECT_VARIANTS[name].category == cat, name
        assert cat in MODEL_NAMES, cat
    assert {v for _, v in used} == set(OBJECT_VARIANTS), "a realisation no task uses"
    readme = (ROOT / "sim" / "perturb" / "README.md").read_text(encoding="utf-8")
    for name in (*OBJECT_VARIANTS, *ENVIRONMENT_VARIANTS):
        assert f"| `{name}` |" in readme, f"{name} missing from the README table"
    assert OBJECT_VARIANTS["bigger_milk"].size_mm == pytest.approx(tuple(1.2 * s for s in get_model("milk").size_mm))
    assert OBJECT_VARIANTS["red_bowl"].size_mm == get_model("red_bowl").size_mm
    workspaces = {w for s in STEMS for w in task_perturbations(s).environments}
    assert workspaces == set(ENVIRONMENT_VARIANTS)


# ---- applying every variant ----------------------------------------------------------------

def _check_kind(base: BddlProblem, spec: PerturbSpec, stem: str) -> None:
    tp = task_perturbations(stem)
    out = apply(base, spec, stem)
    new, rec = out.problem, out.record
    assert (rec.kind, rec.index, rec.task) == (spec.kind, spec.index, stem)
    assert rec.description
    if spec.kind == "base":
        assert new is base and rec.changed == () and not out.object_variants and out.environment is None
    elif spec.kind == "lan":
        assert new.language == tp.paraphrases[spec.index] != base.language
        assert replace(new, language=base.language) == base
        assert rec.changed == ("language",)
        assert (rec.instruction_before, rec.instruction_after) == (base.language, new.language)
    elif spec.kind == "task":
        nt = tp.tasks[spec.index]
        assert new.language == nt.language and new.obj_of_interest == nt.obj_of_interest
        assert new.goal.render() != base.goal.render()
        assert new.goal.render() == parse_goal(nt.goal).render() == rec.goal_after
        assert replace(new, goal=base.goal, language=base.language, obj_of_interest=base.obj_of_interest) == base
        assert {"language", "goal"} <= set(rec.changed)
    elif spec.kind == "swap":
        a, b = tp.swaps[spec.index]
        differ = [(x, y) for x, y in zip(base.init, new.init, strict=True) if x.render() != y.render()]
        assert len(differ) == 2
        before = {x.args[0]: x for x, _ in differ}
        after = {y.args[0]: y for _, y in differ}
        assert set(before) == set(after) == {a, b}
        assert (after[a].predicate, after[a].args[1]) == (before[b].predicate, before[b].args[1])
        assert (after[b].predicate, after[b].args[1]) == (before[a].predicate, before[a].args[1])
        assert replace(new, init=base.init) == base
        assert rec.changed == ("init",) and len(rec.swaps) == 1
        assert (rec.swaps[0].first_before, rec.swaps[0].first_after) == (before[a].render(), after[a].render())
        placed = {pl.instance: pl.where for pl in map_problem(new).placements}
        assert (placed[a], placed[b]) == (before[b].args[1], before[a].args[1])
    elif spec.kind == "object":
        cat, name = tp.objects[spec.index]
        assert new is base and rec.changed == ("objects",)
        assert set(out.object_variants) == {i.name for i in base.instances if i.category == cat} != set()
        assert all(v.name == name and v.category == cat for v in out.object_variants.values())
        assert dict(rec.replacements) == {i: name for i in out.object_variants}
    else:
        assert new is base and rec.changed == ("environment",) and out.environment is not None
        assert out.environment.replaces == tp.environments[spec.index]
        assert base.instance(out.environment.replaces) is not None
        assert rec.environment == out.environment.name
    map_problem(new)
    assert rec.to_json()["perturb"] == str(spec)


@pytest.mark.parametrize("stem", STEMS)
def test_every_variant_applies_and_maps(stem: str) -> None:
    base = problem_of(stem)
    refused = set()
    for spec in variants(stem):
        if (stem, str(spec)) in KNOWN_REFUSED:
            with pytest.raises(PerturbError, match="scene has no milk.*change nothing"):
                apply(base, spec, stem)
            refused.add((stem, str(spec)))
            continue
        _check_kind(base, spec, stem)
    assert refused == {r for r in KNOWN_REFUSED if r[0] == stem}
    assert [s.kind for s in variants(stem)].count("base") == 1


def test_the_repaired_goal_is_recorded() -> None:
    stem = "pick_up_the_black_bowl_on_the_cookie_box_and_place_it_on_the_plate"
    out = apply(problem_of(stem), PerturbSpec("task", 0), stem)
    assert out.problem.goal.render() == "(On akita_black_bowl_2 plate_1)"
    assert any("unbalanced" in n for n in out.record.notes)


# ---- refusals ------------------------------------------------------------------------------

def test_a_bad_spec_names_what_is_valid() -> None:
    with pytest.raises(PerturbError, match="base, lan, object, swap, task, environment"):
        parse_perturb("colour")
    with pytest.raises(PerturbError, match=r"lan:0\.\.lan:2"):
        parse_perturb("lan:99", STOVE)
    with pytest.raises(PerturbError, match="not a whole number"):
        parse_perturb("lan:two")
    with pytest.raises(PerturbError, match="count from 0"):
        parse_perturb("swap:-1")
    with pytest.raises(PerturbError, match=r"valid: task:0;"):
        apply(problem_of(STOVE), PerturbSpec("task", 1), STOVE)
    with pytest.raises(PerturbError, match=f"valid: .*{STOVE}"):
        available("turn_on_the_oven")
    assert parse_perturb(" LAN ") == PerturbSpec("lan", 0)
    assert parse_perturb("swap:1", SPATIAL) == PerturbSpec("swap", 1) and str(PerturbSpec("swap", 3)) == "swap:3"
    with pytest.raises(PerturbError, match=r"swap:0\.\.swap:1"):
        parse_perturb("swap:3", SPATIAL)


def test_perturbations_that_change_nothing_are_refused() -> None:
    tp = task_perturbations(STOVE)
    base = problem_of(STOVE)
    same_words = replace(base, language=tp.paraphrases[0].upper())
    with pytest.raises(PerturbError, match="own instruction"):
        apply(same_words, PerturbSpec("lan", 0), STOVE)
    same_goal = replace(base, goal=parse_goal(tp.tasks[0].goal))
    with pytest.raises(PerturbError, match="own goal"):
        apply(same_goal, PerturbSpec("task", 0), STOVE)
    a, b = tp.swaps[0]
    init = tuple(replace(x, args=(x.args[0], next(y for y in base.init if y.args[0] == b).args[1]))
                 if x.args[0] == a else x for x in base.init)
    with pytest.raises(PerturbError, match="share a placement"):
        apply(replace(base, init=init), PerturbSpec("swap", 0), STOVE)
    with pytest.raises(PerturbError, match="not from turn_on_the_stove.bddl"):
        apply(problem_of(SPATIAL), PerturbSpec("lan", 0), STOVE)
    no_table = replace(base, fixtures=tuple(f for f in base.fixtures if f.name != "main_table"))
    with pytest.raises(PerturbError, match="does not declare"):
        apply(no_table, PerturbSpec("environment", 0), STOVE)


# ---- looks in the scene --------------------------------------------------------------------

SLOT_M = 2.0
W, H = 160, 120


def _xyaxes(eye: np.ndarray, target: np.ndarray) -> list[float]:
    f = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return [*x, *np.cross(x, f)]


def _add_camera(spec: mujoco.MjSpec, name: str, eye: tuple[float, float, float], target: tuple[float, float, float]) -> None:
    spec.worldbody.add_camera(name=name, pos=list(eye), xyaxes=_xyaxes(np.array(eye), np.array(target)), fovy=45.0)


def _stage() -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.visual.quality.offsamples = 0  # no multisampling: background pixels are exactly equal
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL),
                             castshadow=0, diffuse=[0.7, 0.7, 0.7])
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[100, 100, 0.1], rgba=[0.3, 0.45, 0.3, 1])
    return spec


def _renders(spec: mujoco.MjSpec, cameras: list[str]) -> Iterator[tuple[mujoco.MjModel, np.ndarray, np.ndarray]]:
    """(model, rgb, geom id per pixel or -1) for each camera, from one compiled model and renderer."""
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, H, W) as r:
        for cam in cameras:
            r.update_scene(data, cam)
            rgb = r.render().astype(np.int16)
            r.enable_segmentation_rendering()
            r.update_scene(data, cam)
            seg = r.render()
            r.disable_segmentation_rendering()
            yield model, rgb, np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)


def _root_body(model: mujoco.MjModel, geom: np.ndarray) -> np.ndarray:
    return np.where(geom >= 0, model.body_rootid[model.geom_bodyid[np.maximum(geom, 0)]], -1)


@pytest.fixture(scope="module")
def object_renders() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Every object variant beside its category's model, in two scenes alike but for it: the base
    model at slot i in one, the variant at slot i in the other, each seen by camera i."""
    names = list(OBJECT_VARIANTS)
    base, var = _stage(), _stage()
    for i, name in enumerate(names):
        v = OBJECT_VARIANTS[name]
        y = SLOT_M * i  # side by side, each camera looking along -x: the neighbours are far out of view
        add_object(base, MODEL_NAMES[v.category], f"slot{i}", (0.0, y, 0.0))
        add_instance(var, MODEL_NAMES[v.category], f"slot{i}", (0.0, y, 0.0), variant=v)
        for spec in (base, var):
            _add_camera(spec, f"cam{i}", (0.55, y, 0.4), (0.0, y, 0.08))
    cams = [f"cam{i}" for i in range(len(names))]
    out = {}
    for (m0, rgb0, g0), (m1, rgb1, g1), name in zip(_renders(base, cams), _renders(var, cams), names, strict=True):
        slot = f"slot{names.index(name)}"
        out[name] = (rgb0, _root_body(m0, g0) == m0.body(slot).id, rgb1, _root_body(m1, g1) == m1.body(slot).id)
    return out


@pytest.mark.parametrize("name", list(OBJECT_VARIANTS))
def test_an_object_variant_changes_its_pixels_and_nothing_else(name: str, object_renders: dict) -> None:
    rgb0, in0, rgb1, in1 = object_renders[name]
    obj = in0 | in1
    assert obj.sum() > 40, f"{name}: the object is hardly in view ({obj.sum()} px)"
    assert np.array_equal(rgb0[~obj], rgb1[~obj]), f"{name}: pixels off the object changed"
    diff = np.abs(rgb0 - rgb1).sum(axis=2)[obj]
    assert diff.mean() > 20 and (diff > 30).mean() > 0.2, f"{name}: the object looks the same (mean {diff.mean():.1f})"


def test_a_look_names_its_materials_per_variant_and_scales_the_model() -> None:
    spec = _stage()
    add_object(spec, "wooden_cabinet", "plain", (0.0, 0.0, 0.0))
    add_object(spec, "wooden_cabinet", "small", (1.0, 0.0, 0.0), look=ObjectLook("small", scale=0.5))
    add_object(spec, "milk", "milk", (2.0, 0.0, 0.0))
    add_object(spec, "milk", "big_milk", (3.0, 0.0, 0.0), look=ObjectLook("big", scale=1.5, rgba=(1, 0.9, 0.3, 1)))
    m = spec.compile()
    for g in ("c0", "c3", "c7"):
        assert np.allclose(m.geom(f"small/{g}").size, 0.5 * m.geom(f"plain/{g}").size)
        assert np.allclose(m.geom(f"small/{g}").pos, 0.5 * m.geom(f"plain/{g}").pos)
    assert np.allclose(m.body("small/cabinet_top").pos, 0.5 * m.body("plain/cabinet_top").pos)
    assert np.allclose(m.jnt_range[m.joint("small/top_level").id], 0.5 * m.jnt_range[m.joint("plain/top_level").id])
    for site in (m.site(i).name for i in range(m.nsite) if m.site(i).name.startswith("plain/")):  # LIBERO's regions
        twin = site.replace("plain/", "small/", 1)
        assert np.allclose(m.site(twin).pos, 0.5 * m.site(site).pos) and np.allclose(m.site(twin).size, 0.5 * m.site(site).size)
    assert m.body_subtreemass[m.body("big_milk").id] == pytest.approx(m.body_subtreemass[m.body("milk").id])
    plain_mat, big_mat = (int(m.geom_matid[m.geom(g).id]) for g in ("milk/v0", "big_milk/v0"))
    assert m.mat(plain_mat).name == "libero/milk/textured" and np.allclose(m.mat_rgba[plain_mat], [1, 1, 1, 1])
    assert m.mat(big_mat).name == "libero/milk/textured@big" and np.allclose(m.mat_rgba[big_mat], [1, 0.9, 0.3, 1])
    lo, hi = m.geom_aabb[m.geom("milk/v0").id], m.geom_aabb[m.geom("big_milk/v0").id]
    assert np.allclose(hi[3:], 1.5 * lo[3:], rtol=1e-3)  # the visual mesh scaled too


def test_a_look_that_does_not_fit_is_refused() -> None:
    with pytest.raises(SceneError, match="valid: textured"):
        add_object(mujoco.MjSpec(), "milk", "m", look=ObjectLook("x", rgba=(1, 0, 0, 1), materials=("label",)))
    with pytest.raises(SceneError, match="scale"):
        add_object(mujoco.MjSpec(), "milk", "m", look=ObjectLook("x", scale=0.0))
    spec = mujoco.MjSpec()
    add_object(spec, "milk", "a", look=ObjectLook("x", rgba=(1, 0, 0, 1)))
    with pytest.raises(SceneError, match="two colours"):
        add_object(spec, "milk", "b", look=ObjectLook("x", rgba=(0, 1, 0, 1)))


@pytest.mark.parametrize("workspace", list(ENVIRONMENT_VARIANTS))
def test_an_environment_variant_changes_the_work_surface(workspace: str) -> None:
    from sim.scene import build_spec

    specs = []
    for restyle in (False, True):
        spec = build_spec([])
        spec.visual.quality.offsamples = 0
        _add_camera(spec, "env", (1.1, 0.35, 0.6), (0.35, 0.0, 0.0))
        if restyle:
            apply_environment(spec, ENVIRONMENT_VARIANTS[workspace])
        specs.append(spec)
    (model, rgb0, geom), = _renders(specs[0], ["env"])
    (_, rgb1, _), = _renders(specs[1], ["env"])
    surface = geom == model.geom("table").id
    floor = geom == model.geom("floor").id
    assert surface.mean() > 0.3, "the camera should see mostly table"
    diff = np.abs(rgb0 - rgb1).sum(axis=2)
    assert diff[surface].mean() > 15, f"{workspace}: the work surface looks the same"
    rest = ~surface & ~floor
    assert rest.any() and np.array_equal(rgb0[rest], rgb1[rest]), "the robot and the rest must not change"


def test_apply_environment_needs_the_arena() -> None:
    with pytest.raises(SceneError, match="lacks 'table', 'floor'"):
        apply_environment(mujoco.MjSpec(), ENVIRONMENT_VARIANTS["main_table"])
