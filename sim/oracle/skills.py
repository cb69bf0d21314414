"""Physical skill recipes for the oracle's Executor: pure functions from base-frame estimates (mm)
and the current tool pose to sequences of mid-level moves.

Each recipe returns a list of `Step`s: `Move` (a relative tool translation, base frame, mm),
`Rotate` (about a base axis through the tool point, degrees, right-hand rule), `Grip` (finger
width, mm; 0 closes until the fingers stall on what they hold) and `Wait`. `robot_steps` turns
them into the harness's RobotSteps (what tests/sim/test_fixture_skills.py executes on the real
arm); `action_dicts` into the action JSON vocabulary the Executor proposes (moves split per base
axis, interleaved in short chunks so a diagonal move stays close to its line).

Conventions shared by every recipe: the tool points straight down; `ToolPose.finger_axis` is the
fingers' closing axis (the tool's y) in the base frame; the finger pads span from 5 mm below the
tool point to 31 mm above it (their centre 13 mm above); the housing starts 87 mm above the tool
point; the fingers open to 86 mm. Grasps hold by friction (and by the pads pushing on a handle).

Known limit: the drawer recipes work for the cabinet's TOP drawer only. LIBERO stacks the three
handles exactly above one another, 73 mm apart; a finger behind a lower drawer's bar (it reaches
92 mm up) is also behind the bar above and drags that drawer out too, and the housing (45 mm
either side of the tool point along the closing axis) cannot pass under the upper bar. Lower
drawers need a tilted tool (fingers leaning towards the robot) and a diagonal approach.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.robot import GripperStep, RobotStep, RotateStep, TranslateStep, WaitStep

Vec3 = tuple[float, float, float]
VecLike = Sequence[float] | np.ndarray  # an estimate, mm or a direction

PAD_CENTRE_ABOVE_TCP_MM = 13.0
PAD_BELOW_TCP_MM = 5.0
PAD_HALF_THICK_MM = 4.0
PAD_HALF_WIDTH_MM = 11.0  # across the closing axis
HOUSING_ABOVE_TCP_MM = 87.0
MAX_OPEN_MM = 86.0
TRAVEL_CLEAR_MM = 60.0  # tool point this far above what it approaches while travelling
MOVE_SPEED_MM_S = 80.0
SLOW_MM_S = 40.0
TURN_SPEED_DEG_S = 30.0
AXIS_CHUNK_MM = 20.0
HOOK_CLEARANCE_MM = 4.0  # the hooking pad comes down this far beyond the handle bar
FINGER_THICK_MM = 20.0  # pad (8 mm) and the link outside it (12 mm), along the closing axis
HOUSING_MARGIN_MM = 6.0  # the housing stays this far above what is over a handle


@dataclass(frozen=True)
class Move:
    delta_mm: Vec3
    speed_mm_s: float = MOVE_SPEED_MM_S


@dataclass(frozen=True)
class Rotate:
    axis: Vec3
    angle_deg: float
    speed_deg_s: float = TURN_SPEED_DEG_S


@dataclass(frozen=True)
class Grip:
    width_mm: float


@dataclass(frozen=True)
class Wait:
    seconds: float


Step = Move | Rotate | Grip | Wait


@dataclass(frozen=True)
class ToolPose:
    """Where the tool is: the tool point (mm) and the fingers' closing axis (unit, base frame)."""

    pos_mm: Vec3
    finger_axis: Vec3


def _v(x: VecLike) -> np.ndarray:
    return np.asarray(x, float)


def _flat_unit(d: VecLike) -> np.ndarray:
    v = _v(d).copy()
    v[2] = 0.0
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        raise ValueError(f"direction {tuple(d)} has no horizontal part")
    return v / n


