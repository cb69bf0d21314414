"""The perception-mode oracle: its Locator sees segmentation renders, its Executor sees only
what the harness tells a real model.

Locator: one box per camera per visible scene item, computed from that camera's segmentation
render and labelled with the item's name in words ("cream cheese"), so the harness must match
labels to pick the target's boxes. Seeded noise puts the target's label on a distractor's box
(`locator_wrong_box`, one camera; `wrong_target`, every camera for a whole attempt) or drops the
target's box (`locator_miss`).

Executor: reads `ExecutorInput` only — the measured robot state, the `TargetView` (the
triangulated estimate and its offset from the tool, measured this cycle), the subgoal — plus
prior knowledge a model has about the named objects: their catalog sizes (for grasp and
release heights) and that things rest on the table. It never reads a pose from the simulator:
a wrong box or a stale offset makes it miss exactly as it would make a model miss.

On a belt with a yellow line that the target must be picked downstream of (Dynamic Reasoning task
7), the Executor first waits until its estimate of the target is past the line (`wait_for_line`):
where the line lies and how fast the belt runs are read from the task's definition (as a
fixture's yaw is), where the target is comes from the estimate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from harness.geometry import rpy_to_matrix
from harness.roles.inputs import ExecutorInput, TargetView
from harness.safety import SafetyEnvelope
from sim.catalog import CatalogEntry
from sim.oracle import skills
from sim.oracle.noise import NoiseSource
from sim.oracle.policy import MAX_MOVE_MM, MIN_GRASP_Z_MM, PAD_ABOVE_TCP_MM, Z_TOL_MM, Proposal, _moves
from sim.oracle.roles import Segmenter

if TYPE_CHECKING:
    from sim.conveyor import ConveyorSpec

TRAVEL_Z_MM = 190.0  # tool height for travel with empty fingers: above the tallest catalog object (140 mm) + clearance
XY_TOL_MM = 4.0
HELD_XY_MM = 35.0  # a located target this close to the tool (in xy) is the one between the fingers
MIN_PIXELS = 4
MAX_CARRY_Z_MM = 520.0


def words(name: str) -> str:
    return name.replace("_", " ")


# ---- Locator --------------------------------------------------------------------------------
def visible_boxes(segment: Segmenter, cameras: list[str]) -> dict[str, dict[str, list[float]]]:
    """{camera: {item name: [x0, y0, x1, y1]}} for every scene item seen in each camera."""
    out: dict[str, dict[str, list[float]]] = {}
    for cam in cameras:
        labels, names = segment(cam)
        seen: dict[str, list[float]] = {}
        for idx, name in enumerate(names):
            ys, xs = np.nonzero(labels == idx)
            if xs.size >= MIN_PIXELS:
                seen[name] = [float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)]
        out[cam] = seen
    return out


def perceive_boxes(segment: Segmenter, target: str, cameras: list[str], rng: NoiseSource,
                   confused_with: str | None = None, objects: Callable[[str], bool] = lambda _n: True,
                   count: Callable[[str], None] = lambda _k: None) -> dict[str, Any]:
    """The Locator's answer: every visible item's box, labelled in words. `confused_with`: a
    distractor whose boxes carry the target's label in every view (and the target's the
    distractor's), the `wrong_target` mistake. `objects(name)`: whether an item is a graspable
    object (a wrong box goes on another object, never on a receiver)."""
    seen = visible_boxes(segment, cameras)
    detections: list[dict[str, Any]] = []
    for cam in cameras:
        boxes = dict(seen.get(cam, {}))
        if confused_with is not None and confused_with in boxes:
            mine = boxes.pop(target, None)
            boxes[target] = boxes.pop(confused_with)
            if mine is not None:
                boxes[confused_with] = mine
        elif target in boxes:
            others = [n for n in boxes if n != target and objects(n)]
            if others and rng.happens(rng.noise.locator_wrong_box):
                count("locator_wrong_box")
                other = rng.choice(sorted(others))
                boxes[target], boxes[other] = boxes[other], boxes[target]
            elif rng.happens(rng.noise.locator_miss):
                count("locator_miss")
                del boxes[target]
        order = sorted(boxes, key=lambda n: (n != target, n))  # the requested target first, then context
        detections += [{"camera": cam, "label": words(n), "box": boxes[n]} for n in order]
    return {"detections": detections[:32]}


def _iou(a: list[float], b: list[float]) -> float:
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = w * h
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def still_there(segment: Segmenter, name: str, located: dict[str, list[float]], min_iou: float = 0.6) -> bool:
    """Whether `name` is still where it was located: in some fixed view whose box the estimate
    came from, its box now overlaps that box (IoU >= `min_iou`: measured 1.0 for a receiver that
    stayed, even under the arm, and 0.0-0.3 for one displaced by 120 mm or more). A
    model checks the target line against the images it is shown before letting go; this is that
    look, on the same renders the Locator's boxes come from. True when there is nothing to compare."""
    if not located:
        return True
    now = visible_boxes(segment, sorted(located))
    return any(name in now[cam] and _iou(now[cam][name], box) >= min_iou for cam, box in located.items())


