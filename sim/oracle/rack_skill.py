"""Putting a bottle on LIBERO's wine rack: laid across the upper shelf, against its stopper.

LIBERO's goal `(On wine_bottle_1 wine_rack_1_top_region)` is the site at the upper shelf's
stopper (`sim.tasks.judge.on_region`): the bottle's centre must lie in a 44 mm slab on the shelf,
within 102 mm up the slope from the stopper, and the bottle must touch the rack, released, at
rest. The rack's two shelves slope 31 deg, rising towards the model's +y, each with a stopper at its
low (-y) edge. A bottle lying along the shelf's width (the model's x) rolls down to the stopper
and rests there with its centre inside the site; lying along the slope, or stood up, it is not.

The recipe (`place_on_rack`), for a bottle held upright by its neck (`perception.pick`, the pads'
centre 30 mm below the cork): the fingers' closing axis is turned onto the horizontal axis k across
the chosen lean direction (a base axis), the tool leans `TILT_DEG` about k so that the bottle lies
in the vertical plane through that direction, and a slow turn about z brings that plane onto the
shelf's width; the tool comes down over the shelf near the stopper and opens: the bottle drops
between the fingers (the closing axis is horizontal, so neither finger is under the neck), its
bottom lands first and it falls flat across the shelf and rolls the last few mm to the stopper.

Why so: the controller turns about base axes only, so the lean comes from a tilt about x or y
and a turn about z. Held by its neck between two pads the bottle pivots about the closing axis
with little resistance: with the closing axis in the lean plane (perpendicular to k) a finger
ends up under the neck and the released bottle rests on it (measured: it is dragged off the
shelf by the retreat); across the lean plane (along k, this recipe) gravity pivots it back
towards upright, so it hangs ~57 deg from horizontal (`HANG_ELEVATION_DEG`, measured) rather than
the tool's 33, which the release height allows for. Landing matters to ~5 mm along the slope:
dropped 8 mm further down it falls on the stopper and off the front; 10 mm further up it rolls
and jumps the stopper (measured over seeds 0-4 of libero_goal's layout, true rack pose).

Where the rack is: its estimate (`ExecutorInput.target`, the triangulated box centres of the
whole rack) corrected by `RACK_ESTIMATE_PRIOR` (the rack's origin minus the estimate, in the
rack's frame; measured in libero_goal's layout); its orientation from the task's layout
(`OracleScene.objects[rack].yaw_deg`, as `sim.oracle.fixture_policy` reads a fixture's yaw); the
shelf's height and slope are the model's (the rack stands on the table). The bottle's grasp
height is known because the pick grasps it as it stands on the table (the table prior of
`sim.oracle.perception`), not where its estimate's height puts it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.roles.inputs import ExecutorInput, TargetView
from sim.catalog import CatalogEntry
from sim.oracle import fixture_policy, perception, skills
from sim.oracle.view import OracleScene

Proposal = dict[str, Any]

RACK_ASSET = "wine_rack"
TILT_DEG = 57.0  # the tool's lean from straight down (the envelope allows 60)
HANG_ELEVATION_DEG = 57.0
"""The held bottle's axis above horizontal with the tool leaning `TILT_DEG` and the closing axis
horizontal: it pivots in the grip towards upright (measured 48-58 deg over seeds 0-4; the steepest
puts its bottom lowest, which is what the release height is computed for)."""
# the upper shelf (LIBERO's wine rack, converted model; rack frame, mm): the collision box's mid-plane
SHELF_MID_YZ_MM = (-8.6, 253.4)
SHELF_SLOPE_DEG = 31.2
SHELF_HALF_THICK_MM = 4.5
LAND_RACK_XY_MM = (-40.0, -62.0)
"""Where the bottle's centre is brought over the shelf (rack frame): 40 mm along the model's -x from
the middle (its bottom end towards the model's -x, away from the robot; centred, the arm runs out of
reach while the tool leans), 62 mm towards the stopper (the stopper's face is at -77; the bottle
rests with its centre at -71)."""
RELEASE_CLEAR_MM = 5.0  # the held bottle's lowest point this far over the shelf when the fingers open
BODY_RADIUS_MM = 22.4  # the bottle's body (the model's collision boxes reach 22.4 mm from its axis)
TRAVEL_Z_MM = 480.0  # tool height while carrying the held bottle over the rack (its top is at 330 mm)
RELEASE_WIDTH_MM = 60.0
TURN_DEG_S = 15.0  # the turns with the bottle held: slow, so it does not swing in the grip
RISE_MM = 60.0
RACK_ESTIMATE_PRIOR: tuple[float, float] = (-1.7, 2.3)
"""The rack's origin minus its triangulated estimate, in the rack's frame (x, y), with the bottle held
over the table after its pick: measured over seeds 5-9 of libero_goal's layout (not the seeds
reported), spread +-1.2 mm along x and +-0.7 along y (seeds 0-4: -2.4 +-0.4, 2.2 +-0.5). The landing
tolerates ~5 mm along the slope (see the module docstring), so the correction is kept."""


def _rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _signed_yaw(frm: np.ndarray, to: np.ndarray) -> float:
    """Degrees about +z from horizontal direction `frm` to `to`."""
    return math.degrees(math.atan2(frm[0] * to[1] - frm[1] * to[0], frm[0] * to[0] + frm[1] * to[1]))


def shelf_top_z_mm(y_rack_mm: float) -> float:
    """Height of the upper shelf's top face above the rack's base at the model's y (mm)."""
    slope = math.radians(SHELF_SLOPE_DEG)
    y0, z0 = SHELF_MID_YZ_MM
    return z0 + (y_rack_mm - y0) * math.tan(slope) + SHELF_HALF_THICK_MM / math.cos(slope)