def _tup(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def yaw_to_align(finger_axis: Sequence[float] | np.ndarray, closing_dir: Sequence[float] | np.ndarray) -> float:
    """Degrees to rotate the tool about +z so its closing axis lies along `closing_dir` (either
    sign: the fingers are symmetric); in [-90, 90)."""
    f, c = _flat_unit(finger_axis), _flat_unit(closing_dir)
    err = math.degrees(math.atan2(f[0] * c[1] - f[1] * c[0], f[0] * c[0] + f[1] * c[1]))
    return (err + 90.0) % 180.0 - 90.0


def rotated_axis(finger_axis: Sequence[float] | np.ndarray, yaw_deg: float) -> np.ndarray:
    f = _flat_unit(finger_axis)
    a = math.radians(yaw_deg)
    return np.array([f[0] * math.cos(a) - f[1] * math.sin(a), f[0] * math.sin(a) + f[1] * math.cos(a), 0.0])


def _approach(tool: ToolPose, target_mm: np.ndarray, clear_z_mm: float, closing_dir: VecLike | None,
              width_mm: float) -> tuple[list[Step], np.ndarray]:
    """Open, rise to `clear_z_mm`, turn the fingers' axis onto `closing_dir`, travel over
    `target_mm`, descend to it. Returns the steps and the new finger axis."""
    steps: list[Step] = [Grip(width_mm)]
    p = _v(tool.pos_mm)
    if p[2] < clear_z_mm:
        steps.append(Move((0.0, 0.0, clear_z_mm - p[2])))
        p = np.array([p[0], p[1], clear_z_mm])
    axis = _flat_unit(tool.finger_axis)
    if closing_dir is not None:
        yaw = yaw_to_align(axis, closing_dir)
        if abs(yaw) > 0.5:
            steps.append(Rotate((0.0, 0.0, 1.0), yaw))
            axis = rotated_axis(axis, yaw)
    over = np.array([target_mm[0], target_mm[1], p[2]])
    if float(np.linalg.norm(over - p)) > 0.5:
        steps.append(Move(_tup(over - p)))
    steps.append(Move((0.0, 0.0, float(target_mm[2] - p[2])), SLOW_MM_S))
    return steps, axis


def _retreat(up_mm: float, back: np.ndarray | None = None, width_mm: float = MAX_OPEN_MM * 0.7) -> list[Step]:
    out: list[Step] = [Grip(width_mm)]
    if back is not None:
        out.append(Move(_tup(back), SLOW_MM_S))
    out.append(Move((0.0, 0.0, up_mm)))
    return out


# ---------------------------------------------------------------- drawers


def hook_handle(handle_mm: VecLike, pull_dir: VecLike, tool: ToolPose, bar_depth_mm: float = 16.0,
                clear_above_mm: float | None = None) -> list[Step]:
    """Put one finger behind a drawer's handle bar, from above, the fingers wide open.

    The fingers open fully (86 mm) with their closing axis along `pull_dir`; the inner finger
    (the one on the cabinet's side) comes down into the gap between the bar and the drawer front,
    its pad 4 mm beyond the bar, so a move along `pull_dir` drags the bar with that pad and a move
    against it pushes the drawer front with the finger's outer face. The housing (87 mm above
    the tool point, 45 mm either side along the closing axis) then hangs over the robot's side of
    the handle.

    Assumes: `handle_mm` is the bar's centre (within ~4 mm along `pull_dir`, ~15 mm across it);
    the bar runs horizontally across `pull_dir` (the drawer's opening direction, horizontal,
    pointing out of the cabinet) and is `bar_depth_mm` deep along it; the gap between the bar and
    the drawer front is at least 28 mm (pad 8 mm and link 12 mm thick; the converted cabinet
    leaves 30 mm) and the posts leave 22 mm along the bar; `clear_above_mm` is the top of
    anything over the handle on the robot's side of the drawer front (the handle of the drawer
    above; None for the top drawer): the housing stays 6 mm above it, and the pads reach down
    over the bar as far as that allows."""
    h = _v(handle_mm)
    u = _flat_unit(pull_dir)
    xy = h + u * (MAX_OPEN_MM / 2 - bar_depth_mm / 2 - HOOK_CLEARANCE_MM)
    z = h[2] - PAD_CENTRE_ABOVE_TCP_MM
    if clear_above_mm is not None:
        z = max(z, clear_above_mm + HOUSING_MARGIN_MM - HOUSING_ABOVE_TCP_MM)
    target = np.array([xy[0], xy[1], z])
    steps, _ = _approach(tool, target, max(h[2], clear_above_mm or h[2]) + TRAVEL_CLEAR_MM, u, MAX_OPEN_MM)
    return steps


def open_drawer(handle_mm: VecLike, pull_dir: VecLike, tool: ToolPose, pull_mm: float = 152.0,
                bar_depth_mm: float = 16.0, clear_above_mm: float | None = None) -> list[Step]:
    """Hook the handle (see `hook_handle`), pull it `pull_mm` along `pull_dir` (LIBERO counts a
    drawer open beyond 140 mm; its slide stops at 160; the pad starts 4 mm off the bar, so the
    drawer comes out by `pull_mm` - 4), rise off it.

    Assumes the drawer slides along `pull_dir` (LIBERO's cabinet: the model's -y)."""
    u = _flat_unit(pull_dir)
    steps = hook_handle(handle_mm, u, tool, bar_depth_mm, clear_above_mm)
    steps.append(Move(_tup(u * (pull_mm + HOOK_CLEARANCE_MM)), SLOW_MM_S))
    steps.append(Move((0.0, 0.0, TRAVEL_CLEAR_MM)))
    return steps


def close_drawer(handle_mm: VecLike, pull_dir: VecLike, opening_mm: float, tool: ToolPose, overshoot_mm: float = 3.0,
                 bar_depth_mm: float = 16.0, clear_above_mm: float | None = None) -> list[Step]:
    """Push a drawer that is `opening_mm` out back in by its handle bar with the closed fingers,
    from the robot's side, until it is `overshoot_mm` past its zero (LIBERO counts it closed only
    past zero, qpos > 0; LIBERO's cabinet stops each drawer at +1.7 mm, against its shelf), then
    rise off it.

    The fingers close fully first (at their stop they cannot be pushed in, unlike an open finger,
    which the 15 N grip actuator lets yield), their closing axis across `pull_dir` (so the whole
    hand stays within 11 mm of the bar on the robot's side below the housing, and the housing
    reaches 30 mm either side along `pull_dir`), the pads' side faces 4 mm out from the bar.
    Assumes `handle_mm` is the bar's present centre (within ~3 mm along `pull_dir`: an estimate
    that far towards the robot leaves the drawer that far short of closed), `pull_dir` the
    drawer's opening direction, and (as `hook_handle`) `clear_above_mm` the top of anything over
    the handle on the robot's side. Works for the top and the middle drawer of LIBERO's cabinet;
    for the bottom one, the housing meets the top drawer's handle in the last 15 mm."""
    u = _flat_unit(pull_dir)
    h = _v(handle_mm)
    across = np.array([-u[1], u[0], 0.0])
    xy = h + u * (bar_depth_mm / 2 + HOOK_CLEARANCE_MM + PAD_HALF_WIDTH_MM)
    z = h[2] - PAD_CENTRE_ABOVE_TCP_MM
    if clear_above_mm is not None:
        z = max(z, clear_above_mm + HOUSING_MARGIN_MM - HOUSING_ABOVE_TCP_MM)
    steps: list[Step] = [Grip(0.0)]
    approach, _ = _approach(tool, np.array([xy[0], xy[1], z]), max(h[2], clear_above_mm or h[2]) + TRAVEL_CLEAR_MM, across, 0.0)
    steps += approach[1:]
    steps.append(Move(_tup(-u * (HOOK_CLEARANCE_MM + opening_mm + overshoot_mm)), SLOW_MM_S))
    steps.append(Move((0.0, 0.0, TRAVEL_CLEAR_MM)))
    return steps


# ---------------------------------------------------------------- the stove's knob


def turn_knob(knob_mm: VecLike, ridge_dir: VecLike, tool: ToolPose, angle_deg: float = 45.0,
              ridge_width_mm: float = 25.0, grip_depth_mm: float = 28.0) -> list[Step]:
    """Turn a knob by gripping its ridge and rotating the tool about the vertical through the
    knob's axis, then let go and rise.

    Assumes: `knob_mm` is on the knob's hinge axis (x, y) at the top of the ridge (z); the hinge
    is vertical; `ridge_dir` is the ridge's long horizontal direction (the fingers close across
    it, `ridge_width_mm` wide); the pads reach `grip_depth_mm` down from the ridge's top (LIBERO's
    flat stove: the ridge stands 48 mm over a 12 mm disc, keep the pads off the disc). Positive
    `angle_deg` is counter-clockwise seen from above, LIBERO's turn-on direction for the flat
    stove (on from 0.5 rad = 28.6 deg)."""
    k = _v(knob_mm)
    r = _flat_unit(ridge_dir)
    across = np.array([-r[1], r[0], 0.0])
    pads_bottom = k[2] - grip_depth_mm
    target = np.array([k[0], k[1], pads_bottom + PAD_BELOW_TCP_MM])
    steps, _ = _approach(tool, target, k[2] + TRAVEL_CLEAR_MM, across, ridge_width_mm + 30.0)
    steps += [Grip(0.0), Rotate((0.0, 0.0, 1.0 if angle_deg > 0 else -1.0), abs(angle_deg))]
    steps += _retreat(TRAVEL_CLEAR_MM)
    return steps


def turn_knob_off(knob_mm: VecLike, ridge_dir: VecLike, tool: ToolPose, angle_now_deg: float) -> list[Step]:
    """Turn a knob at `angle_now_deg` back past zero (LIBERO's flat stove is off only below 0;
    its hinge stops at -0.3 deg): `turn_knob` by -(angle_now_deg + 8). Assumes as `turn_knob`;
    `ridge_dir` is the ridge's present direction."""
    return turn_knob(knob_mm, ridge_dir, tool, angle_deg=-(angle_now_deg + 8.0))


# ---------------------------------------------------------------- rims and pushes


def rim_grasp(centre_mm: VecLike, rim_radius_mm: float, rim_top_mm: float, tool: ToolPose,
              wall_mm: float = 5.0, side_dir: VecLike | None = None, depth_mm: float = 28.0,
              lift_mm: float = 100.0) -> list[Step]:
    """Pick a round vessel too wide for the fingers by its wall: one finger inside, one outside,
    closing on the wall from above, then lift `lift_mm`.

    Assumes: `centre_mm` is the vessel's axis (x, y), `rim_radius_mm` the radius of the wall's
    middle at the rim, `rim_top_mm` the rim's height, `wall_mm` the wall thickness; the wall is
    near vertical over the top `depth_mm` (the pads close there: their bottom `depth_mm` below the
    rim). The grasp point is on the rim in `side_dir` from the centre (default: along the
    fingers' present axis, so the tool need not turn; for a mug give the side away from its
    handle). The fingers open to wall + 2 x 16 mm, so the centre estimate must be within ~12 mm
    (tested within 5 mm). A vessel held by its rim tips about the grip under its own weight (LIBERO's
    black bowl ~15 deg, the ramekin ~9, the red mug ~7) but does not slip."""
    c = _v(centre_mm)
    side = _flat_unit(side_dir) if side_dir is not None else _flat_unit(tool.finger_axis)
    wall_pt = c + side * rim_radius_mm
    target = np.array([wall_pt[0], wall_pt[1], rim_top_mm - depth_mm + PAD_BELOW_TCP_MM])
    width = min(MAX_OPEN_MM, wall_mm + 32.0)
    steps, _ = _approach(tool, target, rim_top_mm + TRAVEL_CLEAR_MM, side, width)
    steps += [Grip(0.0), Move((0.0, 0.0, lift_mm), SLOW_MM_S)]
    return steps


def push(centre_mm: VecLike, radius_mm: float, direction: VecLike, distance_mm: float, tool: ToolPose,
         height_mm: float = 10.0, gap_mm: float = 15.0) -> list[Step]:
    """Push a low object (a plate) along the table with the closed fingers: close, travel to
    `gap_mm` behind its edge (opposite `direction`), go down to `height_mm` (tool point; the pads
    reach 5 mm below it, so keep it >= 8 mm off the table), push `distance_mm + gap_mm` along
    `direction`, back off 10 mm and rise.

    Assumes: `radius_mm` is the object's horizontal radius about `centre_mm` in `direction` and
    its edge is at least `height_mm` - 5 mm high (a plate's rim stands 19 mm)."""
    c = _v(centre_mm)
    d = _flat_unit(direction)
    start = c - d * (radius_mm + gap_mm + PAD_HALF_THICK_MM * 2)
    target = np.array([start[0], start[1], height_mm])
    steps: list[Step] = [Grip(0.0)]
    approach, _ = _approach(tool, target, max(tool.pos_mm[2], 80.0), None, 0.0)
    steps += approach[1:]
    steps.append(Move(_tup(d * (distance_mm + gap_mm)), SLOW_MM_S))
    steps += [Move(_tup(-d * 10.0), SLOW_MM_S), Move((0.0, 0.0, TRAVEL_CLEAR_MM))]
    return steps


# ---------------------------------------------------------------- conversions


def robot_steps(steps: Sequence[Step]) -> list[RobotStep]:
    """The harness's RobotSteps for a recipe (what the sim's MotionExecutor runs)."""
    out: list[RobotStep] = []
    for s in steps:
        if isinstance(s, Move):
            out.append(TranslateStep(s.delta_mm, s.speed_mm_s))
        elif isinstance(s, Rotate):
            out.append(RotateStep(s.axis, s.angle_deg, s.speed_deg_s))
        elif isinstance(s, Grip):
            out.append(GripperStep(s.width_mm))
        else:
            out.append(WaitStep(s.seconds))
    return out


_AXES = (("+x", "-x"), ("+y", "-y"), ("+z", "-z"))


def action_dicts(steps: Sequence[Step]) -> list[dict[str, Any]]:
    """The action JSON vocabulary for a recipe: moves along base axes (a diagonal move split into
    chunks of at most 20 mm per axis, interleaved), rotations about a base axis (the recipes only
    turn about z), gripper widths, waits."""
    out: list[dict[str, Any]] = []
    for s in steps:
        if isinstance(s, Move):
            d = _v(s.delta_mm)
            n = max(1, math.ceil(float(np.max(np.abs(d))) / AXIS_CHUNK_MM)) if np.count_nonzero(np.abs(d) >= 0.5) > 1 else 1
            for _ in range(n):
                for k in range(3):
                    v = float(d[k]) / n
                    if abs(v) >= 0.5 / n and abs(d[k]) >= 0.5:
                        out.append({"type": "move", "axis": _AXES[k][0 if v > 0 else 1], "distance_mm": round(abs(v), 1)})
        elif isinstance(s, Rotate):
            a = _v(s.axis)
            k = int(np.argmax(np.abs(a)))
            sign = a[k] * (1 if s.angle_deg > 0 else -1)
            out.append({"type": "rotate", "axis": _AXES[k][0 if sign > 0 else 1], "angle_deg": round(abs(s.angle_deg), 1)})
        elif isinstance(s, Grip):
            out.append({"type": "gripper", "state": "close" if s.width_mm <= 0 else "open",
                        **({"width_mm": round(s.width_mm, 1)} if s.width_mm > 0 else {})})
        else:
            out.append({"type": "wait", "seconds": s.seconds})
    return out
