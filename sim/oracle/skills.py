"""Physical skill recipes for the oracle's Executor: pure functions from base-frame estimates (mm)
and the current tool pose to sequences of mid-level moves.

Each recipe returns a list of `Step`s: `Move` (a relative tool translation, base frame, mm),
`Rotate` (about a base axis through the tool point, degrees, right-hand rule), `Grip` (finger
width, mm; 0 closes until the fingers stall on what they hold) and `Wait`. `robot_steps` turns
them into the harness's RobotSteps (what tests/sim/test_fixture_skills.py executes on the real
arm); `action_dicts` into the action JSON vocabulary the Executor proposes (moves split per base
axis, interleaved in short chunks so a diagonal move stays close to its line).

Conventions: `ToolPose.finger_axis` is the fingers' closing axis (the tool's y) in the base
frame; the finger pads span from 5 mm below the tool point to 31 mm above it (their centre 13 mm
above); the housing starts 87 mm above the tool point; the fingers open to 86 mm. Every recipe
starts and ends with the tool pointing straight down; the drawer recipes tilt it by 40 deg in
between (see the note before `open_drawer`). Grasps hold by friction (and by the pads pushing on
a handle).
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
AXIS_CHUNK_MM = 10.0  # a tilted slide into a drawer's hook still works as a 10 mm staircase (not as 20 mm)
HOOKED_CHUNK_MM = 20.0  # the pull with the handle hooked (the drawer's slide guides it) and the slide back out
HOOK_CLEARANCE_MM = 4.0  # the closing push starts with the pads this far from the handle bar
DRAWER_HOOK_WIDTH_MM = 30.0  # finger gap while hooking a handle (wider, the outer pad meets the table at the bottom drawer)
DRAWER_HOOK_H_MM = 10.0  # where on the inner pad (height above the tool point) the bar's top edge sits
DRAWER_INSERT_MM = 80.0  # the tilted hand slides this far along its axis into the hook
TURN_ABOVE_MM = 60.0  # the drawer recipes turn and tilt the tool this far above where they go down to
DRAWER_TRAVEL_ABOVE_MM = 110.0  # the drawer recipes travel this far above the handle (the cabinet's top is 40 mm over the top one)
DRAWER_TRAVEL_MIN_Z_MM = 290.0  # ... and no lower than this (over the 222 mm cabinet with the housing's 87 mm)
HOOK_BEYOND_MM = 4.0  # the inner pad comes down this far beyond the bar (towards the cabinet) ...
HOOK_ABOVE_MM = 3.0  # ... and this far above its top edge (estimates 5 mm off either way still hook it)


@dataclass(frozen=True)
class Move:
    delta_mm: Vec3
    speed_mm_s: float = MOVE_SPEED_MM_S
    chunk_mm: float | None = None  # a slow diagonal move's staircase step (None: the caller's default)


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
#
# LIBERO's cabinet stacks its three handles exactly above one another, 73 mm apart, and the
# fingers reach 92 mm up from the tool point: with the tool straight down, a finger behind a lower
# drawer's bar is also behind the bar above (and drags that drawer out too), and the housing (87 mm
# up, 45 mm either side along the closing axis) cannot pass under the upper bar. So both drawer
# recipes tilt the tool (`tilt_deg`, 40) about the horizontal axis across the pull, its tip
# towards the cabinet: everything above the pads leans back towards the robot, clear of the bars
# above. Worked out in the pull plane (along the pull, z) and proven on all three drawers.


def _tilt_frame(pull_dir: VecLike, tilt_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For a tool tilted by `tilt_deg` with its tip towards the cabinet (against `pull_dir`):
    the pull unit u, the tilt axis k (base frame, right-hand rule), and in the pull plane
    (s = towards the cabinet, z) the hand's across-axis c and up-the-tool axis up; plus the tool
    axis a (towards the tip) in the base frame."""
    u = _flat_unit(pull_dir)
    phi = math.radians(tilt_deg)
    k = np.cross([0.0, 0.0, 1.0], u)
    c = np.array([math.cos(phi), math.sin(phi)])
    up = np.array([-math.sin(phi), math.cos(phi)])
    a = -u * math.sin(phi) + np.array([0.0, 0.0, -math.cos(phi)])
    return u, k, c, up, a