# ---- Executor -------------------------------------------------------------------------------
def grasp_height_mm(obj: CatalogEntry, bottom_mm: float) -> float:
    """Tool height for a top-down grasp of `obj` resting at `bottom_mm`: the pads ~30 mm below the
    top of a tall object, mid-height on a short one (catalog size: prior knowledge, not a pose)."""
    h = obj.height_mm
    return max(bottom_mm + h - 30.0 - PAD_ABOVE_TCP_MM, bottom_mm + h / 2 - PAD_ABOVE_TCP_MM, MIN_GRASP_Z_MM)


WALLED_MM = 60.0  # a container whose walls rise this far above its floor (the basket; not a bowl or plate)
RIM_RELEASE_CLEAR_MM = 15.0  # how far above such walls a rim grasp's fingers let go
RIM_PAD_DEPTH_MM = 28.0  # a rim grasp's pads reach this far below the rim (sim.oracle.skills.rim_grasp: 28 mm tips the bowl least)


def hang_mm(obj: CatalogEntry) -> float:
    """How far the held object's bottom hangs below the tool point, for a grasp made as above
    (`pick`) or by the rim (`rim_pick`)."""
    if obj.grasp == "rim":
        return obj.height_mm - RIM_PAD_DEPTH_MM + skills.PAD_BELOW_TCP_MM
    return grasp_height_mm(obj, 0.0)


def resting_bottom_mm(obj: CatalogEntry, target: TargetView) -> float:
    """Where the object's bottom is, from the estimate: the box centres triangulate near the
    object's middle, so half its catalog height below; never below the table."""
    assert target.position_mm is not None
    return max(0.0, target.position_mm[2] - obj.height_mm / 2)


def _located(t: TargetView | None) -> bool:
    return t is not None and t.located and t.position_mm is not None and t.offset_mm is not None


def _not_located(inputs: ExecutorInput) -> Proposal:
    """No estimate: the arm may hide the target from a camera, so take it home (out of the
    views) and end the attempt, so that the next attempt locates the target again. Without any
    target line (a subgoal with no target: nothing was located), end the attempt as is."""
    if inputs.target is None:
        return {"assessment": "no target position was given for this step and I cannot ground it myself; "
                              "ending the attempt", "done": True}
    return {"assessment": f"the {words(inputs.target.label)} is not located in the camera views; moving the arm "
                          "home, out of the cameras' way, so it can be located again", "done": True,
            "command": {"actions": [{"type": "home"}]}, "expect": "the arm out of the views"}


def rim_offset(inputs: ExecutorInput, obj: CatalogEntry) -> tuple[float, float]:
    """Where the tool holds a rim-gripped vessel, from its centre (mm, xy): the rim point along
    the fingers' axis, on the side its larger component points positive (+x, or +y when the
    axis runs nearer y). One fixed rule, so
    that carrying it, the Executor knows the vessel's centre is the tool minus this offset."""
    axis = rpy_to_matrix(inputs.robot.tool_rpy_deg)[:, 1]
    n = max(1e-9, float(math.hypot(axis[0], axis[1])))
    ux, uy = axis[0] / n, axis[1] / n
    if (ux if abs(ux) >= abs(uy) else uy) < 0:  # by the larger component: stable under small turns
        ux, uy = -ux, -uy
    return ux * obj.rim_radius_mm, uy * obj.rim_radius_mm


