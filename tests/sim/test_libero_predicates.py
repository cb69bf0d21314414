"""LIBERO's meaning of In and On on real scenes, real poses (sim.world.set_object_pose) and physics
settling: In(a, tray) is a's bounding-box centre inside the tray's contain region, so a bottle lying
across the tray's wall is not in it; On(a, plate) needs contact and centres within 30 mm, so a mug
97 mm from the plate's centre is not on it."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import mujoco
import numpy as np
import pytest

from harness.robot import CancelToken, WaitStep
from sim.armsim import ArmSim
from sim.robot import SimRobot
from sim.scene import Placement, footprint_gap_mm
from sim.tasks.judge import check_placement, simple_goal
from sim.tasks.predicates import ONTOP_XY_MM
from sim.world import WorldSnapshot, set_object_pose

TRAY_XY = (450.0, -150.0)
PLATE_XY = (450.0, 100.0)


@pytest.fixture()
def robot() -> Iterator[SimRobot]:
    r = SimRobot([Placement("wooden_tray", "tray", *TRAY_XY), Placement("plate", "plate", *PLATE_XY),
                  Placement("ketchup", "ketchup", 640.0, -20.0), Placement("red_coffee_mug", "mug", 300.0, 90.0)],
                 publish_hz=0.0)
    yield r
    r.close()


def _lay(name: str, x: float, y: float, z: float, axis: int, deg: float) -> Callable[[ArmSim], None]:
    """Teleport `name` to (x, y, z) turned `deg` about the world x (axis 1) or y (axis 2) axis."""

    def pose(sim: ArmSim) -> None:
        set_object_pose(sim, name, x, y, z, 0.0)
        item = sim.scene.item(name)
        half = math.radians(deg) / 2
        quat = [math.cos(half), 0.0, 0.0, 0.0]
        quat[axis] = math.sin(half)
        sim.data.qpos[item.qpos_adr + 3:item.qpos_adr + 7] = quat
        mujoco.mj_forward(sim.model, sim.data)

    return pose


def _settle(robot: SimRobot, seconds: float = 2.5) -> WorldSnapshot:
    assert robot.execute(WaitStep(seconds), CancelToken()).status == "completed"
    return robot.snapshot()


def _inside_xy(snap: WorldSnapshot, region: str, point: np.ndarray) -> bool:
    box = snap.regions[region]
    ext = np.abs(np.asarray(box.rotation)) @ np.asarray(box.half_mm)
    return bool(np.all(np.abs(point[:2] - np.asarray(box.center_mm)[:2]) < ext[:2]))


def test_a_bottle_lying_across_the_tray_wall_is_not_in_the_tray(robot: SimRobot) -> None:
    # lying along +y, its bottom end 30 mm inside the tray's +y wall side, dropped onto the wall top
    robot.run_on_sim_thread(_lay("ketchup", TRAY_XY[0], TRAY_XY[1] + 30.0, 110.0, 1, -90.0))
    snap = _settle(robot)
    bottle = snap.obj("ketchup")
    assert {"tray", "table"} <= bottle.contacts, bottle.contacts  # across the wall: on the tray and the table
    assert not bottle.upright and not bottle.touching_robot
    assert "tray_contain_region" in snap.regions
    # one end (the body's origin) lies over the tray's inside; its middle is beyond the wall
    assert _inside_xy(snap, "tray_contain_region", np.asarray(bottle.position_mm))
    assert not _inside_xy(snap, "tray_contain_region", bottle.body().center_mm)
    check = check_placement(snap, simple_goal("ketchup", "tray", "in", snap))
    assert not check.inside and not check.success, check.explain()
    assert "centre not inside tray_contain_region" in check.explain()
    assert math.dist(snap.obj("tray").position_mm[:2], TRAY_XY) < 5.0  # the tray was not knocked aside


def test_a_bottle_lying_inside_the_tray_is_in_it(robot: SimRobot) -> None:
    """The control: the same bottle lying along the tray, within its walls, on its floor."""
    robot.run_on_sim_thread(_lay("ketchup", TRAY_XY[0] - 72.8, TRAY_XY[1], 42.0, 2, 90.0))
    snap = _settle(robot)
    bottle = snap.obj("ketchup")
    assert not bottle.upright and bottle.contacts == frozenset({"tray"})
    check = check_placement(snap, simple_goal("ketchup", "tray", "in", snap))
    assert check.success, check.explain()


def test_a_mug_97_mm_from_the_plate_centre_is_not_on_the_plate(robot: SimRobot) -> None:
    # beside the plate on the +x side, its handle turned towards the plate and reaching over its rim
    robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "mug", PLATE_XY[0] + 97.0, PLATE_XY[1], None, 180.0))
    snap = _settle(robot)
    mug, plate = snap.obj("mug"), snap.obj("plate")
    assert mug.upright and mug.at_rest and not mug.touching_robot
    distance = math.dist(mug.body().center_mm[:2], plate.body().center_mm[:2])
    assert distance == pytest.approx(97.0, abs=2.0)
    # the mug's footprint reaches over the plate's: a footprint test would call it "on"
    here = Placement("red_coffee_mug", "mug", mug.position_mm[0], mug.position_mm[1], mug.yaw_deg)
    assert footprint_gap_mm(here, Placement("plate", "plate", plate.position_mm[0], plate.position_mm[1])) < 0.0
    check = check_placement(snap, simple_goal("mug", "plate", "on", snap))
    assert distance > ONTOP_XY_MM and not check.inside and not check.success, check.explain()
    assert "centres 97 mm apart" in check.explain()


def test_a_mug_centred_on_the_plate_is_on_it(robot: SimRobot) -> None:
    """The control: set down on the plate's middle, released, at rest."""
    robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "mug", PLATE_XY[0], PLATE_XY[1], 20.0, 180.0))
    snap = _settle(robot)
    mug = snap.obj("mug")
    assert mug.upright and mug.contacts == frozenset({"plate"})
    check = check_placement(snap, simple_goal("mug", "plate", "on", snap))
    assert check.success, check.explain()
    assert math.dist(mug.body().center_mm[:2], snap.obj("plate").body().center_mm[:2]) < ONTOP_XY_MM


def test_in_a_bowl_without_a_libero_region_needs_the_centre_inside_and_the_bowl_bearing_it() -> None:
    """The black bowl has no LIBERO region: "in" it is the centre inside its inner region (floor to
    rim) and the bowl bearing its weight. Held there in the air by a pose, the box is not in it;
    let go, it settles on the bowl's floor and is."""
    with SimRobot([Placement("black_bowl", "bowl", 450.0, 150.0), Placement("cream_cheese", "cheese", 450.0, -100.0)],
                  publish_hz=0.0) as robot:
        snap = robot.snapshot()
        assert not any(r.startswith("bowl_") for r in snap.regions)  # judged by the catalog's inner region
        bowl = snap.obj("bowl")
        floor = bowl.position_mm[2] + bowl.floor_top_mm
        robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "cheese", 450.0, 150.0, floor + 37.0, 0.0))
        hovering = robot.snapshot()
        assert "bowl" not in hovering.obj("cheese").contacts
        check = check_placement(hovering, simple_goal("cheese", "bowl", "in", hovering))
        assert not check.inside and "the bowl gives 0% of what holds it up" in check.explain(), check.explain()
        assert "centre not inside" not in check.explain()  # its centre is inside: only the support is missing
        snap = _settle(robot, 1.5)
        assert "bowl" in snap.obj("cheese").contacts
        check = check_placement(snap, simple_goal("cheese", "bowl", "in", snap))
        assert check.success, check.explain()
