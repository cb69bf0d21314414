"""Triangulation on simulator renders: labelled boxes from the two fixed cameras -> base frame.

Boxes come from the oracle Locator (segmentation renders); the estimate must be within 10 mm
of the object's true bounding-box centre for every object both scene cameras see unoccluded.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from harness.grounding import locate, pixel_ray, projection_matrix
from harness.state import CameraModel
from sim.oracle.roles import locate_boxes
from sim.robot import SimRobot
from sim.tasks import list_tasks
from sim.world import ObjectState

FIXED = ["front", "side"]


def bbox_centre_mm(o: ObjectState) -> np.ndarray:
    """The centre of the item's bounding box: its origin is the middle of its footprint, so half
    its catalog height up its own z axis (what the predicates call its centre)."""
    return o.body().center_mm


def _overlap(a: list[float], b: list[float], pad_px: float = 1.0) -> bool:
    """Whether two boxes overlap or abut (within `pad_px`): an object in front hides what its box
    touches (a milk carton's box ending where the butter's visible part begins)."""
    return not (a[2] + pad_px <= b[0] or b[2] + pad_px <= a[0] or a[3] + pad_px <= b[1] or b[3] + pad_px <= a[1])


def test_triangulated_objects_are_within_10_mm() -> None:
    checked = 0
    for task, seed in itertools.product(list_tasks("pick_place"), range(4)):  # LIBERO objects hide each other more
        with SimRobot(task.layout(seed)) as robot:
            obs = robot.observe()
            cams = {n: f.camera for n, f in obs.frames.items()}
            snap = robot.snapshot()
            boxes = {n: {d["camera"]: d["box"] for d in locate_boxes(robot.segmentation, n, FIXED)["detections"]}
                     for n in snap.objects}
            for name, o in snap.objects.items():
                if o.kind != "object" or len(boxes[name]) < 2:
                    continue
                occluded = any(_overlap(boxes[name][c], boxes[m][c]) for m in snap.objects if m != name
                               for c in FIXED if c in boxes[m])
                if occluded:
                    continue
                est = locate(name, {c: tuple(b) for c, b in boxes[name].items()}, cams)  # type: ignore[misc]
                assert est is not None and est.method == "triangulated"
                error = math.dist(est.position_mm, bbox_centre_mm(o))
                assert error < 10.0, f"{task.id} seed {seed} {name}: {error:.1f} mm"
                assert est.uncertainty_mm > 0 and len(est.rays) == 2
                checked += 1
    assert checked >= 20, f"only {checked} unoccluded objects to check"


def test_pixel_rays_and_projection_agree() -> None:
    pose = np.eye(4)
    pose[:3, :3] = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]]).T  # looking along +x
    pose[:3, 3] = [0, 0, 500]
    cam = CameraModel("c", 320, 240, 300.0, 300.0, 160.0, 120.0, pose)
    origin, d = pixel_ray(cam, 200.0, 90.0)
    point = origin + 800.0 * d
    p = projection_matrix(cam) @ np.append(point, 1.0)
    assert (p[0] / p[2], p[1] / p[2]) == pytest.approx((200.0, 90.0))


def test_depth_only_estimate_and_tool_offset_words() -> None:
    with SimRobot([("cream_cheese", "cream_cheese", 450.0, -100.0, 0.0)], depth=True) as robot:
        obs = robot.observe()
        box = locate_boxes(robot.segmentation, "cream_cheese", ["front"])["detections"][0]["box"]
        est = locate("cream_cheese", {"front": tuple(box)}, {"front": obs.frames["front"].camera},  # type: ignore[dict-item]
                     {"front": obs.frames["front"]})
        assert est is not None and est.method == "depth"
        # Depth gives a point on the visible surface: inside the box's extent (75 x 50 x 35 mm), grown by 3 mm.
        x, y, z = est.position_mm
        assert abs(x - 450.0) <= 40.5 and abs(y + 100.0) <= 28.0 and -3.0 <= z <= 38.0
        words = est.describe(obs.state.tool_pos_mm)
        assert "mm right" in words and "mm down" in words and "forward" not in words.split("tool:")[1]


def test_a_wrist_view_that_sees_the_target_refines_the_estimate() -> None:
    """Objects seen by both fixed cameras and the wrist: the estimate uses all three views, and
    over the sample it is no worse than the fixed pair alone (median and worst case)."""
    fixed_err, wrist_err = [], []
    for task, seed in itertools.product(list_tasks("pick_place")[:4], range(2)):
        with SimRobot(task.layout(seed)) as robot:
            obs = robot.observe()
            cams = {n: f.camera for n, f in obs.frames.items()}
            for name, o in robot.snapshot().objects.items():
                if o.kind != "object":
                    continue
                found = locate_boxes(robot.segmentation, name, list(cams))["detections"]
                boxes = {d["camera"]: tuple(d["box"]) for d in found}
                fixed = {c: b for c, b in boxes.items() if cams[c].mounted == "fixed"}
                if len(fixed) < 2 or "wrist" not in boxes:
                    continue
                pair = locate(name, fixed, cams)  # type: ignore[arg-type]
                three = locate(name, boxes, cams)  # type: ignore[arg-type]
                assert pair is not None and three is not None and three.method == "triangulated+wrist"
                assert len(three.rays) == 3
                truth = bbox_centre_mm(o)
                fixed_err.append(math.dist(pair.position_mm, truth))
                wrist_err.append(math.dist(three.position_mm, truth))
    assert len(wrist_err) >= 8, f"only {len(wrist_err)} objects in all three views"
    assert float(np.median(wrist_err)) <= float(np.median(fixed_err)) + 0.5
    assert max(wrist_err) <= max(fixed_err) + 0.5


def test_a_view_cut_by_an_occluder_is_set_aside(monkeypatch: pytest.MonkeyPatch) -> None:
    """libero_goal seed 0: the wine bottle hides all but a 13 x 5 px sliver of the bowl from the
    side camera. Averaged in, that box's centre put the estimate ~35 mm off (the rim grasp
    missed on every attempt); the side view now stands out against the two that agree and is
    set aside, and the estimate lands within 12 mm of the bowl's centre."""
    from sim.cameras import IMAGE_SIZE_ENV
    from sim.env import LIBERO_CAMERAS, TaskEnv
    from sim.tasks import get_task

    monkeypatch.setenv(IMAGE_SIZE_ENV, "640x480")  # the default size: at the tests' 320 x 240 the sliver vanishes
    fixed = [c for c in LIBERO_CAMERAS if c != "wrist"]
    with TaskEnv(get_task("put_the_bowl_on_the_plate"), seed=0) as env:
        robot = env.robot
        obs = robot.observe()
        cams = {n: f.camera for n, f in obs.frames.items() if n in fixed}
        truth = bbox_centre_mm(robot.snapshot().objects["akita_black_bowl_1"])
        boxes = {d["camera"]: tuple(d["box"]) for d in locate_boxes(robot.segmentation, "akita_black_bowl_1", fixed)["detections"]}
    assert set(boxes) == set(fixed)
    all_views = np.mean([np.asarray(p) for p in
                         [locate("bowl", {a: boxes[a], b: boxes[b]}, cams).position_mm  # type: ignore[union-attr,index]
                          for a, b in itertools.combinations(fixed, 2)]], axis=0)
    assert math.dist(all_views, truth) > 20.0  # what averaging every view gave
    est = locate("bowl", boxes, cams)  # type: ignore[arg-type]
    assert est is not None and est.method == "triangulated-side" and "side" not in est.views
    assert math.dist(est.position_mm, truth) < 12.0, (est.position_mm, truth)
    # three views that agree keep all three
    agreeing = {c: b for c, b in boxes.items() if c != "side"}
    assert locate("bowl", agreeing, cams).method == "triangulated"  # type: ignore[arg-type,union-attr]


