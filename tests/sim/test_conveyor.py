"""The single-pass conveyor (sim.conveyor): riders follow the script, a two-finger grasp hands one
to ordinary dynamics, an unheld rider leaves the belt at its end for good; the conveyor tasks'
layouts, the belt in the scene and in what the dashboard draws."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sim  # noqa: F401  (sets MUJOCO_GL)
from harness.robot import CancelToken, WaitStep
from server.cli import main
from sim.conveyor import PARKING_MM, Conveyor, ConveyorSpec, Rider
from sim.env import TaskEnv
from sim.scene_stream import describe, moving_bodies
from sim.tasks import get_task, list_tasks
from sim.tasks.dynamic import BELT, DYNAMIC_MANIPULATION
from sim.tasks.spec import TaskSpec

FAST = ConveyorSpec(start_xy_mm=(480.0, 200.0), heading_deg=-90.0, length_mm=300.0, width_mm=150.0, speed_mm_s=40.0)


def _fast_task() -> TaskSpec:
    return TaskSpec("test_fast_belt", "pick up the ketchup from the conveyor belt and place it in the basket", "test",
                    "ketchup", "basket", "in", ("butter",), conveyor=FAST)


def _pos(env: TaskEnv, name: str) -> np.ndarray:
    sim_ = env.robot._sim  # noqa: SLF001  (the simulator state: what the test checks)
    return sim_.data.xpos[sim_.model.body(name).id] * 1000.0


def test_a_rider_must_start_on_the_belt() -> None:
    with pytest.raises(ValueError, match="starts off the belt"):
        ConveyorSpec((480.0, 200.0), -90.0, 300.0, riders=(Rider("ketchup", 320.0),))
    with pytest.raises(ValueError, match="length and width"):
        ConveyorSpec((480.0, 200.0), -90.0, 0.0)


def test_riders_follow_the_script_and_leave_the_belt_at_its_end_for_good() -> None:
    task = _fast_task()
    belt = task.belt(0)
    assert belt is not None and {r.name for r in belt.riders} == {"ketchup", "butter"}
    with TaskEnv(task, 0) as env:
        assert env.conveyor is not None
        conveyor = env.conveyor
        env.robot.add_control_hook(conveyor.control_hook)
        start = {r.name: _pos(env, r.name) for r in belt.riders}
        env.robot.execute(WaitStep(2.0), CancelToken())
        assert any(conveyor.state(r.name).riding for r in belt.riders)
        for r in belt.riders:
            moved = _pos(env, r.name) - start[r.name]
            along = conveyor.along_mm(r.name, conveyor.last_s) - r.start_mm
            if conveyor.state(r.name).riding:  # straight along the belt (-y), at its speed
                assert moved[1] == pytest.approx(-along, abs=3.0) and abs(moved[0]) < 1.0, (r.name, moved, along)
        first = max(belt.riders, key=lambda r: r.start_mm)
        rest_s = (belt.length_mm - first.start_mm) / belt.speed_mm_s
        env.robot.execute(WaitStep(rest_s + 0.5 - 2.0), CancelToken())
        gone = conveyor.state(first.name)
        assert gone.left_at_s is not None and gone.handed_at_s is None
        assert gone.left_at_s == pytest.approx(rest_s, abs=0.1)
        parked = _pos(env, first.name)
        assert np.linalg.norm(parked[:2] - np.array(PARKING_MM[:2])) < 100.0  # behind the robot, off the table
        env.robot.execute(WaitStep(3.0), CancelToken())
        assert np.linalg.norm(_pos(env, first.name)[:2] - parked[:2]) < 5.0  # it does not come back
        assert conveyor.summary()["riders"][first.name]["left_at_s"] == gone.left_at_s  # type: ignore[index]


def test_the_belt_is_in_the_scene_and_in_what_the_dashboard_draws() -> None:
    task = get_task("conveyor_alphabet_soup_basket")
    with TaskEnv(task, 0) as env:
        sim_ = env.robot._sim  # noqa: SLF001
        m = sim_.model
        belt = m.geom("conveyor_belt").id
        assert m.geom_contype[belt] == 0 and m.geom_conaffinity[belt] == 0  # drawn, not touched
        scene = describe(sim_, (320, 240))
        world = next(b for b in scene.bodies if b.name == "world")
        sizes = [g.size_mm for g in world.geoms]
        assert any(s[0] == pytest.approx(BELT.length_mm / 2) and s[1] == pytest.approx(BELT.width_mm / 2) for s in sizes)
        names = {m.body(b).name for b in moving_bodies(sim_)}
        assert {"alphabet_soup", "tomato_sauce", "butter"} <= names  # the riders' poses are streamed


def test_the_conveyor_tasks_start_their_riders_on_the_belt_and_their_receivers_beside_it() -> None:
    tasks = list_tasks(DYNAMIC_MANIPULATION)
    assert len(tasks) == 5
    for task in tasks:
        for seed in range(5):
            belt = task.belt(seed)
            assert belt is not None
            riders = {r.name: r for r in belt.riders}
            assert task.target in riders and set(task.distractors) <= set(riders)
            for p in task.layout(seed):
                if p.name in riders:
                    assert (p.x_mm, p.y_mm) == pytest.approx(belt.point_mm(riders[p.name].start_mm, riders[p.name].offset_mm),
                                                             abs=0.1)
                else:  # a receiver: on the robot's side of the belt
                    assert p.x_mm < BELT.start_xy_mm[0] - BELT.width_mm / 2, (task.id, seed, p)
        assert task.wall_clock_s == 600.0


def test_a_grasped_rider_is_handed_to_dynamics_and_the_others_ride_on() -> None:
    """The oracle in perception mode picks the alphabet soup off the moving belt (seed 1)."""
    task = get_task("conveyor_alphabet_soup_basket")
    with TaskEnv(task, 1) as env:
        result = env.run_episode()
        assert env.conveyor is not None
        riders = result["conveyor"]["riders"]
        assert riders["alphabet_soup"]["handed_at_s"] is not None
        conveyor: Conveyor = env.conveyor
        belt = task.belt(1)
        assert belt is not None
        still = [r for r in belt.riders if conveyor.state(r.name).riding]
        assert still  # the distractors were not touched
        for r in still:  # where the script put them at the belt's last control period
            expect = belt.point_mm(conveyor.along_mm(r.name, conveyor.last_s), r.offset_mm)
            assert _pos(env, r.name)[:2] == pytest.approx(np.array(expect), abs=3.0)
            assert conveyor.along_mm(r.name, conveyor.last_s) - r.start_mm == pytest.approx(
                belt.speed_mm_s * conveyor.last_s)
        print(result["success"], result["predicate"])


def test_online_tasks_run_on_the_realtime_clock_by_default_and_the_belt_keeps_moving_while_the_model_thinks(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert get_task("conveyor_alphabet_soup_basket").clock == "realtime"
    assert get_task("shift_target_bbq_sauce_tray").clock == "realtime"
    assert get_task("pick_up_the_black_bowl_from_table_center_and_place_it_on_the_plate").clock == "paused"
    assert main(["run", "conveyor_alphabet_soup_basket", "--backend", "oracle", "--oracle-latency-ms", "400",
                 "--wall-budget", "3", "--quiet", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["failure"] == "wall_clock_budget" and summary["clock_lag_s"] is not None, summary
    assert summary["sim_time_s"] >= 0.8 * summary["wall_time_s"]  # physics ran while the oracle "thought"
    prof = summary["sim_profile"]  # where the stepping thread's time went (bench/realtime.py reads it)
    assert prof["physics_n"] > 0 and prof["hooks_n"] == prof["physics_n"] and prof["render_n"] > 0, prof
    assert prof["physics_n"] * 0.05 <= summary["sim_time_s"] + 1e-6
    assert all(prof[f"{k}_s"] > 0.0 for k in ("physics", "hooks", "render")), prof