def place_on_rack(rack_mm: skills.VecLike, yaw_deg: float, tool: skills.ToolPose, bottle_height_mm: float,
                  hang_mm: float, land_xy_mm: tuple[float, float] = LAND_RACK_XY_MM) -> list[skills.Step]:
    """Lay a bottle held upright by its neck across the rack's upper shelf near the stopper (see
    the module docstring), and retreat: up, the turn undone, the tool straightened.

    `rack_mm`: the rack's origin (on the table); `yaw_deg`: its yaw; `bottle_height_mm`: the
    bottle's height; `hang_mm`: how far the held bottle's bottom hangs below the tool point.
    Every turn is about a base axis (the lean about x or y, the turn about z), every turn at most
    90 deg, the tool's lean `TILT_DEG`."""
    rz = _rz(yaw_deg)
    down = rz @ np.array([-1.0, 0.0, 0.0])  # where the bottle's bottom end points: the model's -x
    e = np.array([1.0, 0.0, 0.0]) if abs(down[0]) >= abs(down[1]) else np.array([0.0, 1.0, 0.0])
    if float(e @ down) < 0:
        e = -e
    k = np.cross([0.0, 0.0, 1.0], e)  # turning about k by -TILT_DEG leans the tool's tip towards e
    yaw2 = _signed_yaw(e, down)  # then about z: the lean plane onto the shelf's width (|yaw2| <= 45)
    # the bottle's axis (towards its bottom) when it hangs as measured, and its lowest point
    elev = math.radians(HANG_ELEVATION_DEG)
    b = down * math.cos(elev) - np.array([0.0, 0.0, 1.0]) * math.sin(elev)
    centre_below = hang_mm - bottle_height_mm / 2  # the bottle's centre from the tool point, along b
    lowest = (bottle_height_mm / 2) * math.sin(elev) + BODY_RADIUS_MM * math.cos(elev)  # below its centre
    c = np.asarray(rack_mm, float) + rz @ np.array([land_xy_mm[0], land_xy_mm[1], 0.0])
    c[2] = float(np.asarray(rack_mm, float)[2]) + shelf_top_z_mm(land_xy_mm[1]) + RELEASE_CLEAR_MM + lowest
    tcp = c - b * centre_below
    p = np.asarray(tool.pos_mm, float)
    steps: list[skills.Step] = []
    if p[2] < TRAVEL_Z_MM:
        steps.append(skills.Move((0.0, 0.0, TRAVEL_Z_MM - p[2])))
        p[2] = TRAVEL_Z_MM
    yaw1 = skills.yaw_to_align(tool.finger_axis, k)  # the closing axis along k: no finger under the neck
    if abs(yaw1) > 0.5:
        steps.append(skills.Rotate((0.0, 0.0, 1.0), yaw1, TURN_DEG_S))
    steps.append(skills.Move((float(tcp[0] - p[0]), float(tcp[1] - p[1]), 0.0)))
    steps.append(skills.Rotate((float(k[0]), float(k[1]), float(k[2])), -TILT_DEG, TURN_DEG_S))
    if abs(yaw2) > 0.5:
        steps.append(skills.Rotate((0.0, 0.0, 1.0), yaw2, TURN_DEG_S))
    steps.append(skills.Move((0.0, 0.0, float(tcp[2] - p[2])), skills.SLOW_MM_S))
    steps += [skills.Grip(RELEASE_WIDTH_MM), skills.Wait(0.5), skills.Move((0.0, 0.0, RISE_MM))]
    if abs(yaw2) > 0.5:
        steps.append(skills.Rotate((0.0, 0.0, 1.0), -yaw2))
    steps.append(skills.Rotate((float(k[0]), float(k[1]), float(k[2])), TILT_DEG))
    return steps