def rim_pick(inputs: ExecutorInput, obj: CatalogEntry, t: TargetView,
             lift: Sequence[tuple[float, float, float]] = ((0.0, 0.0, 100.0),)) -> Proposal:
    """A vessel too wide for the fingers (bowls, the ramekin, mugs), held by its wall: one finger
    inside, one outside (the geometry of `sim.oracle.skills.rim_grasp`). First cycle: open to the
    wall plus 32 mm, rise clear, travel over the rim point along the fingers' axis from the
    estimated centre (`rim_offset`); next: descend until the pads' bottom is `RIM_PAD_DEPTH_MM`
    below the rim, close, then the `lift` moves (straight up 100 mm unless told). The rim's radius,
    height and wall are the catalog's (prior knowledge)."""
    assert t.position_mm is not None and t.offset_mm is not None
    r = inputs.robot
    tx, ty, tz = r.tool_pos_mm
    bottom = resting_bottom_mm(obj, t)
    rim_top = bottom + obj.height_mm
    cx, cy = tx + t.offset_mm[0], ty + t.offset_mm[1]
    ox, oy = rim_offset(inputs, obj)
    px, py = cx + ox, cy + oy
    width = min(skills.MAX_OPEN_MM, obj.wall_mm + 32.0)
    dx, dy = px - tx, py - ty
    clear_z = max(TRAVEL_Z_MM, rim_top + skills.TRAVEL_CLEAR_MM)
    if math.hypot(dx, dy) > XY_TOL_MM or r.gripper_width_mm < width - 3.0:
        actions: list[dict[str, Any]] = [{"type": "gripper", "state": "open", "width_mm": round(width, 1)}]
        if tz < clear_z - Z_TOL_MM:
            actions += _moves((0, 0, clear_z - tz))
        actions += _moves((dx, dy, 0.0))
        return {"assessment": f"the {words(obj.name)} is too wide to span; moving over its rim, "
                              f"{obj.rim_radius_mm:.0f} mm from the estimated centre", "done": False,
                "command": {"actions": actions}, "expect": "one finger over the inside of the wall, one outside"}
    gz = rim_top - RIM_PAD_DEPTH_MM + skills.PAD_BELOW_TCP_MM
    actions = _moves((0, 0, gz - tz)) if abs(gz - tz) > Z_TOL_MM else []
    actions += [{"type": "gripper", "state": "close"}] + [a for move in lift for a in _moves(move)]
    return {"assessment": f"over the rim of the {words(obj.name)}; descending onto its wall, closing, lifting",
            "done": False, "command": {"actions": actions}, "expect": "the vessel held by its rim, lifted"}


LINE_MARGIN_MM = 20.0
"""How far past the yellow line the estimate must be before the grasp starts: the estimate's error
(a few mm) with room to spare; the belt only carries the target farther while the arm comes."""
MAX_WAIT_S = SafetyEnvelope().max_wait_s
MAX_ACTIONS = SafetyEnvelope().max_actions


def line_belt(instruction: str) -> ConveyorSpec | None:
    """The belt, with its yellow line, of the task whose instruction `instruction` is (None: no
    task's belt has a line under this instruction). The line's place and the belt's speed and
    direction are facts of the task's definition, the same on every seed, as a fixture's yaw is."""
    from sim.tasks import list_tasks

    for task in list_tasks():
        belt = task.conveyor
        if task.instruction == instruction and belt is not None and belt.line_mm is not None:
            return belt
    return None


def wait_for_line(inputs: ExecutorInput, obj: CatalogEntry) -> Proposal | None:
    """Before a grasp on a belt with a yellow line: when the target's estimate is not yet
    `LINE_MARGIN_MM` past the line, take the arm home (out of the views) and wait for the belt to
    carry it there (at the belt's speed; at most one batch of waits), then end the attempt so
    that the next one locates it afresh (the estimate is kept within an attempt and goes stale
    while the target rides). None: no line, or the target is past it."""
    belt, t = line_belt(inputs.instruction), inputs.target
    if belt is None or belt.line_mm is None or t is None or t.position_mm is None or not belt.speed_mm_s > 0:
        return None
    along = belt.along_of((t.position_mm[0], t.position_mm[1]))
    short = belt.line_mm + LINE_MARGIN_MM - along
    if short <= 0.0:
        return None
    seconds = short / belt.speed_mm_s
    n = min(MAX_ACTIONS - 1, math.ceil(seconds / MAX_WAIT_S))
    each = round(min(MAX_WAIT_S, seconds / n + 0.05), 1)
    label = words(obj.name)
    where = f"{belt.line_mm - along:.0f} mm upstream of" if along < belt.line_mm else \
        f"only {along - belt.line_mm:.0f} mm past"
    return {"assessment": f"the {label} is {where} the yellow line (estimate) and must be picked up downstream of "
                          f"it: waiting {n * each:.0f} s for the belt to carry it {min(short, n * each * belt.speed_mm_s):.0f}"
                          " mm on, then ending the attempt so that it is located again", "done": True,
            "command": {"actions": [{"type": "home"}] + [{"type": "wait", "seconds": each}] * n},
            "expect": f"the {label} past the yellow line"}


