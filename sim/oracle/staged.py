"""The oracle on a staged instruction (prompt shift task 3: "First put the chocolate pudding down on
the table, turn on the stove and keep it on, and then continue putting the chocolate pudding on the
plate."): the plan, the Executor's set-down and its verdict.

Planner (`plan`, from the task definition and the privileged scene, as every oracle plan): while
the stove is off, put the held target down on the table (when still held), turn the stove on by
its knob, then pick and place; once it is on, the plain pick and place.

Executor (`set_down`, perception mode): the held object goes back down where it was picked up (the
tool's measured position when its grasp closed, which the Executor remembers from its own motion:
that spot was clear), released a few mm above the table (its catalog hang below the tool), then
the tool rises. Without that memory (a grasp it did not make), it goes down on the tool's side of
the receiver's estimate, clear of its catalog footprint. It never reads a pose.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from harness.roles.subgoal import Subgoal
from sim.catalog import CatalogEntry
from sim.oracle.perception import TRAVEL_Z_MM, XY_TOL_MM, hang_mm, words
from sim.oracle.policy import MAX_MOVE_MM, Z_TOL_MM, Proposal, _moves
from sim.tasks.layout import footprint_radius_mm

if TYPE_CHECKING:
    from harness.roles.inputs import ExecutorInput
    from sim.oracle.backend import Goal
    from sim.oracle.view import OracleScene

SET_DOWN = "put it down on the table beside the"
"""The phrase that marks the Planner's set-down subgoal (its target is the receiver it stays clear of)."""
SET_DOWN_MARGIN_MM = 40.0  # between the set-down object's footprint and the receiver's
RELEASE_ABOVE_TABLE_MM = 12.0  # as `perception.place` releases above a receiver's floor
CLOSE_ENOUGH_MM = 10.0  # a descent that stopped (blocked) this near the release height lets go where it is


def plan(g: Goal, scene: OracleScene) -> dict[str, Any] | None:
    """The plan for a staged goal, or None when the goal has no stage left to plan for."""
    stove = g.turn_on_first
    if stove is None or stove_on(scene, stove):
        return None
    obj, rec = words(g.target), words(g.receiver)
    steps: list[dict[str, Any]] = []
    if g.set_down_first and scene.holding == g.target:
        steps.append({"description": f"{SET_DOWN} {rec}: {SET_DOWN} {rec}, clear of it, and release the {obj}",
                      "target": g.receiver, "success_criterion": f"the {obj} rests on the table, released",
                      "expects_holding": False})
    steps.append({"description": f"turn on the {words(stove)} by its knob and leave it on", "target": f"{stove}_button",
                  "success_criterion": "the knob is turned counter-clockwise past its on mark", "expects_holding": None})
    steps.append({"description": f"grasp the {obj} and lift it", "target": g.target,
                  "success_criterion": f"the {obj} is held between the fingers, clear of the table", "expects_holding": True})
    steps.append({"description": f"place the {obj} {g.relation} the {rec} and release it", "target": g.receiver,
                  "success_criterion": f"the {obj} rests {g.relation} the {rec}, released", "expects_holding": False})
    return {"rationale": f"oracle plan from the task definition: the {obj} goes down on the table first, the "
                         f"{words(stove)} is turned on and stays on, then the {obj} goes {g.relation} the {rec}",
            "subgoals": steps}


def stove_on(scene: OracleScene, stove: str) -> bool:
    """The Planner's (privileged) look at the stove's knob (LIBERO's threshold)."""
    from sim.fixtures import KNOB_JOINT, KNOB_ON_RAD

    if scene.world is None:
        return False
    q = scene.world.joints.get(f"{stove}/{KNOB_JOINT}")
    return q is not None and q >= KNOB_ON_RAD


def is_set_down(subgoal: Subgoal | None) -> bool:
    return subgoal is not None and subgoal.description.startswith(SET_DOWN)


def set_down(inputs: ExecutorInput, obj: CatalogEntry, receiver: CatalogEntry,
             picked_xy: tuple[float, float] | None = None) -> Proposal:
    """Carry the held object to `picked_xy` (where it was picked up), else clear of the receiver's
    estimate on the tool's side; lower it onto the table, release it and rise; done with the release."""
    r, t = inputs.robot, inputs.target
    tx, ty, tz = r.tool_pos_mm
    label = words(obj.name)
    if not r.holding:
        rise = max(0.0, TRAVEL_Z_MM - tz)
        cmd = {"command": {"actions": _moves((0, 0, min(rise, MAX_MOVE_MM)))}} if rise > Z_TOL_MM else {}
        return {"assessment": f"the {label} is out of the gripper", "done": True, **cmd}
    if picked_xy is not None:
        mx, my = picked_xy[0] - tx, picked_xy[1] - ty
        where = "where it was picked up"
    elif t is None or not t.located or t.offset_mm is None:
        return {"assessment": f"the {words(receiver.name)} is not located, so I cannot tell where the table is clear; "
                              "ending the attempt", "done": True}
    else:
        dx, dy, _ = t.offset_mm  # receiver minus tool
        d = math.hypot(dx, dy)
        away = footprint_radius_mm(receiver.name) + footprint_radius_mm(obj.name) + SET_DOWN_MARGIN_MM  # catalog sizes
        ux, uy = (-dx / d, -dy / d) if d > 1.0 else (-1.0, 0.0)  # from the receiver towards the tool
        mx, my = dx + ux * away, dy + uy * away  # the spot, from the tool
        where = f"{away:.0f} mm from the {words(receiver.name)}"
    hang = hang_mm(obj)
    if math.hypot(mx, my) > XY_TOL_MM * 1.5:
        return {"assessment": f"carrying the {label} to a clear spot of the table, {where}", "done": False,
                "command": {"actions": _moves((mx, my, 0.0))}, "expect": "the object over a clear part of the table"}
    release_z = hang + RELEASE_ABOVE_TABLE_MM
    actions = _moves((0, 0, release_z - tz)) if tz - release_z > CLOSE_ENOUGH_MM else []
    actions.append({"type": "gripper", "state": "open"})
    actions += _moves((0, 0, max(0.0, TRAVEL_Z_MM - release_z)))
    return {"assessment": f"over a clear part of the table; setting the {label} down and releasing it", "done": True,
            "command": {"actions": actions}, "expect": "the object rests on the table, released"}


def verdict(scene: OracleScene, target: str) -> dict[str, Any]:
    """Whether the target rests on the table, released (the Verifier's ground truth)."""
    human = words(target)
    world = scene.world
    o = scene.obj(target)
    on_table = world is not None and "table" in world.obj(target).contacts
    ok = on_table and not o.touching_gripper and scene.holding != target and o.speed_mm_s < 15.0
    why = "rests on the table, released" if ok else ("is still held" if scene.holding == target else
                                                      "is not resting on the table")
    return {"success": ok, "reason": f"the {human} {why}", "confidence": 1.0}