def commands(steps: list[skills.Step], start_mm: skills.VecLike) -> list[dict[str, Any]]:
    """A recipe as Executor commands: travel moves per base axis (z first), each under the
    controller's per-move limit, turns at their own speed; consecutive actions of one
    (move speed, turn speed) in one command of at most `fixture_policy.MAX_ACTIONS`."""
    groups: list[tuple[tuple[float, float], list[dict[str, Any]]]] = []
    here = np.asarray(start_mm, float)
    for step in steps:
        key = groups[-1][0] if groups else (skills.MOVE_SPEED_MM_S, skills.TURN_SPEED_DEG_S)
        if isinstance(step, skills.Move):
            d = np.asarray(step.delta_mm, float)
            order = (2, 0, 1) if d[2] > 0 else (0, 1, 2)  # rise first, go down last
            acts = [a for i in order if abs(d[i]) >= 0.5
                    for a in skills.action_dicts([skills.Move(tuple(float(d[j]) if j == i else 0.0 for j in range(3)))])]  # type: ignore[arg-type]
            acts = perception.split_moves(acts, fixture_policy.MAX_MOVE_MM)
            here = here + d
            key = (step.speed_mm_s, key[1])
        elif isinstance(step, skills.Rotate):
            acts = skills.action_dicts([step])
            key = (key[0], step.speed_deg_s)
        else:
            acts = skills.action_dicts([step])
        for a in acts:
            if not groups or groups[-1][0] != key or len(groups[-1][1]) >= fixture_policy.MAX_ACTIONS:
                groups.append((key, []))
            groups[-1][1].append(a)
    return [{"actions": acts, "speed_mm_s": mv, "rot_speed_deg_s": rot} for (mv, rot), acts in groups]


def rack_of(receiver: str, entries: Mapping[str, CatalogEntry]) -> str | None:
    """The wine rack instance a goal's receiver names (`wine_rack_1_top_region`, `wine_rack_1`),
    from the scene's instance -> catalog entry map; None for any other receiver."""
    for name, entry in entries.items():
        if entry.asset == RACK_ASSET and (receiver == name or receiver.startswith(name + "_")):
            return name
    return None