def _tilted_approach(tool: ToolPose, target: np.ndarray, closing_dir: np.ndarray, k: np.ndarray, tilt_deg: float,
                     clear_z_mm: float, width_mm: float) -> list[Step]:
    """Set the fingers, go to the travel height `clear_z_mm` (up or down: far out, the arm reaches
    less high), travel over `target`, go down to 60 mm above it, turn the closing axis onto
    `closing_dir`, tilt about `k` and go straight down to it (turning low over the target keeps
    the arm within reach and away from the base, where a turn can run into a joint limit)."""
    steps: list[Step] = [Grip(width_mm)]
    p = _v(tool.pos_mm).copy()
    if abs(p[2] - clear_z_mm) > 0.5:
        steps.append(Move((0.0, 0.0, clear_z_mm - p[2])))
        p[2] = clear_z_mm
    steps.append(Move((float(target[0] - p[0]), float(target[1] - p[1]), 0.0)))
    turn_z = min(p[2], float(target[2]) + TURN_ABOVE_MM)  # turn low: far out, the arm reaches less high
    if p[2] - turn_z > 0.5:
        steps.append(Move((0.0, 0.0, turn_z - p[2]), SLOW_MM_S))
    yaw = yaw_to_align(tool.finger_axis, closing_dir)
    if abs(yaw) > 0.5:
        steps.append(Rotate((0.0, 0.0, 1.0), yaw))
    steps.append(Rotate(_tup(k), tilt_deg))
    steps.append(Move((0.0, 0.0, float(target[2] - turn_z)), SLOW_MM_S))
    return steps


def open_drawer(handle_mm: VecLike, pull_dir: VecLike, tool: ToolPose, pull_mm: float = 156.0, bar_depth_mm: float = 16.0,
                bar_height_mm: float = 16.0, tilt_deg: float = 40.0) -> list[Step]:
    """Open a drawer by hooking one finger behind its handle bar and pulling along `pull_dir`.

    The fingers open to 30 mm with their closing axis along `pull_dir`; the tool tilts (see the
    note above) and comes down on the robot's side of the handle to a pre-pose 80 mm back along
    its axis, then slides along its axis (down and towards the cabinet) until the inner pad's face
    is 4 mm beyond the bar's top edge and 3 mm over it; it pulls `pull_mm` + 4 along `pull_dir`
    (LIBERO counts a drawer open beyond 140 mm; its slide stops at 160; the drawer comes out
    ~150 mm), slides back out along its axis, straightens and rises.

    Assumes: `handle_mm` is the bar's centre (within ~4 mm along `pull_dir` and in height, ~15 mm
    along the bar); the bar runs horizontally across `pull_dir` (the drawer's opening direction,
    horizontal, out of the cabinet), `bar_depth_mm` deep and `bar_height_mm` high; the gap
    between the bar and the drawer front is at least 28 mm (the converted cabinet leaves 30); the
    posts leave 22 mm along the bar for the finger. Placement (measured): cabinet drawers facing
    the robot at 560-700 mm ahead and 150-250 mm to a side all work; straight ahead (|y| < ~100
    mm) the tilted tool lines up with the forearm at the bottom drawer (joint 5 at 0, the wrist
    singularity) and the arm cannot straighten it there."""
    u, k, c, up, a = _tilt_frame(pull_dir, tilt_deg)
    h = _v(handle_mm)
    width = DRAWER_HOOK_WIDTH_MM
    # in the pull plane (s towards the cabinet, z): the inner pad's face (c = width / 2), 10 mm up it, at q
    q = np.array([bar_depth_mm / 2 + HOOK_BEYOND_MM, bar_height_mm / 2 + HOOK_ABOVE_MM])
    t = q - (width / 2) * c - DRAWER_HOOK_H_MM * up
    tcp = h - u * t[0]
    tcp[2] = h[2] + t[1]
    pre = tcp - a * DRAWER_INSERT_MM
    steps = _tilted_approach(tool, pre, u, k, tilt_deg, max(h[2] + DRAWER_TRAVEL_ABOVE_MM, DRAWER_TRAVEL_MIN_Z_MM), width)
    steps.append(Move(_tup(a * DRAWER_INSERT_MM), SLOW_MM_S))
    steps.append(Move(_tup(u * (pull_mm + HOOK_BEYOND_MM)), SLOW_MM_S, HOOKED_CHUNK_MM))
    steps.append(Move(_tup(-a * DRAWER_INSERT_MM), SLOW_MM_S, HOOKED_CHUNK_MM))
    # straighten before rising: low and tilted, the arm is near its wrist singularity (joint 5 at 0)
    steps += [Rotate(_tup(k), -tilt_deg), Move((0.0, 0.0, TRAVEL_CLEAR_MM))]
    return steps