def split_moves(actions: list[dict[str, Any]], limit_mm: float = MAX_MOVE_MM) -> list[dict[str, Any]]:
    """Moves longer than the controller's per-move limit, as several shorter ones."""
    out: list[dict[str, Any]] = []
    for a in actions:
        if a["type"] == "move" and a["distance_mm"] > limit_mm:
            n = math.ceil(a["distance_mm"] / limit_mm)
            out += [a | {"distance_mm": round(a["distance_mm"] / n, 1)} for _ in range(n)]
        else:
            out.append(a)
    return out


def pick(inputs: ExecutorInput, obj: CatalogEntry,
         rim_lift: Sequence[tuple[float, float, float]] = ((0.0, 0.0, 100.0),)) -> Proposal:
    """Approach the estimate, descend to the catalog grasp height, close; lift once held.
    `rim_lift`: the moves after a rim grasp closes (`rim_pick`)."""
    r, t = inputs.robot, inputs.target
    tx, ty, tz = r.tool_pos_mm
    label = words(obj.name)
    held_xy = max(HELD_XY_MM, obj.rim_radius_mm + 20.0) if obj.grasp == "rim" else HELD_XY_MM
    near = _located(t) and t is not None and t.offset_mm is not None and math.hypot(*t.offset_mm[:2]) < held_xy
    if r.holding:
        if _located(t) and not near:
            return {"assessment": f"holding something, but the {label} is located away from the gripper; "
                                  "releasing it", "done": False,
                    "command": {"actions": [{"type": "gripper", "state": "open"}] + _moves((0, 0, 60.0))},
                    "expect": "the gripper empty"}
        lift_z = min(TRAVEL_Z_MM + hang_mm(obj), MAX_CARRY_Z_MM)
        if tz >= lift_z - Z_TOL_MM:
            return {"assessment": f"holding the {label} clear of the table", "done": True}
        return {"assessment": f"holding the {label}; lifting it", "done": True,
                "command": {"actions": _moves((0, 0, lift_z - tz))}, "expect": "the object rises with the gripper"}
    opened = r.gripper_width_mm >= obj.width_mm + 15.0 and not r.gripper_closed
    if r.gripper_closed:
        # Closed and not holding (shut on nothing, or blocked on the object's top): the estimate
        # this attempt acted on is wrong or stale (the object may have moved). Open, back off, and
        # end the attempt so that the next one locates it again. A box the fingers stopped on (its
        # top, or its long side across them: they stayed wider than it) turns the wrist on too.
        rise = max(0.0, TRAVEL_Z_MM - tz)
        back_off = [{"type": "gripper", "state": "open"}] + _moves((0, 0, rise))
        why = "the estimate I used is wrong or stale"
        if obj.shape == "box" and (stopped_on(inputs, obj) or r.gripper_width_mm > obj.width_mm + 10.0):
            delta, goal = next_grasp_yaw(inputs)
            back_off.append(_rotate_z(delta))
            why = (f"the fingers stopped on the box (it may lie turned across them); turning the wrist {delta:+.0f} "
                   f"deg (fingers at {goal:+.0f} deg)")
        return {"assessment": f"the gripper closed without the {label}: {why}; opening and backing off", "done": True,
                "command": {"actions": back_off}, "expect": "the gripper open above the scene"}
    if not _located(t):
        return _not_located(inputs)
    assert t is not None and t.offset_mm is not None
    waiting = wait_for_line(inputs, obj)
    if waiting is not None:
        return waiting
    if obj.grasp == "rim":
        return rim_pick(inputs, obj, t, rim_lift)
    dx, dy, _ = t.offset_mm
    dist = math.hypot(dx, dy)
    actions: list[dict[str, Any]] = []
    if dist > XY_TOL_MM:
        if not opened:
            actions.append({"type": "gripper", "state": "open"})
        if tz < TRAVEL_Z_MM - Z_TOL_MM:
            actions += _moves((0, 0, TRAVEL_Z_MM - tz))
        actions += _moves((dx, dy, 0.0))
        return {"assessment": f"the {label} is {dist:.0f} mm away ({t.label} estimate); moving above it",
                "done": False, "command": {"actions": actions}, "expect": "tool above the object"}
    if not opened:
        return {"assessment": "above the object but the gripper is not open", "done": False,
                "command": {"actions": [{"type": "gripper", "state": "open"}] + _moves((0, 0, max(0.0, TRAVEL_Z_MM - tz)))}}
    turn = wrist_turn(inputs, obj)
    if turn is not None:
        return turn
    gz = grasp_height_mm(obj, resting_bottom_mm(obj, t))
    actions = _moves((0, 0, gz - tz)) if abs(tz - gz) > Z_TOL_MM else []
    actions.append({"type": "gripper", "state": "close"})
    return {"assessment": f"above the {label}; descending to {gz:.0f} mm and closing", "done": False,
            "command": {"actions": actions}, "expect": "the object between the closed fingers"}


