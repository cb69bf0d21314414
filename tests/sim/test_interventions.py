"""Interventions on a real SimRobot driven by direct steps: triggers, displacements, limits, seeds."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from harness.robot import CancelToken, GripperStep, TranslateStep
from sim.robot import SimRobot
from sim.scene import Placement
from sim.tasks import get_task
from sim.tasks.interventions import (
    BASE_KEEPOUT_MM,
    REACH_X_MM,
    REACH_Y_MM,
    DisplaceObject,
    InterventionSpec,
    InterventionTracker,
    ReplaceInstruction,
    displace,
    gripper_near,
    make_tracker,
    transport,
)
from sim.tasks.layout import footprint_radius_mm
from sim.world import WorldSnapshot

SCENE = [Placement("bbq_sauce", "bbq_sauce", 420, -170, 0), Placement("cream_cheese", "cream_cheese", 450, -20, 0),
         Placement("wooden_tray", "wooden_tray", 430, 200, 0)]


@pytest.fixture()
def robot() -> Iterator[SimRobot]:
    r = SimRobot(SCENE, publish_hz=0.0)
    yield r
    r.close()


def go(robot: SimRobot, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0, speed: float = 200.0) -> None:
    out = robot.execute(TranslateStep((dx, dy, dz), speed), CancelToken())
    assert out.status == "completed", out


def go_to(robot: SimRobot, x: float, y: float, z: float, speed: float = 200.0) -> None:
    tx, ty, tz = robot.state().tool_pos_mm
    go(robot, x - tx, y - ty, z - tz, speed)


def pick(robot: SimRobot, name: str, lift_mm: float = 80.0) -> None:
    snap = robot.snapshot()
    o = snap.obj(name)
    top = o.position_mm[2] + 2 * o.half_extents_mm[2]
    go_to(robot, o.position_mm[0], o.position_mm[1], top + 40.0)
    assert robot.execute(GripperStep(86.0), CancelToken()).status == "completed"
    grasp_z = max(top - 43.0, o.position_mm[2] + o.half_extents_mm[2] - 13.0, 9.0)  # as the oracle grasps
    go_to(robot, o.position_mm[0], o.position_mm[1], grasp_z)
    out = robot.execute(GripperStep(0.0), CancelToken())
    assert out.status == "completed" and out.holding, out
    go(robot, dz=lift_mm)


def top_mm(snap: WorldSnapshot, name: str) -> float:
    o = snap.obj(name)
    return o.position_mm[2] + 2 * o.half_extents_mm[2]


NEAR_MM = 60.0  # a tool height this far above an object's top is inside gripper_near's 80 mm


def assert_valid_spot(snap: WorldSnapshot, name: str, old_xy: tuple[float, float],
                      tcp_xy: tuple[float, float] | None = None) -> None:
    """`tcp_xy`: where the tool was when the displacement fired (default: now)."""
    o = snap.obj(name)
    x, y = o.position_mm[0], o.position_mm[1]
    assert REACH_X_MM[0] <= x <= REACH_X_MM[1] and REACH_Y_MM[0] <= y <= REACH_Y_MM[1]
    assert math.dist((x, y), old_xy) >= 120.0
    r = footprint_radius_mm(o.catalog)
    assert math.hypot(x, y) - r >= BASE_KEEPOUT_MM
    assert math.dist((x, y), tcp_xy or snap.tcp_pos_mm[:2]) >= r + 60.0  # never under the gripper
    for other in snap.objects.values():
        if other.name != name and other.name != snap.holding:
            assert math.dist((x, y), other.position_mm[:2]) >= r + footprint_radius_mm(other.catalog), other.name


def test_gripper_near_displaces_the_target_up_to_its_count(robot: SimRobot) -> None:
    tracker = InterventionTracker([InterventionSpec(gripper_near("bbq_sauce"), displace("bbq_sauce"), 2)], seed=3)
    robot.add_control_hook(tracker.control_hook)
    old = robot.snapshot().obj("bbq_sauce").position_mm
    top = top_mm(robot.snapshot(), "bbq_sauce")
    go_to(robot, old[0], old[1], 300.0)  # right above it, but high (its top is at 107 mm): not yet
    assert tracker.counts == (0,)
    go(robot, dz=top + NEAR_MM - 300.0)  # within 80 mm of its top: fires during the descent
    fired = tracker.drain()
    assert len(fired) == 1 and tracker.counts == (1,) and tracker.triggered
    eff = fired[0].effect
    assert isinstance(eff, DisplaceObject) and eff.name == "bbq_sauce" and fired[0].count == 1
    snap = robot.snapshot()
    now = snap.obj("bbq_sauce")
    assert now.position_mm[:2] == pytest.approx((eff.x_mm, eff.y_mm), abs=1.5) and now.upright
    assert now.yaw_deg == pytest.approx(eff.yaw_deg, abs=1.0)
    assert_valid_spot(snap, "bbq_sauce", (old[0], old[1]), fired[0].tcp_mm[:2])
    assert tracker.drain() == []
    # a second approach, at the new spot, displaces it again; the third does not (count 2)
    for n in (2, 2):
        o = robot.snapshot().obj("bbq_sauce").position_mm
        go_to(robot, o[0], o[1], top + NEAR_MM)
        assert tracker.counts == (n,)
    assert len(tracker.history) == 2 and tracker.drain()[0].count == 2
    final = robot.snapshot()
    assert math.dist(final.obj("bbq_sauce").position_mm[:2], final.tcp_pos_mm[:2]) < 5.0  # stayed put this time


def test_gripper_near_does_not_fire_while_touching_or_after_a_grasp(robot: SimRobot) -> None:
    tracker = InterventionTracker([InterventionSpec(gripper_near("cream_cheese"), displace("cream_cheese"), 3)], seed=0)
    o = robot.snapshot().obj("cream_cheese").position_mm
    go_to(robot, o[0], o[1], 150.0)
    assert robot.execute(GripperStep(86.0), CancelToken()).status == "completed"
    go(robot, dz=9.0 - 150.0)
    assert robot.execute(GripperStep(0.0), CancelToken()).holding
    robot.add_control_hook(tracker.control_hook)  # armed now, with the box between the fingers
    go(robot, dz=5.0)
    assert tracker.counts == (0,)  # touching it: never
    go(robot, dz=60.0)  # lifted: grasped once
    go(robot, dz=-60.0)
    assert robot.execute(GripperStep(86.0), CancelToken()).status == "completed"
    go(robot, dz=150.0)
    go(robot, dz=-120.0)  # a new approach after the grasp: still nothing
    assert tracker.counts == (0,) and not tracker.triggered


def test_transport_displaces_the_receiver_away_from_the_gripper(robot: SimRobot) -> None:
    spec = InterventionSpec(transport("cream_cheese", toward="wooden_tray"), displace("wooden_tray"), 1)
    tracker = InterventionTracker([spec], seed=5)
    robot.add_control_hook(tracker.control_hook)
    tray0 = robot.snapshot().obj("wooden_tray").position_mm
    pick(robot, "cream_cheese")  # lifted 80 mm above the table: transport, but no approach yet
    assert tracker.counts == (0,)
    go(robot, dy=120.0)  # toward the tray (180 mm away): fires after 30% of the way
    fired = tracker.drain()
    assert len(fired) == 1 and isinstance(fired[0].effect, DisplaceObject) and fired[0].effect.name == "wooden_tray"
    assert fired[0].effect.yaw_deg is None  # receivers keep their yaw
    snap = robot.snapshot()
    assert snap.holding == "cream_cheese"
    tcp = fired[0].tcp_mm[:2]
    assert_valid_spot(snap, "wooden_tray", (tray0[0], tray0[1]), tcp)
    r = footprint_radius_mm("wooden_tray") + footprint_radius_mm("cream_cheese")
    assert math.dist(snap.obj("wooden_tray").position_mm[:2], tcp) >= r  # clear of the held box
    tray = snap.obj("wooden_tray").position_mm
    go_to(robot, tray[0], tray[1], robot.state().tool_pos_mm[2])  # carried all the way: count 1 is the limit
    assert tracker.counts == (1,)


def test_transport_receiver_fires_again_only_after_a_new_approach(robot: SimRobot) -> None:
    tracker = InterventionTracker([InterventionSpec(transport("cream_cheese", toward="wooden_tray"),
                                                    displace("wooden_tray"), 3)], seed=1)
    robot.add_control_hook(tracker.control_hook)
    pick(robot, "cream_cheese")
    go(robot, dy=120.0)
    assert tracker.counts == (1,)
    go(robot, dz=10.0)  # moving without approaching the new spot: nothing
    assert tracker.counts == (1,)
    for n in (2, 3, 3):
        snap = robot.snapshot()
        tray, tcp = snap.obj("wooden_tray").position_mm, snap.tcp_pos_mm
        go(robot, 0.6 * (tray[0] - tcp[0]), 0.6 * (tray[1] - tcp[1]), 0.0)
        assert tracker.counts == (n,)
    assert [f.count for f in tracker.history] == [1, 2, 3]


def test_transport_without_toward_fires_once_per_lift(robot: SimRobot) -> None:
    tracker = InterventionTracker([InterventionSpec(transport("cream_cheese"), displace("bbq_sauce"), 2)], seed=0)
    robot.add_control_hook(tracker.control_hook)
    pick(robot, "cream_cheese", lift_mm=30.0)  # bottom ~30 mm up: below the 40 mm threshold
    assert tracker.counts == (0,)
    go(robot, dz=30.0)
    assert tracker.counts == (1,)
    go(robot, dy=50.0)
    assert tracker.counts == (1,)  # the same transport phase


def test_the_same_seed_gives_the_same_displacement() -> None:
    task = get_task("shift_target_bbq_sauce_tray")
    spots = []
    for seed in (7, 7, 8):
        with SimRobot(task.layout(0), publish_hz=0.0) as r:
            tracker = make_tracker(task, seed)
            r.add_control_hook(tracker.control_hook)
            o = r.snapshot().obj("bbq_sauce").position_mm
            go_to(r, o[0], o[1], top_mm(r.snapshot(), "bbq_sauce") + NEAR_MM)
            (fired,) = tracker.drain()
            assert isinstance(fired.effect, DisplaceObject)
            spots.append((fired.effect.x_mm, fired.effect.y_mm, fired.effect.yaw_deg, fired.t_sim))
            assert_valid_spot(r.snapshot(), "bbq_sauce", (o[0], o[1]), fired.tcp_mm[:2])
    assert spots[0] == spots[1] and spots[0][:2] != spots[2][:2]


@pytest.mark.parametrize("task_id", ["prompt_ketchup_basket_to_tray", "prompt_ketchup_tray_to_plate"])
def test_prompt_shift_replaces_the_instruction_once_during_transport(task_id: str) -> None:
    task = get_task(task_id)
    with SimRobot(task.layout(0), publish_hz=0.0) as r:
        seen: list[object] = []
        tracker = make_tracker(task, 0, on_fire=seen.append)
        r.add_control_hook(tracker.control_hook)
        before = r.snapshot()
        # carried above the receiver's rim: a free-body basket (142 mm) would be pushed by a lower carry
        pick(r, task.target, lift_mm=top_mm(before, task.receiver) + 30.0)
        assert tracker.counts == (0,)
        snap = r.snapshot()
        rec, tcp = snap.obj(task.receiver).position_mm, snap.tcp_pos_mm
        go(r, 0.8 * (rec[0] - tcp[0]), 0.8 * (rec[1] - tcp[1]), 0.0)
        (fired,) = tracker.drain()
        eff = fired.effect
        assert isinstance(eff, ReplaceInstruction) and eff.target == task.target and eff.receiver != task.receiver
        assert eff.instruction.startswith("Change of plan") and seen == [fired]
        go(r, dz=-20.0)
        go(r, dz=20.0)
        assert tracker.drain() == [] and tracker.counts == (1,)
        after = r.snapshot()  # the scene is kept: nothing was moved by the tracker
        for name in (task.receiver, eff.receiver):
            assert after.obj(name).position_mm == pytest.approx(before.obj(name).position_mm, abs=0.5)


def test_prompt_shift_of_the_target_fires_in_the_pre_grasp_approach() -> None:
    task = get_task("prompt_bbq_sauce_to_pudding")
    with SimRobot(task.layout(2), publish_hz=0.0) as r:
        tracker = make_tracker(task, 2)
        r.add_control_hook(tracker.control_hook)
        o = r.snapshot().obj("bbq_sauce").position_mm
        go_to(r, o[0], o[1], top_mm(r.snapshot(), "bbq_sauce") + NEAR_MM)
        effects = [f.effect for f in tracker.drain()]
        assert effects == [task.interventions[0].action]
        assert isinstance(effects[0], ReplaceInstruction) and effects[0].target == "chocolate_pudding"
        assert r.snapshot().obj("bbq_sauce").position_mm[:2] == pytest.approx(o[:2], abs=1.0)


def test_poll_returns_what_fired(robot: SimRobot) -> None:
    tracker = InterventionTracker([InterventionSpec(gripper_near("cream_cheese"), displace("cream_cheese"))], seed=0)
    o = robot.snapshot().obj("cream_cheese").position_mm
    go_to(robot, o[0], o[1], top_mm(robot.snapshot(), "cream_cheese") + NEAR_MM)
    first = robot.run_on_sim_thread(tracker.poll)
    assert len(first) == 1 and isinstance(first[0], DisplaceObject)
    assert robot.run_on_sim_thread(tracker.poll) == []
    summary = tracker.summary()
    assert summary["triggered"] is True and len(summary["fired"]) == 1  # type: ignore[arg-type]
