"""The paper's tray criterion (appendix F, success criteria) for "in" a receiver: the object's
centre inside the oriented tray region, upward load-bearing support from the tray (its share of the upward force on the object), and
release.
On real scenes with physics settling, and on the predicate's own frame arithmetic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.robot import CancelToken, WaitStep
from sim.robot import SimRobot
from sim.scene import Placement
from sim.tasks.judge import check_placement, simple_goal
from sim.tasks.predicates import SUPPORT_FRACTION, BodyState, RegionBox, in_receiver
from sim.world import WorldSnapshot, set_object_pose

TRAY_XY = (450.0, -120.0)


def _settle(robot: SimRobot, seconds: float = 2.0) -> WorldSnapshot:
    assert robot.execute(WaitStep(seconds), CancelToken()).status == "completed"
    return robot.snapshot()


def test_the_support_reading_is_the_weight_for_a_thing_at_rest_on_the_table() -> None:
    with SimRobot([Placement("ketchup", "ketchup", 450.0, 100.0)], publish_hz=0.0) as robot:
        snap = _settle(robot, 1.0)
    k = snap.obj("ketchup")
    assert k.weight_n > 0.5
    assert k.support_n.get("table", 0.0) == pytest.approx(k.weight_n, rel=0.05), k.support_n


def test_a_box_stacked_on_another_in_the_tray_is_not_in_it_until_the_tray_bears_it() -> None:
    """Both centres lie inside the tray's region; the top box is borne by the box under it, not by
    the tray: it is not "in" the tray. Moved beside the other box onto the tray's floor, it is."""
    scene = [Placement("wooden_tray", "tray", *TRAY_XY), Placement("cream_cheese", "cheese", 300.0, 60.0),
             Placement("butter", "butter", 300.0, 150.0)]
    with SimRobot(scene, publish_hz=0.0) as robot:
        floor = robot.snapshot().obj("tray").position_mm[2] + robot.snapshot().obj("tray").floor_top_mm
        robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "cheese", TRAY_XY[0], TRAY_XY[1], floor + 1.0, 0.0))
        snap = _settle(robot, 1.0)
        top = snap.obj("cheese").position_mm[2] + 2 * snap.obj("cheese").half_extents_mm[2]
        robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "butter", TRAY_XY[0], TRAY_XY[1], top + 1.0, 0.0))
        snap = _settle(robot)
        butter = snap.obj("butter")
        assert "cheese" in butter.contacts and "tray" not in butter.contacts, butter.contacts
        stacked = check_placement(snap, simple_goal("butter", "tray", "in", snap))
        assert not stacked.inside and not stacked.success
        assert "centre not inside" not in stacked.explain()  # inside the region: only the support is missing
        assert "the tray gives 0% of what holds it up" in stacked.explain(), stacked.explain()
        cheese = check_placement(snap, simple_goal("cheese", "tray", "in", snap))
        assert cheese.success, cheese.explain()  # the box underneath is borne by the tray (and the butter)

        robot.run_on_sim_thread(lambda sim: set_object_pose(sim, "butter", TRAY_XY[0] + 80.0, TRAY_XY[1], floor + 1.0, 0.0))
        snap = _settle(robot)
        beside = check_placement(snap, simple_goal("butter", "tray", "in", snap))
        assert beside.success, beside.explain()
        assert "borne by the tray" in beside.explain()


def _turned_tray(yaw_deg: float) -> RegionBox:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    rot = ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))
    return RegionBox("the inside of the tray", (450.0, 0.0, 45.0), rot, (131.0, 76.0, 36.0), owner="tray")


def _box_at(x: float, y: float, borne_share: float) -> BodyState:
    """Held up by the tray's share of the upward force and the table's (lying across the wall)."""
    return BodyState((x, y, 20.0), half_height_mm=9.0, support_n={"tray": 2.0 * borne_share, "table": 2.0 * (1 - borne_share)},
                     weight_n=2.0)


def test_the_region_is_oriented_a_point_in_its_world_box_but_off_its_turned_footprint_is_outside() -> None:
    tray = _turned_tray(45.0)
    corner = np.array([450.0 + 140.0, 140.0, 29.0])  # inside the turned box's world-axis extent (|R| @ half)
    assert tray.contains(corner) and not tray.contains_oriented(corner)
    outside = in_receiver(_box_at(corner[0], corner[1], 1.0), tray)
    assert not outside.inside and "centre not inside" in outside.explain()
    along = 0.7 * 131.0  # along the turned tray's long axis: inside
    x, y = 450.0 + along * math.cos(math.radians(45.0)), along * math.sin(math.radians(45.0))
    assert in_receiver(_box_at(x, y, 1.0), tray).success


def test_the_tray_must_bear_at_least_the_stated_share_of_the_weight() -> None:
    tray = _turned_tray(0.0)
    assert in_receiver(_box_at(450.0, 0.0, SUPPORT_FRACTION + 0.05), tray).success
    short = in_receiver(_box_at(450.0, 0.0, SUPPORT_FRACTION - 0.05), tray)
    assert not short.success and "gives 45% of what holds it up (needs 50%)" in short.explain(), short.explain()
    # the share is of the force holding it up, not of its weight: settling, the force swings around
    # the weight, and a box the tray alone holds up is borne by it
    settling = BodyState((450.0, 0.0, 20.0), half_height_mm=9.0, support_n={"tray": 0.8}, weight_n=2.0)
    assert in_receiver(settling, tray).success
    in_the_air = BodyState((450.0, 0.0, 20.0), half_height_mm=9.0, support_n={}, weight_n=2.0)
    assert not in_receiver(in_the_air, tray).inside
    held = BodyState((450.0, 0.0, 20.0), half_height_mm=9.0, touching_gripper=True, support_n={"tray": 2.0}, weight_n=2.0)
    assert not in_receiver(held, tray).success and not in_receiver(held, tray).released