GRASP_YAWS_DEG = (0.0, 45.0, -45.0)
"""The wrist turns a box grasp tries, about the tool's z from the home finger axis (world y): a box
gives no orientation in its camera boxes, so a long box turned across the fingers (its extent
along them over the opening: the pudding 80 x 46 mm turned 54 deg spans 92 mm) stops the descent
on its top; the next descent turns the wrist 45 deg on, and one of the three leaves the box at most
22.5 deg off its short side (the pudding then spans 73 mm)."""


def finger_yaw_deg(inputs: ExecutorInput) -> float:
    """The fingers' closing axis from world y, about z (measured), in [-90, 90)."""
    axis = rpy_to_matrix(inputs.robot.tool_rpy_deg)[:, 1]
    return (math.degrees(math.atan2(-axis[0], axis[1])) + 90.0) % 180.0 - 90.0


def next_grasp_yaw(inputs: ExecutorInput) -> tuple[float, float]:
    """(turn, fingers' yaw after it), degrees: the next of `GRASP_YAWS_DEG` after the one the
    fingers are nearest now (measured)."""
    now = finger_yaw_deg(inputs)
    k = min(range(len(GRASP_YAWS_DEG)), key=lambda j: abs((now - GRASP_YAWS_DEG[j] + 90.0) % 180.0 - 90.0))
    goal = GRASP_YAWS_DEG[(k + 1) % len(GRASP_YAWS_DEG)]
    return (goal - now + 90.0) % 180.0 - 90.0, goal


def _rotate_z(delta_deg: float) -> dict[str, Any]:
    return {"type": "rotate", "axis": "+z" if delta_deg > 0 else "-z", "angle_deg": round(abs(delta_deg), 1)}


def stopped_on(inputs: ExecutorInput, obj: CatalogEntry) -> bool:
    """Whether this attempt's last descent stopped on the box itself (measured: "stalled against"
    it) with no wrist turn since."""
    if obj.shape != "box":
        return False
    blocked = [i for i, h in enumerate(inputs.history) if f"stalled against {obj.name}" in h]
    turned = [i for i, h in enumerate(inputs.history)
              if any(f"rotate {a}" in h.split("| measured")[0] for a in ("+z", "-z"))]
    return bool(blocked) and not (turned and turned[-1] > blocked[-1])


def wrist_turn(inputs: ExecutorInput, obj: CatalogEntry) -> Proposal | None:
    """After a descent that stopped on the box (`stopped_on`), turn the wrist to the next of
    `GRASP_YAWS_DEG` (rising to the travel height first); None otherwise."""
    if not stopped_on(inputs, obj):
        return None
    delta, goal = next_grasp_yaw(inputs)
    tz = inputs.robot.tool_pos_mm[2]
    actions = _moves((0, 0, TRAVEL_Z_MM - tz)) if tz < TRAVEL_Z_MM - Z_TOL_MM else []
    actions.append(_rotate_z(delta))
    return {"assessment": f"the last descent stopped on the {words(obj.name)}'s top: it may lie turned across the "
                          f"fingers; turning the wrist {delta:+.0f} deg (fingers at {goal:+.0f} deg) and trying again",
            "done": False, "command": {"actions": actions}, "expect": "the fingers turned over the object"}


MOVED_AWAY = "is no longer where it was located in the camera views"
FULL_OPEN_MM = SafetyEnvelope().max_gripper_width_mm  # what a plain "open" gives (the controller's limit)
RELEASE_CLEAR_MM = 10.0
"""A release opens the fingers this far beyond what they hold on either side, not all the way: in a
basket (114 mm inside) fully open fingers reach within 7 mm of its walls, so a receiver estimate
off by more (a tall basket's box centres fall 15-20 mm outwards) jams a finger on the wall and the
object stays in the hand."""
MAX_WAITS = 2