def test_a_whole_view_is_not_set_aside_when_two_others_agree_on_a_wrong_point(monkeypatch: pytest.MonkeyPatch) -> None:
    """libero_spatial's bowl on the ramekin, seed 2: the plate, a large flat disk, seen whole by all
    three fixed cameras. The front and agentview box centres agree with each other on a point
    49 mm above the table and 50 mm off the plate's centre; the side view disagrees with them
    because it is right. Setting it aside placed the bowl 37 mm off the plate on 7 of 10 seeds;
    only a box cut to a sliver (test above) is set aside now."""
    from sim.cameras import IMAGE_SIZE_ENV
    from sim.env import LIBERO_CAMERAS, TaskEnv
    from sim.tasks import get_task

    monkeypatch.setenv(IMAGE_SIZE_ENV, "640x480")
    fixed = [c for c in LIBERO_CAMERAS if c != "wrist"]
    with TaskEnv(get_task("pick_up_the_black_bowl_on_the_ramekin_and_place_it_on_the_plate"), seed=2) as env:
        robot = env.robot
        obs = robot.observe()
        cams = {n: f.camera for n, f in obs.frames.items() if n in fixed}
        truth = bbox_centre_mm(robot.snapshot().objects["plate_1"])
        boxes = {d["camera"]: tuple(d["box"]) for d in locate_boxes(robot.segmentation, "plate_1", fixed)["detections"]}
    assert set(boxes) == set(fixed)
    without_side = locate("plate", {c: b for c, b in boxes.items() if c != "side"}, cams)  # type: ignore[arg-type]
    assert without_side is not None and math.dist(without_side.position_mm[:2], truth[:2]) > 40.0
    est = locate("plate", boxes, cams)  # type: ignore[arg-type]
    assert est is not None and est.method == "triangulated" and "side" in est.views
    assert math.dist(est.position_mm[:2], truth[:2]) < 25.0, (est.position_mm, truth)
