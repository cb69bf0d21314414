"""Grounding inside the loop, on FakeRobot: fresh offsets every cycle, boxes matched by label,
a disagreement figure that means something with two views, re-location after an alert."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from harness.config import EpisodeConfig
from harness.episode import Episode
from harness.grounding import Box, label_matches, locate, projection_matrix
from harness.roles.inputs import ExecutorInput
from harness.state import CameraModel, Vec3
from harness.testing import FakeRobot, ScriptedVLM, quiet_monitor
from harness.vlm.protocol import VLMRequest

MUG: Vec3 = (450.0, 80.0, 40.0)
PLATE: Vec3 = (420.0, -120.0, 10.0)


def _camera(name: str, eye: Vec3, size: tuple[int, int] = (320, 240)) -> CameraModel:
    """A pinhole camera at `eye` looking at the workspace centre (OpenCV optical frame)."""
    target = np.array([430.0, 0.0, 20.0])
    z = target - np.asarray(eye)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, z])
    pose[:3, 3] = eye
    w, h = size
    return CameraModel(name, w, h, 300.0, 300.0, w / 2, h / 2, pose, "fixed")


FRONT = _camera("front", (1100.0, 0.0, 500.0))
SIDE = _camera("side", (450.0, 700.0, 500.0))


def box_of(cam: CameraModel, p: Vec3, half_px: float = 8.0, shift_px: float = 0.0) -> Box:
    h = projection_matrix(cam) @ np.append(np.asarray(p), 1.0)
    u, v = h[0] / h[2] + shift_px, h[1] / h[2]
    return (u - half_px, v - half_px, u + half_px, v + half_px)


def _detections(objects: dict[str, Vec3]) -> dict[str, Any]:
    return {"detections": [{"camera": c.name, "label": label, "box": list(box_of(c, p))}
                           for label, p in objects.items() for c in (FRONT, SIDE)]}


def _script(executor: Any, locator: Any, **roles: Any) -> ScriptedVLM:
    return ScriptedVLM({
        "planner": [{"subgoals": [{"description": "reach the mug", "target": "mug", "success_criterion": "above it"}]}],
        "executor": executor,
        "locator": locator,
        "verifier": lambda r: {"success": True, "reason": "ok"},
        "motion_supervisor": quiet_monitor, "scene_monitor": quiet_monitor,
        "memory": lambda r: {"note": "noted"},
    } | roles)


def _inputs(vlm: ScriptedVLM) -> list[ExecutorInput]:
    out = []
    for r in vlm.requests("executor"):
        assert isinstance(r.inputs, ExecutorInput)
        out.append(r.inputs)
    return out


def test_label_matching() -> None:
    assert label_matches("mug", "the mug")
    assert label_matches("cream_cheese", "cream cheese box")
    assert label_matches("black bowl", "bowl, black")
    assert not label_matches("mug", "plate")
    assert not label_matches("mug", "")


def test_target_offsets_follow_the_measured_tool_every_cycle() -> None:
    """The Locator runs once; the offset told to the Executor changes as the tool moves."""
    moves = [{"type": "move", "direction": "left", "distance_mm": 40}]

    def executor(request: VLMRequest[Any]) -> dict[str, Any]:
        done = isinstance(request.inputs, ExecutorInput) and len(request.inputs.history) >= 2
        return {"assessment": "approaching", "done": done, "command": {"actions": moves}}

    robot = FakeRobot(cameras=[FRONT, SIDE])
    vlm = _script(executor, lambda r: _detections({"mug": MUG}))
    Episode(robot, vlm, "reach the mug", sim_clock=robot.sim_time).run()
    seen = _inputs(vlm)
    assert vlm.count("locator") == 1, "a static scene without alerts is located once per attempt"
    assert len(seen) == 3
    for i, inp in enumerate(seen):
        assert inp.target is not None and inp.target.located and inp.target.offset_mm is not None
        tool = inp.robot.tool_pos_mm
        assert tool[1] == pytest.approx(40.0 * i, abs=0.5)
        expected = np.subtract(inp.target.position_mm, tool)  # type: ignore[arg-type]
        np.testing.assert_allclose(inp.target.offset_mm, expected, atol=1e-6)
    assert seen[0].target.offset_mm[1] - seen[2].target.offset_mm[1] == pytest.approx(80.0, abs=1.0)  # type: ignore[union-attr,index]
    prompt = vlm.requests("executor")[2].messages[1].content[-1].text  # type: ignore[union-attr]
    assert "from the tool now:" in prompt and f"{abs(MUG[1] - 80.0):.0f} mm" in prompt


def test_the_locator_uses_the_box_labelled_with_the_target() -> None:
    """With a plate box listed after the mug box in every view, the mug is located, not the plate."""
    robot = FakeRobot(cameras=[FRONT, SIDE])
    located: list[ExecutorInput] = []

    def executor(request: VLMRequest[Any]) -> dict[str, Any]:
        return {"assessment": "looking", "done": True}

    vlm = _script(executor, lambda r: _detections({"mug": MUG, "plate": PLATE}))
    episode = Episode(robot, vlm, "reach the mug", sim_clock=robot.sim_time)
    episode.run()
    located = _inputs(vlm)
    target = located[0].target
    assert target is not None and target.position_mm is not None
    assert math.dist(target.position_mm, MUG) < 2.0, target.position_mm
    [event] = episode.log.of_kind("target_estimate")
    assert event.payload.other_labels == ["plate"]  # type: ignore[union-attr]


def test_two_views_that_do_not_agree_report_a_disagreement() -> None:
    cams = {"front": FRONT, "side": SIDE}
    agree = locate("mug", {"front": box_of(FRONT, MUG), "side": box_of(SIDE, MUG)}, cams)
    off = locate("mug", {"front": box_of(FRONT, MUG), "side": box_of(SIDE, MUG, shift_px=12.0)}, cams)
    assert agree is not None and off is not None
    assert agree.disagreement_mm < 1.0
    assert off.disagreement_mm > 10.0, "a 12 px mismatch at ~700 mm is tens of millimetres"
    assert off.uncertainty_mm > agree.uncertainty_mm


def test_periodic_relocation_is_configurable() -> None:
    def executor(request: VLMRequest[Any]) -> dict[str, Any]:
        done = isinstance(request.inputs, ExecutorInput) and len(request.inputs.history) >= 3
        return {"assessment": "going", "done": done, "command": {"actions": [
            {"type": "move", "direction": "up", "distance_mm": 5}]}}

    robot = FakeRobot(cameras=[FRONT, SIDE])
    vlm = _script(executor, lambda r: _detections({"mug": MUG}))
    config = EpisodeConfig(relocate_every_cycles=2)
    Episode(robot, vlm, "reach the mug", config, sim_clock=robot.sim_time).run()
    assert vlm.count("executor") == 4
    assert vlm.count("locator") == 2, "cycles 1 and 3 of four with relocate_every_cycles=2"
    cycles = [inp.target.cycle_located for inp in _inputs(vlm)]  # type: ignore[union-attr]
    assert cycles == [1, 1, 3, 3]


def test_a_new_monitor_alert_triggers_relocation() -> None:
    """Sync schedule: the Scene Monitor runs inline before each cycle; its alert before cycle 3
    makes the Locator run again for that cycle."""
    def executor(request: VLMRequest[Any]) -> dict[str, Any]:
        done = isinstance(request.inputs, ExecutorInput) and len(request.inputs.history) >= 3
        return {"assessment": "going", "done": done}

    calls = {"n": 0}

    def scene_monitor(request: VLMRequest[Any]) -> dict[str, str]:
        calls["n"] += 1
        if calls["n"] == 3:
            return {"level": "info", "category": "scene_changed", "message": "the mug moved"}
        return {"level": "none", "category": "none", "message": ""}

    robot = FakeRobot(cameras=[FRONT, SIDE])
    vlm = _script(executor, lambda r: _detections({"mug": MUG}), scene_monitor=scene_monitor)
    Episode(robot, vlm, "reach the mug", EpisodeConfig(schedule="sync"), sim_clock=robot.sim_time).run()
    cycles = [inp.target.cycle_located for inp in _inputs(vlm)]  # type: ignore[union-attr]
    assert cycles == [1, 1, 3, 3]


def test_an_unlocated_target_is_looked_for_again_next_cycle() -> None:
    answers = iter([{"detections": [{"camera": "front", "label": "mug", "box": list(box_of(FRONT, MUG))}]},
                    _detections({"mug": MUG})])

    def executor(request: VLMRequest[Any]) -> dict[str, Any]:
        done = isinstance(request.inputs, ExecutorInput) and len(request.inputs.history) >= 2
        return {"assessment": "looking", "done": done, "command": {"actions": [
            {"type": "move", "direction": "up", "distance_mm": 5}]}}

    robot = FakeRobot(cameras=[FRONT, SIDE])
    vlm = _script(executor, lambda r: next(answers, _detections({"mug": MUG})))
    Episode(robot, vlm, "reach the mug", sim_clock=robot.sim_time).run()
    targets = [inp.target for inp in _inputs(vlm)]
    assert [t.located for t in targets if t is not None] == [False, True, True]
    assert vlm.count("locator") == 2, "one view only (not located), then both views; then no more calls"