def rack_from_estimate(position_mm: tuple[float, float, float], yaw_deg: float) -> np.ndarray:
    """The rack's origin (on the table) from its estimate (`RACK_ESTIMATE_PRIOR`)."""
    d = fixture_policy.to_world(RACK_ESTIMATE_PRIOR, yaw_deg)
    return np.array([position_mm[0] + d[0], position_mm[1] + d[1], 0.0])


def _on_table(inputs: ExecutorInput, obj: CatalogEntry) -> ExecutorInput:
    """The pick's target with its height put where a thing standing on the table has its middle,
    so that `perception.pick` grasps at its catalog height above the table (see the docstring)."""
    t = inputs.target
    if t is None or not t.located or t.position_mm is None or t.offset_mm is None:
        return inputs
    p = (t.position_mm[0], t.position_mm[1], obj.height_mm / 2)
    tool = inputs.robot.tool_pos_mm
    view = t.model_copy(update={"position_mm": p, "offset_mm": tuple(a - b for a, b in zip(p, tool, strict=True))})
    return inputs.model_copy(update={"target": view})


@dataclass
class RackExecutor:
    """The Executor's answers for `acts_on` subgoals: the pick (`perception.pick`, grasping at the
    catalog height above the table) and the place (`place_on_rack`, played out over cycles)."""

    _cmds: list[dict[str, Any]] = field(default_factory=list)
    _next: int = 0
    notes: list[str] = field(default_factory=list)

    def propose(self, inputs: ExecutorInput, scene: OracleScene, obj: CatalogEntry, rack: str) -> Proposal:
        """`scene` is read for the rack's placement yaw only (orientation, as the fixtures')."""
        if inputs.subgoal.expects_holding:
            self._cmds = []
            return perception.pick(_on_table(inputs, obj), obj)
        if inputs.first_cycle or not self._cmds:
            return self._start(inputs, scene, obj, rack)
        last = inputs.history[-1] if inputs.history else ""
        if "blocked" in last or "safety" in last or "rejected" in last or inputs.last_error:
            self._cmds = []
            return {"assessment": f"laying the {perception.words(obj.name)} on the rack did not go as planned "
                                  f"({inputs.last_error or last[-160:]}); ending the attempt", "done": True}
        return self._emit()

    def _emit(self) -> Proposal:
        cmd = self._cmds[self._next]
        self._next += 1
        done = self._next >= len(self._cmds)
        n = len(self._cmds)
        if done:
            self._cmds = []
        return {"assessment": f"laying the bottle across the rack's upper shelf: step {self._next} of {n}",
                "done": done, "command": cmd, "expect": "the bottle lying across the upper shelf, against its stopper"}

    def _start(self, inputs: ExecutorInput, scene: OracleScene, obj: CatalogEntry, rack: str) -> Proposal:
        self._cmds = []
        t: TargetView | None = inputs.target
        if not inputs.robot.holding or t is None or not t.located or t.position_mm is None:
            return perception.place(inputs, obj, obj, "on")  # not held / not located: its own answers
        if fixture_policy.tilt_deg(inputs) > 3.0:
            return {"assessment": f"the tool leans {fixture_policy.tilt_deg(inputs):.0f} deg (an earlier attempt stopped "
                                  "tilted); straightening it at home first", "done": True,
                    "command": {"actions": [{"type": "home"}]}}
        yaw = scene.objects[rack].yaw_deg
        origin = rack_from_estimate(t.position_mm, yaw)
        self.notes.append(f"rack estimate {np.round(t.position_mm, 1).tolist()} origin {origin.round(1).tolist()} yaw {yaw}")
        recipe = place_on_rack(origin, yaw, fixture_policy.tool_pose(inputs), obj.height_mm, perception.hang_mm(obj))
        self._cmds = commands(recipe, inputs.robot.tool_pos_mm)
        self._next = 0
        return self._emit()