def place(inputs: ExecutorInput, obj: CatalogEntry, receiver: CatalogEntry, relation: str,
          looks_over: Callable[[], bool] = lambda: True) -> Proposal:
    """Carry the held object over the receiver's estimate, lower it to the receiver's floor
    (catalog), release and retreat; done with the release. `looks_over()`: whether the images
    still show the receiver where it was located, checked before letting go; when they do not
    (it moved since), wait for a new estimate (a Monitor alert makes the harness locate again),
    and after `MAX_WAITS` waits end the attempt so that the next one locates it."""
    r, t = inputs.robot, inputs.target
    tx, ty, tz = r.tool_pos_mm
    label, rec = words(obj.name), words(receiver.name)
    hang = hang_mm(obj)
    carry_z = min(TRAVEL_Z_MM + hang, MAX_CARRY_Z_MM)
    if not r.holding:
        over = _located(t) and t is not None and t.offset_mm is not None and \
            math.hypot(*t.offset_mm[:2]) < min(receiver.inner_half_mm or (40.0, 40.0))
        if over and not r.gripper_closed:
            retreat = max(0.0, TRAVEL_Z_MM - tz)
            cmd = {"actions": _moves((0, 0, min(retreat, MAX_MOVE_MM)))} if retreat > Z_TOL_MM else None
            return {"assessment": f"released the {label} over the {rec}", "done": True,
                    **({"command": cmd} if cmd else {})}
        return {"assessment": f"the {label} is not in the gripper, so it cannot be placed from here", "done": True}
    if not _located(t):
        return _not_located(inputs)
    assert t is not None and t.offset_mm is not None and t.position_mm is not None
    rec_top = max(0.0, t.position_mm[2] - receiver.height_mm / 2) + receiver.height_mm
    carry_z = min(max(carry_z, rec_top + 40.0 + hang), MAX_CARRY_Z_MM)  # clear of a tall receiver (the cabinet)
    dx, dy, _ = t.offset_mm
    if obj.grasp == "rim":  # the vessel's centre, not the tool, goes over the receiver
        ox, oy = rim_offset(inputs, obj)
        dx, dy = dx + ox, dy + oy
    if math.hypot(dx, dy) > XY_TOL_MM * 1.5:
        actions = _moves((0, 0, carry_z - tz)) if tz < carry_z - Z_TOL_MM else []
        actions += _moves((dx, dy, 0.0))
        return {"assessment": f"carrying the {label} towards the {rec}", "done": False,
                "command": {"actions": actions}, "expect": "the object above the receiver"}
    if not looks_over():
        waited = sum(MOVED_AWAY in h for h in inputs.history)
        if waited >= MAX_WAITS:
            return {"assessment": f"the {rec} {MOVED_AWAY} and no new estimate came; ending the attempt so it is "
                                  "located again", "done": True}
        return {"assessment": f"the {rec} {MOVED_AWAY}: it has moved since it was located; waiting for a new "
                              "estimate", "done": False, "command": {"actions": [{"type": "wait", "seconds": 1.0}]},
                "expect": "a new estimate of the receiver"}
    rec_bottom = max(0.0, t.position_mm[2] - receiver.height_mm / 2)
    release_z = rec_bottom + receiver.floor_top_mm + 12.0 + hang
    if obj.grasp == "rim" and receiver.inner_half_mm is not None and \
            receiver.height_mm - receiver.floor_top_mm > WALLED_MM:
        # fingers on a vessel's outer wall are the widest thing carried: keep them above a walled
        # receiver's rim (the basket) and let the vessel drop the rest of the way, inside its walls
        release_z = max(release_z, rec_top + RIM_RELEASE_CLEAR_MM + skills.PAD_BELOW_TCP_MM)
    actions = _moves((0, 0, release_z - tz)) if abs(release_z - tz) > Z_TOL_MM else []
    width = r.gripper_width_mm + 2 * RELEASE_CLEAR_MM
    actions.append({"type": "gripper", "state": "open"} if width >= FULL_OPEN_MM else
                   {"type": "gripper", "state": "open", "width_mm": round(width, 1)})
    actions += _moves((0, 0, 80.0))
    return {"assessment": f"above the {rec}; lowering and releasing", "done": True,
            "command": {"actions": actions}, "expect": f"the object rests {relation} the receiver"}

