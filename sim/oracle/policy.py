"""The oracle's executor policy: short top-down pick and place batches from ground truth.

It answers with plain action dicts in the same JSON vocabulary a model must use; the harness
validates and executes them through the Controller like any other proposal.
"""

from __future__ import annotations

import math
from typing import Any

from harness.geometry import AXIS_WORD_PAIRS
from sim.oracle.view import ObjectView, OracleScene
from sim.tasks.predicates import Relation

XY_TOL_MM = 4.0
Z_TOL_MM = 3.0
MAX_MOVE_MM = 280.0
CLEAR_MM = 45.0  # clearance above obstacles while travelling
PAD_ABOVE_TCP_MM = 13.0  # the finger pads' centre sits this far above the tool point
MIN_GRASP_Z_MM = 9.0
YAW_TOL_DEG = 8.0

Proposal = dict[str, Any]


def _moves(delta: tuple[float, float, float]) -> list[dict[str, Any]]:
    """Split a base-frame offset into direction-word moves of at most MAX_MOVE_MM each."""
    out: list[dict[str, Any]] = []
    for value, (pos, neg) in zip(delta, AXIS_WORD_PAIRS, strict=True):
        remaining = abs(value)
        while remaining >= 1.0:
            step = min(remaining, MAX_MOVE_MM)
            out.append({"type": "move", "direction": pos if value > 0 else neg, "distance_mm": round(step, 1)})
            remaining -= step
    return out


def grasp_z(obj: ObjectView) -> float:
    """Tool height for a grasp: pads centred ~30 mm below the top of tall objects, mid-height on short ones."""
    h = obj.entry.height_mm
    return max(obj.top_mm - 30.0 - PAD_ABOVE_TCP_MM, obj.pos_mm[2] + h / 2 - PAD_ABOVE_TCP_MM, MIN_GRASP_Z_MM)


def _yaw_correction(scene: OracleScene, obj: ObjectView) -> dict[str, Any] | None:
    """Rotate about the vertical so the fingers close across the object's narrow side (boxes only)."""
    if obj.entry.shape != "box":
        return None
    narrow = (-math.sin(math.radians(obj.yaw_deg)), math.cos(math.radians(obj.yaw_deg)))  # object's y axis
    fx, fy = scene.finger_axis[0], scene.finger_axis[1]
    err = math.degrees(math.atan2(fx * narrow[1] - fy * narrow[0], fx * narrow[0] + fy * narrow[1]))
    err = (err + 90.0) % 180.0 - 90.0  # closing direction is symmetric
    if abs(err) < YAW_TOL_DEG:
        return None
    # rotating the tool by +theta about z turns the finger axis by +theta; we need -err
    return {"type": "rotate", "direction": "yaw_right" if err > 0 else "yaw_left", "angle_deg": round(abs(err), 1)}


def pick(scene: OracleScene, target: str) -> Proposal:
    """Approach, descend, close, lift: done once the target is held clear of the table."""
    obj = scene.obj(target)
    tx, ty, tz = scene.tcp_mm
    lift_z = scene.tallest_top_mm(exclude=(target,)) + (tz - obj.pos_mm[2] if scene.holding == target else 0) + CLEAR_MM
    if scene.holding == target:
        rise = min(max(lift_z, tz + 60.0), 500.0) - tz
        if obj.pos_mm[2] > 40.0 and rise < Z_TOL_MM:
            return {"assessment": f"holding the {obj.label} clear of the table", "done": True}
        return {"assessment": f"holding the {obj.label}; lifting it", "done": True,
                "command": {"actions": _moves((0, 0, max(rise, 60.0)))}, "expect": "the object rises with the gripper"}
    actions: list[dict[str, Any]] = []
    if scene.holding is not None:
        return {"assessment": f"holding the wrong object ({scene.holding}); releasing it", "done": False,
                "command": {"actions": [{"type": "gripper", "state": "open"}] + _moves((0, 0, 60.0))}}
    travel_z = scene.tallest_top_mm() + CLEAR_MM
    opened = scene.gap_mm >= obj.entry.width_mm + 15.0
    if scene.xy_distance(target) > XY_TOL_MM:
        if not opened:
            actions.append({"type": "gripper", "state": "open"})
        if tz < travel_z - Z_TOL_MM:
            actions += _moves((0, 0, travel_z - tz))
        yaw = _yaw_correction(scene, obj)
        if yaw:
            actions.append(yaw)
        actions += _moves((obj.pos_mm[0] - tx, obj.pos_mm[1] - ty, 0.0))
        return {"assessment": f"the {obj.label} is {scene.xy_distance(target):.0f} mm away; moving above it",
                "done": False, "command": {"actions": actions}, "expect": "tool above the object"}
    if not opened:
        return {"assessment": "above the object but the gripper is not open", "done": False,
                "command": {"actions": [{"type": "gripper", "state": "open"}] + _moves((0, 0, max(0.0, travel_z - tz)))}}
    gz = grasp_z(obj)
    actions = _moves((0, 0, gz - tz)) if abs(tz - gz) > Z_TOL_MM else []
    actions.append({"type": "gripper", "state": "close"})
    return {"assessment": f"above the {obj.label}; descending and closing", "done": False,
            "command": {"actions": actions}, "expect": "the object between the closed fingers"}


def place(scene: OracleScene, target: str, receiver: str, relation: Relation) -> Proposal:
    """Carry the held target over the receiver, lower it, release, retreat; done with the release."""
    obj, rec = scene.obj(target), scene.obj(receiver)
    tx, ty, tz = scene.tcp_mm
    check = scene.placement(target, receiver, relation)
    if scene.holding != target:
        if check.success:
            retreat = max(0.0, obj.top_mm + CLEAR_MM - tz)
            cmd = {"actions": _moves((0, 0, retreat))} if retreat > Z_TOL_MM else None
            return {"assessment": f"the {obj.label} is {relation} the {rec.label}", "done": True,
                    **({"command": cmd} if cmd else {})}
        return pick(scene, target) | {"done": False}
    hang = tz - obj.pos_mm[2]
    carry_z = min(scene.tallest_top_mm(exclude=(target,)) + hang + CLEAR_MM, 520.0)
    dx, dy = rec.pos_mm[0] - tx, rec.pos_mm[1] - ty
    if math.hypot(dx, dy) > XY_TOL_MM * 1.5:
        actions = _moves((0, 0, carry_z - tz)) if tz < carry_z - Z_TOL_MM else []
        actions += _moves((dx, dy, 0.0))
        return {"assessment": f"carrying the {obj.label} towards the {rec.label}",
                "done": False, "command": {"actions": actions}, "expect": "the object above the receiver"}
    release_z = rec.pos_mm[2] + rec.entry.floor_top_mm + 12.0 + hang
    actions = _moves((0, 0, release_z - tz)) if abs(release_z - tz) > Z_TOL_MM else []
    actions.append({"type": "gripper", "state": "open"})
    actions += _moves((0, 0, 80.0))
    return {"assessment": f"above the {rec.label}; lowering and releasing", "done": True,
            "command": {"actions": actions}, "expect": f"the object rests {relation} the receiver"}