def close_drawer(handle_mm: VecLike, pull_dir: VecLike, opening_mm: float, tool: ToolPose, overshoot_mm: float = 3.0,
                 bar_depth_mm: float = 16.0, tilt_deg: float = 40.0) -> list[Step]:
    """Push a drawer that is `opening_mm` out back in by its handle bar with the closed fingers,
    from the robot's side, until it is `overshoot_mm` past its zero (LIBERO counts it closed only
    past zero, qpos > 0; LIBERO's cabinet stops each drawer at +1.7 mm, against its shelf), then
    back off 10 mm, rise and straighten.

    The fingers close fully first (at their stop they cannot be pushed in, unlike an open finger,
    which the 15 N grip actuator lets yield), their closing axis across `pull_dir`; the tool tilts
    (see the note above) and comes straight down with the pads' lowest front corner 4 mm out from
    the bar at the bar's mid-height.

    Assumes `handle_mm` is the bar's present centre (within ~3 mm along `pull_dir`: an estimate
    that far towards the robot leaves the drawer that far short of closed; ~5 mm in height),
    `pull_dir` the drawer's opening direction, and nothing but the open drawer on the robot's side
    of the handle."""
    u, k, c, up, _ = _tilt_frame(pull_dir, tilt_deg)
    h = _v(handle_mm)
    q = np.array([-(bar_depth_mm / 2 + HOOK_CLEARANCE_MM), 0.0])
    t = q - PAD_HALF_WIDTH_MM * c + PAD_BELOW_TCP_MM * up  # the corner (c = 11, h = -5) at q
    tcp = h - u * t[0]
    tcp[2] = h[2] + t[1]
    across = np.array([-u[1], u[0], 0.0])
    steps = _tilted_approach(tool, tcp, across, k, tilt_deg, max(h[2] + DRAWER_TRAVEL_ABOVE_MM, DRAWER_TRAVEL_MIN_Z_MM), 0.0)
    steps.append(Move(_tup(-u * (HOOK_CLEARANCE_MM + opening_mm + overshoot_mm)), SLOW_MM_S))
    steps += [Move(_tup(u * 10.0), SLOW_MM_S), Move((0.0, 0.0, 80.0)), Rotate(_tup(k), -tilt_deg)]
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
_ALIGNED = math.cos(math.radians(0.5))


def _axis_rotation(k: int, angle_deg: float) -> dict[str, Any]:
    return {"type": "rotate", "axis": _AXES[k][0 if angle_deg > 0 else 1], "angle_deg": round(abs(angle_deg), 1)}


def _rotation_dicts(axis: np.ndarray, angle_deg: float) -> list[dict[str, Any]]:
    """A rotation by `angle_deg` about `axis` (base frame, through the tool point) as rotations
    about base axes. Along a base axis (within 0.5 deg): one. About a horizontal axis k at angle
    psi from +x (a drawer's tilt when the cabinet stands at any yaw): Rz(psi) Rx(angle) Rz(-psi),
    which is exactly the rotation about k, as three (turn about z by -psi, tilt about x, turn
    back; k's sign chosen so that |psi| <= 90). Any other axis is refused: no recipe needs one, and rounding it would silently tilt
    the tool in the wrong plane."""
    a = axis / float(np.linalg.norm(axis))
    k = int(np.argmax(np.abs(a)))
    if abs(a[k]) >= _ALIGNED:
        return [_axis_rotation(k, angle_deg if a[k] > 0 else -angle_deg)]
    if abs(a[2]) > 1e-6:
        raise ValueError(f"rotation axis {np.round(a, 3).tolist()} is neither a base axis nor horizontal")
    if a[0] < 0:  # about -k by -angle: the same rotation, with |psi| <= 90 (one action turns at most 90 deg)
        a, angle_deg = -a, -angle_deg
    psi = math.degrees(math.atan2(a[1], a[0]))
    return [_axis_rotation(2, -psi), _axis_rotation(0, angle_deg), _axis_rotation(2, psi)]


def action_dicts(steps: Sequence[Step]) -> list[dict[str, Any]]:
    """The action JSON vocabulary for a recipe: moves along base axes (a diagonal move split into
    chunks of at most `AXIS_CHUNK_MM` (or the move's `chunk_mm`) per axis, interleaved: the staircase strays from the line
    by less than a chunk), rotations about base axes (a tilt about a horizontal axis between
    them as three exact ones, `_rotation_dicts`), gripper widths, waits."""
    out: list[dict[str, Any]] = []
    for s in steps:
        if isinstance(s, Move):
            d = _v(s.delta_mm)
            n = max(1, math.ceil(float(np.max(np.abs(d))) / (s.chunk_mm or AXIS_CHUNK_MM))) if np.count_nonzero(np.abs(d) >= 0.5) > 1 else 1
            for _ in range(n):
                for k in range(3):
                    v = float(d[k]) / n
                    if abs(d[k]) >= 0.5:
                        out.append({"type": "move", "axis": _AXES[k][0 if v > 0 else 1], "distance_mm": round(abs(v), 1)})
        elif isinstance(s, Rotate):
            out += _rotation_dicts(_v(s.axis), s.angle_deg)
        elif isinstance(s, Grip):
            out.append({"type": "gripper", "state": "close" if s.width_mm <= 0 else "open",
                        **({"width_mm": round(s.width_mm, 1)} if s.width_mm > 0 else {})})
        else:
            out.append({"type": "wait", "seconds": s.seconds})
    return out
