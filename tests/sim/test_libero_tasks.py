"""The 30 LIBERO-PRO base tasks: registered from the shipped BDDL files, laid out reproducibly and
without overlaps, started in LIBERO's initial articulation, judged by their BDDL goals."""

from __future__ import annotations

import json

import mujoco
import pytest

from server.cli import main
from sim.armsim import ArmSim
from sim.env import TaskEnv
from sim.scene import footprint_gap_mm
from sim.tasks import get_task, list_tasks
from sim.tasks.libero import bddl_files
from sim.tasks.libero_layout import surface_top_mm
from sim.world import set_object_pose

SUITES = ("libero_spatial", "libero_object", "libero_goal")
LIBERO_IDS = sorted(t.id for s in SUITES for t in list_tasks(s))


@pytest.mark.parametrize("suite", SUITES)
def test_each_suite_has_its_ten_bddl_tasks(suite: str, capsys: pytest.CaptureFixture[str]) -> None:
    tasks = list_tasks(suite)
    assert sorted(t.id for t in tasks) == sorted(p.stem for p in bddl_files(suite))
    assert len(tasks) == 10
    assert main(["tasks", "--suite", suite, "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert sorted(t["id"] for t in listed) == sorted(t.id for t in tasks)
    assert all(t["goal"] for t in listed)


@pytest.mark.parametrize("task_id", LIBERO_IDS)
def test_layouts_are_seeded_and_do_not_overlap(task_id: str) -> None:
    task = get_task(task_id)
    for seed in range(3):
        a = task.layout(seed)
        assert a == task.layout(seed)
        assert {p.name for p in a} == set(task.items)
        table = [p for p in a if p.on_table]
        for i, p in enumerate(table):
            for q in table[i + 1:]:
                assert footprint_gap_mm(p, q) >= 0.0, (p, q)
        for p in a:
            if not p.on_table:
                assert p.support in task.items and p.z_mm > 0.0


def test_libero_object_is_laid_out_on_the_floor_arena() -> None:
    assert {get_task(t).arena for t in LIBERO_IDS if t.startswith("pick_up_the_") and "bowl" not in t} == {"floor"}
    assert get_task("put_the_bowl_on_the_plate").arena == "table"


def test_the_bowl_in_the_open_drawer_starts_there() -> None:
    """(:init (In bowl top_region) (Open top_region)): the drawer starts open past LIBERO's
    threshold and the bowl rests inside its region, not on the cabinet."""
    task = get_task("pick_up_the_black_bowl_in_the_top_drawer_of_the_wooden_cabinet_and_place_it_on_the_plate")
    assert task.initial_joints == {"wooden_cabinet_1/top_level": pytest.approx(-0.15)}
    with TaskEnv(task, seed=0) as env:
        snap = env.robot.snapshot()
        assert snap.joints["wooden_cabinet_1/top_level"] < -0.14
        region = snap.regions["wooden_cabinet_1_top_region"]
        assert region.contains(snap.obj("akita_black_bowl_1").body().center_mm)
        assert not env.success().success


def test_the_bowl_on_the_stove_rests_on_its_burner_plate_not_inside_it() -> None:
    """LIBERO's cook_region site lies 23 mm under the converted stove's burner plate: the layout
    puts the bowl on the collision surface (45.5 mm), so it starts resting there, free to lift,
    not sunk into the stove (where the solver held it fast and every rim grasp slipped)."""
    task = get_task("pick_up_the_black_bowl_on_the_stove_and_place_it_on_the_plate")
    stove = next(p for p in task.layout(0) if p.catalog == "flat_stove")
    bowl = next(p for p in task.layout(0) if p.support == stove.name)
    assert surface_top_mm(stove, bowl.x_mm, bowl.y_mm) == pytest.approx(45.5, abs=0.2)
    assert bowl.z_mm == pytest.approx(46.5, abs=0.2)
    assert surface_top_mm(stove, stove.x_mm + 300.0, stove.y_mm) is None  # off the stove
    with TaskEnv(task, seed=0) as env:
        body = env.robot.snapshot().obj(bowl.name).body()
        assert body.pos_mm[2] == pytest.approx(45.5, abs=1.5)


def test_goal_trees_judge_regions_and_articulations() -> None:
    """On(bowl, stove cook_region): false where the bowl starts, true once it rests on the burner;
    TurnOn(stove) reads the knob against LIBERO's 0.5 rad."""
    with TaskEnv(get_task("put_the_bowl_on_the_stove"), seed=0) as env:
        assert not env.success().success
        snap = env.robot.snapshot()
        burner = snap.regions["flat_stove_1_cook_region"]
        top = burner.center_mm[2] + burner.half_mm[2]
        env.robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "akita_black_bowl_1", burner.center_mm[0] - 3.0,
                                                                burner.center_mm[1] - 2.3, top + 1.0))
        env.robot.run_on_sim_thread(lambda sim: [mujoco.mj_step(sim.model, sim.data) for _ in range(400)])
        check = env.success()
        assert check.success, check.explain()
    with TaskEnv(get_task("turn_on_the_stove"), seed=0) as env:
        assert not env.success().success

        def turn(sim: ArmSim) -> None:
            m, d = sim.model, sim.data
            d.qpos[m.jnt_qposadr[m.joint("flat_stove_1/button").id]] = 0.6
            mujoco.mj_forward(m, d)
        env.robot.run_on_sim_thread(turn)
        check = env.success()
        assert check.success and "LIBERO: >= 0.5" in check.explain(), check.explain()


def test_a_recoloured_cabinet_is_judged_as_a_cabinet() -> None:
    """An object variant of a fixture (LIBERO-PRO's yellow cabinet) keeps its model's articulation
    thresholds, and variant entries stay out of the catalog's list of models."""
    from sim.catalog import CATALOG
    from sim.tasks.perturbed import perturbed_task

    task = perturbed_task(get_task("open_the_middle_drawer_of_the_cabinet"), "object:0")
    with TaskEnv(task, seed=0) as env:
        check = env.success()
    assert not check.success and "LIBERO: < -0.14" in check.explain(), check.explain()
    assert all("@" not in name for name in CATALOG)
