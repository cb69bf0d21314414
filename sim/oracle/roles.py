"""The oracle's answers for the supporting roles: monitors, memory, replanner, locator."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from harness.roles.subgoal import Subgoal
from sim.oracle.view import OracleScene
from sim.tasks.predicates import Relation

Segmenter = Callable[[str], tuple[NDArray[np.int32], tuple[str, ...]]]
MOVED_MM = 30.0


CARRIED_MM = 40.0


def plan(target: str, receiver: str, relation: Relation, scene: OracleScene | None = None) -> dict[str, Any]:
    """Pick then place; from a state where the target is already held and lifted, place only."""
    obj, rec = target.replace("_", " "), receiver.replace("_", " ")
    pick = {"description": f"grasp the {obj} and lift it", "target": target,
            "success_criterion": f"the {obj} is held between the fingers, clear of the table", "expects_holding": True}
    place = {"description": f"place the {obj} {relation} the {rec} and release it", "target": receiver,
             "success_criterion": f"the {obj} rests {relation} the {rec}, released", "expects_holding": False}
    # place only from a grasp clearly carried (its bottom 40 mm up, as a transport trigger fires): a
    # change that comes as the fingers close (prompt shift task 4) finds the grasp unfinished, maybe
    # pinching the object tilted, and the pick completes it (a pick that measures a hold just lifts)
    lifted = scene is not None and scene.holding == target and scene.obj(target).pos_mm[2] > CARRIED_MM
    steps = [place] if lifted else [pick, place]
    return {"rationale": f"oracle plan from the task definition: the {obj} goes {relation} the {rec}", "subgoals": steps}


def motion_supervisor(scene: OracleScene, target: str, subgoal: Subgoal | None, running: str = "") -> dict[str, Any]:
    """STOP when the gripper holds, or is descending or closing onto, something other than the target."""
    if scene.holding is not None and scene.holding != target:
        return {"level": "stop", "category": "wrong_target",
                "message": f"the gripper is holding the {scene.holding.replace('_', ' ')}, not the {target.replace('_', ' ')}"}
    if scene.holding is None and subgoal is not None and subgoal.expects_holding is False:
        t = scene.obj(target)
        # fell: off the table and out of fingers that were not opened to let it go (a release onto
        # a raised receiver, the rack's shelf, leaves it up there with the fingers open wide)
        released = scene.gap_mm >= t.entry.width_mm
        if t.pos_mm[2] > 20.0 and not t.touching_gripper and not released:
            return {"level": "stop", "category": "dropped_object", "message": f"the {target.replace('_', ' ')} fell"}
    tx, ty, tz = scene.tcp_mm
    approaching = running.startswith(("move down", "gripper close"))
    for name, o in scene.objects.items():
        if not approaching:
            break
        if name == target or not o.entry.graspable or scene.holding is not None:
            continue
        if math.hypot(o.pos_mm[0] - tx, o.pos_mm[1] - ty) < 15.0 and tz < o.top_mm + 40.0:
            return {"level": "stop", "category": "wrong_target",
                    "message": f"the gripper is descending onto the {name.replace('_', ' ')}, not the {target.replace('_', ' ')}"}
    return {"level": "none", "category": "none", "message": ""}


class SceneWatch:
    """Remembers where the task's objects were, to report displacements as scene changes."""

    def __init__(self) -> None:
        self._seen: dict[str, tuple[float, float]] = {}
        self._motions = 0

    def check(self, scene: OracleScene, names: tuple[str, ...], motions: int = 0,
              recent: list[str] | None = None) -> dict[str, Any]:
        """`motions`/`recent`: the attempt's motion count and latest motion lines. When the
        gripper acted since the last check, the robot itself may have moved things: re-baseline."""
        new_lines = (recent or [])[-max(0, motions - self._motions):] if motions > self._motions else []
        if motions < self._motions or any(line.startswith("gripper") for line in new_lines):
            self._seen.clear()
        self._motions = motions
        moved = []
        for name in names:
            if name not in scene.objects:  # a fixture part or region: fixtures do not move
                continue
            o = scene.obj(name)
            if o.touching_gripper or scene.holding == name:
                self._seen.pop(name, None)
                continue
            xy = (o.pos_mm[0], o.pos_mm[1])
            old = self._seen.get(name)
            if old is not None and math.dist(old, xy) > MOVED_MM:
                moved.append(f"the {name.replace('_', ' ')} moved {math.dist(old, xy):.0f} mm")
            self._seen[name] = xy
        if moved:
            return {"level": "info", "category": "scene_changed", "message": "; ".join(moved)}
        return {"level": "none", "category": "none", "message": ""}


def memory(scene: OracleScene, target: str, receiver: str, relation: Relation, log: list[str],
           positions: bool = True) -> dict[str, Any]:
    """The memory note. `positions=False` (the perception-mode oracle) leaves out the true object
    positions, which a model's memory could not know and which would reach the Executor."""
    check = scene.placement(target, receiver, relation)
    held = f"holding the {scene.holding.replace('_', ' ')}" if scene.holding else "holding nothing"
    facts = [f"{n} at ({o.pos_mm[0]:.0f}, {o.pos_mm[1]:.0f}, {o.pos_mm[2]:.0f}) mm"
             for n in (target, receiver) if (o := scene.objects.get(n)) is not None] if positions else []
    facts += [held, f"{target} is {check.explain()}"]
    failures = [line for line in log if "failed" in line]
    note = f"{len(log)} new events; {held}; the {target.replace('_', ' ')} is {check.explain()}."
    if failures:
        note += f" Last failure: {failures[-1]}"
    return {"note": note, "facts": facts}


def locate_boxes(segment: Segmenter, target: str, cameras: list[str]) -> dict[str, Any]:
    """Bounding boxes of the target's pixels in each camera's segmentation render."""
    detections = []
    for cam in cameras:
        labels, names = segment(cam)
        if target not in names:
            continue
        ys, xs = np.nonzero(labels == names.index(target))
        if xs.size < 4:
            continue
        detections.append({"camera": cam, "label": target,
                           "box": [float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)]})
    return {"detections": detections}
