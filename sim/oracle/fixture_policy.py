"""The perception-mode oracle on LIBERO's fixtures: plans and Executor answers for articulation
goals (open a drawer, turn on the stove), for putting something into a drawer that is still shut,
and for pushing a low object (the plate) to a table region.

Planner (`plan`): one subgoal per fixture action, its `target` the segmentation label a person
looks for (`wooden_cabinet_1_cabinet_middle`: the drawer; `flat_stove_1_button`: the knob);
open-then-pick-then-place for "put X in the drawer"; one push subgoal for a plate that must go
to a table region. Every other goal is left to `sim.oracle.roles.plan` (None here).

Executor (`FixtureExecutor`): on an attempt's first cycle it turns the harness's estimate of the
subgoal's target (`ExecutorInput.target`, triangulated from the Locator's boxes) into a recipe of
`sim.oracle.skills` and plays it out over the following cycles, at most `MAX_ACTIONS` actions a
command (the controller's limit), moves split under its 300 mm limit. Where the recipe needs what
the Locator cannot give, it says what it uses instead:

- Positions: only the estimate, corrected for the bias of a box-centre triangulation of a big
  part with catalog/model priors of that part, in the fixture's frame (`DRAWER_HANDLE_PRIOR`,
  `OPEN_DRAWER_INSIDE_PRIOR`, `KNOB_XY_PRIOR`; `BOWL_ESTIMATE_PRIOR` for the bowl in front of the
  open drawer). The drawers' and the knob's heights are the model's (the fixture stands on the
  table: the same prior as "things rest on the table"). The offsets were measured in libero_goal's
  layout (seeds named with each; `scripts/measure_fixture_priors.py` measures the handles' and
  the knob's), so they are calibrations of that layout's views, not of every scene. A place into a drawer this Executor opened goes by its own pull (`FixtureExecutor.opened`).
- A recipe ends with the arm going home, out of the cameras' way, so the next subgoal's target is
  located unoccluded.
- Orientation: a box gives none, so a drawer's pull direction and the knob's ridge direction come
  from the task's layout (the fixture's placement yaw, `OracleScene.objects[name].yaw_deg`) and
  the model's axis conventions (`sim.fixtures`: a drawer slides along the model's y and opens
  towards -y; the knob's ridge runs along the button body's y, the model's -x at rest).
- A push's destination: a BDDL table region (`main_table_stove_front_region`) is a place in the
  task's definition, not a thing in the images (no Locator can box it): its centre is read from
  the task definition (`region_centre`), like the fixtures' yaw.

It never reads a pose from the simulator. Verifier (`articulation_verdict`): an articulation
subgoal is judged by the articulation's own state (`sim.tasks.judge.check_articulation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harness.geometry import rpy_to_matrix
from harness.roles.inputs import ExecutorInput, TargetView
from harness.roles.subgoal import Subgoal
from sim.catalog import CatalogEntry
from sim.oracle import drawer_grip, perception, skills
from sim.oracle.view import OracleScene

Proposal = dict[str, Any]
MAX_ACTIONS = 8  # the controller's limit per command (harness.safety.SafetyEnvelope.max_actions)
MAX_MOVE_MM = 280.0  # under the controller's 300 mm per move
DRAWER_LEVELS = ("top", "middle", "bottom")
PUSH_CHUNK_MM = 20.0  # a diagonal push as a staircase of 20 mm axis steps (the plate follows the line)

# ---- model priors (mm, in the fixture's frame: x along the drawers' bars, y the model's y) --------
DRAWER_HANDLE_Z_MM = {"top": 179.3, "middle": 105.8, "bottom": 36.6}
"""Height of each handle bar's centre above the cabinet's base (LIBERO's wooden cabinet, converted
model; tests/sim/test_fixture_policy.py checks it against the model)."""
DRAWER_HANDLE_PRIOR: dict[str, tuple[float, float]] = {"top": (18.3, -19.4), "middle": (18.3, -18.7),
                                                        "bottom": (17.3, -18.5)}
"""Handle bar centre minus the triangulated estimate of a shut drawer (its label's box centres),
in the cabinet's frame (x, y): a shut drawer shows only its front, seen obliquely by two fixed
views, so its box centres triangulate behind and beside the bar (measured with
`scripts/measure_fixture_priors.py --seeds 3-9` on libero_goal's turned layout, not the seeds
reported; spread +-2 mm; the hook tolerates +-5 mm along y and +-10 mm along the bar:
`skills.open_drawer`). The height is the model's (`DRAWER_HANDLE_Z_MM`)."""
OPEN_DRAWER_INSIDE_PRIOR: tuple[float, float] = (34.0, 24.7)
"""Where to set a thing down in an open drawer (the middle of its part out of the cabinet, 10 mm
towards the handle from its region's centre) minus the triangulated estimate of the open drawer,
in the cabinet's frame (x, y); measured over seeds 0-5, spread +-2 mm (three views see it)."""
DRAWER_INSIDE_FROM_HANDLE: tuple[float, float] = (6.0, 117.0)
"""Where to set a thing down in an open drawer (10 mm towards the handle from its region's centre,
in the middle of the drawer's part out of the cabinet) from the open drawer's handle bar, in the
cabinet's frame (model)."""
OPENED_MM = 154.0  # how far `skills.open_drawer` brings a drawer out (it pulls 160 mm; measured 147-157)
DRAWER_FLOOR_Z_MM = {"top": 152.0, "middle": 83.0, "bottom": 14.0}
"""Top of each drawer's floor above the cabinet's base (model)."""
KNOB_TOP_ABOVE_BASE_MM = 70.0  # LIBERO's flat stove: the knob's ridge top (a 48 mm ridge on a 12 mm disc, on the base)
KNOB_XY_PRIOR: tuple[float, float] = (-13.6, -5.2)
"""The knob's hinge axis minus the triangulated estimate of its label, in the stove's frame (x, y):
its box centres fall off the hinge towards the ridge's far side (measured with
`scripts/measure_fixture_priors.py --seeds 3-9` on libero_goal's turned layout with the arm at
home, spread +-2 mm)."""
KNOB_TURN_DEG = 45.0  # LIBERO's "on" is 28.6 deg or more (sim.fixtures.KNOB_ON_RAD)
PUSH_TRAVEL_Z_MM = 120.0  # a push travels to its start this high (above the catalog's low objects, within reach far out)
PLATE_RIM_INNER_MM = 45.0  # the plate model's rim: its inner face 45 mm from the centre, standing 0-19 mm
PLATE_PUSH_Z_MM = 16.0  # tool point inside the plate: the pads (5 mm below it) over its 8 mm floor, under its rim's top


def push_from_inside(centre_mm: np.ndarray, direction: np.ndarray, distance_mm: float,
                     tool: skills.ToolPose) -> list[skills.Step]:
    """Push a plate by its rim from inside: close, travel over its centre (low: far out the arm
    reaches less high), go down into it, move along `direction` until the closed fingers meet the
    rim's inner face (`PLATE_RIM_INNER_MM` less the pad) and on by `distance_mm`, back off, rise.
    From inside, nothing behind the plate is in the way (libero_goal: `skills.push` would start
    between the plate and the cabinet's handles, and the housing meets them)."""
    d = direction / max(1e-9, float(np.linalg.norm(direction)))
    p = np.asarray(tool.pos_mm, float)
    steps: list[skills.Step] = [skills.Grip(0.0)]
    if abs(p[2] - PUSH_TRAVEL_Z_MM) > 0.5:
        steps.append(skills.Move((0.0, 0.0, PUSH_TRAVEL_Z_MM - p[2])))
    steps.append(skills.Move((float(centre_mm[0] - p[0]), float(centre_mm[1] - p[1]), 0.0)))
    steps.append(skills.Move((0.0, 0.0, PLATE_PUSH_Z_MM - PUSH_TRAVEL_Z_MM), skills.SLOW_MM_S))
    travel = distance_mm + PLATE_RIM_INNER_MM - skills.PAD_HALF_THICK_MM
    steps.append(skills.Move((float(d[0] * travel), float(d[1] * travel), 0.0), skills.SLOW_MM_S))
    steps += [skills.Move((float(-d[0] * 10.0), float(-d[1] * 10.0), 0.0), skills.SLOW_MM_S),
              skills.Move((0.0, 0.0, skills.TRAVEL_CLEAR_MM))]
    return steps


# ---- labels ----------------------------------------------------------------------------------------
def drawer_of(label: str) -> tuple[str, str] | None:
    """(cabinet instance, level) of a drawer's segmentation label (`wooden_cabinet_1_cabinet_top`)."""
    for level in DRAWER_LEVELS:
        suffix = f"_cabinet_{level}"
        if label.endswith(suffix) and "cabinet" in label[: -len(suffix)]:
            return label[: -len(suffix)], level
    return None


def drawer_region(region: str) -> tuple[str, str] | None:
    """(cabinet instance, level) of a drawer's BDDL region (`wooden_cabinet_1_top_region`)."""
    for level in DRAWER_LEVELS:
        suffix = f"_{level}_region"
        if region.endswith(suffix) and "cabinet" in region:
            return region[: -len(suffix)], level
    return None


def drawer_label(instance: str, level: str) -> str:
    return f"{instance}_cabinet_{level}"


def knob_of(label: str) -> str | None:
    """The stove instance of a knob's label (`flat_stove_1_button`)."""
    return label[: -len("_button")] if label.endswith("_button") and "stove" in label else None


def _words(name: str) -> str:
    return name.replace("_", " ")


def _state_asked(instruction: str, kind: str) -> str:
    text = instruction.lower()
    if kind == "drawer":
        return "closed" if "close" in text or "shut" in text else "open"
    return "off" if "off" in text else "on"


# ---- Planner ---------------------------------------------------------------------------------------
def _open_step(instance: str, level: str) -> dict[str, Any]:
    return {"description": f"open the {level} drawer of the {_words(instance)} by pulling its handle",
            "target": drawer_label(instance, level),
            "success_criterion": f"the {level} drawer is pulled out, open", "expects_holding": None}


def plan(instruction: str, target: str, receiver: str, relation: str, scene: OracleScene) -> dict[str, Any] | None:
    """The plan for a fixture goal, or None for goals `roles.plan` answers (pick then place)."""
    if not receiver:  # an articulation goal: target is its subject
        drawer = drawer_region(target)
        if drawer is not None:
            state = _state_asked(instruction, "drawer")
            if state != "open":
                return None
            return {"rationale": f"oracle plan from the task definition: the {drawer[1]} drawer must be open",
                    "subgoals": [_open_step(*drawer)]}
        if target in scene.objects and "stove" in scene.objects[target].entry.asset:
            if _state_asked(instruction, "stove") != "on":
                return None
            return {"rationale": "oracle plan from the task definition: the stove must be on; its knob turns it on",
                    "subgoals": [{"description": f"turn on the {_words(target)} by its knob",
                                  "target": f"{target}_button",
                                  "success_criterion": "the knob is turned counter-clockwise past its on mark",
                                  "expects_holding": None}]}
        return None
    drawer = drawer_region(receiver)
    if drawer is not None and relation == "in":
        obj = _words(target)
        label = drawer_label(*drawer)
        pick = {"description": f"grasp the {obj} {CLEAR_SIDE} and lift it", "target": target,
                "success_criterion": f"the {obj} is held between the fingers, clear of the table", "expects_holding": True}
        place = {"description": f"put the {obj} into the open {drawer[1]} drawer and release it", "target": label,
                 "success_criterion": f"the {obj} rests inside the {drawer[1]} drawer, released", "expects_holding": False}
        if scene.holding == target:
            steps = [place]
        elif drawer_open(scene, *drawer):
            steps = [pick, place]
        else:
            steps = [_open_step(*drawer), pick, place]
        return {"rationale": f"oracle plan from the task definition: the {obj} goes into the {drawer[1]} drawer, "
                             "which must be opened first", "subgoals": steps}
    entry = scene.objects[target].entry if target in scene.objects else None
    if entry is not None and entry.grasp is None and receiver not in scene.objects and region_centre(receiver) is not None:
        obj = _words(target)
        return {"rationale": f"oracle plan from the task definition: the {obj} cannot be grasped; push it there",
                "subgoals": [{"description": f"push the {obj} along the table to the {_words(receiver)}", "target": target,
                              "success_criterion": f"the {obj} rests in the {_words(receiver)}", "expects_holding": None}]}
    return None


CLEAR_SIDE = "by its rim on the side clear of the open drawer"
"""How the plan for a drawer asks for a vessel's grasp: at a rim point where the gripper stays
clear of the drawer it opened, which reaches out over part of a bowl set in front of the cabinet
(libero_goal; `sim.oracle.drawer_grip`)."""


def drawer_open(scene: OracleScene, instance: str, level: str) -> bool:
    """The Planner's (privileged) look at whether a drawer is open already (LIBERO's threshold)."""
    from sim.tasks.judge import ARTICULATION, DRAWER_JOINTS

    if scene.world is None:
        return False
    q = scene.world.joints.get(f"{instance}/{DRAWER_JOINTS[f'{level}_region']}")
    return q is not None and q < ARTICULATION["wooden_cabinet"]["open"][1]


def region_centre(region: str) -> tuple[float, float] | None:
    """The centre (x, y, mm) of a BDDL table region in the task definitions (the regions of a
    LIBERO table are part of its problem files, the same in every seed's layout)."""
    from sim.tasks.libero import base_tasks

    for task in base_tasks():
        box = task.workspace_regions.get(region)
        if box is not None:
            return box.center_mm[0], box.center_mm[1]
    return None


# ---- the fixture's frame -----------------------------------------------------------------------------
def to_world(offset_xy: tuple[float, float], yaw_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return np.array([c * offset_xy[0] - s * offset_xy[1], s * offset_xy[0] + c * offset_xy[1]])


def pull_direction(yaw_deg: float) -> np.ndarray:
    """A drawer's opening direction in the world: the model's -y turned by the cabinet's yaw."""
    d = to_world((0.0, -1.0), yaw_deg)
    return np.array([d[0], d[1], 0.0])


def ridge_direction(yaw_deg: float) -> np.ndarray:
    """The knob's ridge direction at rest (the button body's y: the model's -x), turned by the stove's yaw."""
    d = to_world((-1.0, 0.0), yaw_deg)
    return np.array([d[0], d[1], 0.0])


def handle_from_estimate(position_mm: tuple[float, float, float], level: str, yaw_deg: float,
                         base_z_mm: float = 0.0) -> np.ndarray:
    """The handle bar's centre from the estimate of a shut drawer (`DRAWER_HANDLE_PRIOR`)."""
    d = to_world(DRAWER_HANDLE_PRIOR[level], yaw_deg)
    return np.array([position_mm[0] + d[0], position_mm[1] + d[1], base_z_mm + DRAWER_HANDLE_Z_MM[level]])


# ---- recipes as commands ---------------------------------------------------------------------------
def _axis_order(d: np.ndarray, here: np.ndarray) -> tuple[int, int, int]:
    """The order of a travel move's x and y legs: the one that takes the tool farther from the
    robot's base first (the other way round, a leg can cross the space over the base)."""
    via_x = math.hypot(here[0] + d[0], here[1])
    via_y = math.hypot(here[0], here[1] + d[1])
    return (2, 0, 1) if via_x >= via_y else (2, 1, 0)


def commands(steps: list[skills.Step], chunk_mm: float = skills.AXIS_CHUNK_MM,
             start_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> list[dict[str, Any]]:
    """A recipe as Executor commands, from the tool at `start_mm`: travel moves (the recipes'
    default speed) per base axis (z first, then x and y in `_axis_order`),
    slow moves along several axes as an interleaved staircase of `chunk_mm` steps (they are the
    contact moves: the slide into a hook, a push), each move under `MAX_MOVE_MM`; consecutive
    actions of one speed in one command of at most `MAX_ACTIONS`."""
    groups: list[tuple[float, list[dict[str, Any]]]] = []
    here = np.asarray(start_mm, float)
    for step in steps:
        if isinstance(step, skills.Move):
            d = np.asarray(step.delta_mm, float)
            speed = step.speed_mm_s
            if step.speed_mm_s < skills.MOVE_SPEED_MM_S and np.count_nonzero(np.abs(d) >= 0.5) > 1:
                chunk = step.chunk_mm or chunk_mm
                n = max(1, math.ceil(float(np.max(np.abs(d))) / chunk))
                acts = [a for _ in range(n) for a in skills.action_dicts([skills.Move(tuple(d / n), chunk_mm=chunk)])]  # type: ignore[arg-type]
            else:
                acts = [a for k in _axis_order(d, here) if abs(d[k]) >= 0.5
                        for a in skills.action_dicts([skills.Move(tuple(d[j] if j == k else 0.0 for j in range(3)))])]  # type: ignore[arg-type]
            here = here + d
            acts = perception.split_moves(acts, MAX_MOVE_MM)
        else:
            speed = groups[-1][0] if groups else skills.MOVE_SPEED_MM_S
            acts = skills.action_dicts([step])
        for a in acts:
            if not groups or groups[-1][0] != speed or len(groups[-1][1]) >= MAX_ACTIONS:
                groups.append((speed, []))
            groups[-1][1].append(a)
    return [{"actions": _merge_turns(acts), "speed_mm_s": speed} for speed, acts in groups]


def _merge_turns(acts: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Consecutive rotations about one base axis as one (a fingers' turn about z followed by a
    tilt's first turn about z), dropped where they cancel."""
    out: list[dict[str, Any]] = []
    for a in acts:
        prev = out[-1] if out else None
        if a["type"] == "rotate" and prev is not None and prev["type"] == "rotate" and prev["axis"][1] == a["axis"][1]:
            total = (prev["angle_deg"] if prev["axis"][0] == "+" else -prev["angle_deg"]) + \
                (a["angle_deg"] if a["axis"][0] == "+" else -a["angle_deg"])
            out.pop()
            if abs(total) >= 0.5:
                out.append({"type": "rotate", "axis": ("+" if total > 0 else "-") + a["axis"][1], "angle_deg": round(abs(total), 1)})
            continue
        out.append(a)
    return out


def tool_pose(inputs: ExecutorInput) -> skills.ToolPose:
    r = inputs.robot
    axis = rpy_to_matrix(r.tool_rpy_deg)[:, 1]
    return skills.ToolPose(r.tool_pos_mm, (float(axis[0]), float(axis[1]), float(axis[2])))


def tilt_deg(inputs: ExecutorInput) -> float:
    """How far the tool leans from pointing straight down."""
    return math.degrees(math.acos(max(-1.0, min(1.0, -float(rpy_to_matrix(inputs.robot.tool_rpy_deg)[2, 2])))))


# ---- Executor ----------------------------------------------------------------------------------------
def acts_on(subgoal: Subgoal) -> bool:
    """Whether a subgoal is one of this module's: a fixture part acted on (expects_holding None), a
    push, or a place into a drawer."""
    if subgoal.expects_holding is None:
        return drawer_of(subgoal.target) is not None or knob_of(subgoal.target) is not None \
            or subgoal.description.startswith("push ")
    if subgoal.expects_holding:
        return CLEAR_SIDE in subgoal.description
    return drawer_of(subgoal.target) is not None


BOWL_ESTIMATE_PRIOR: tuple[float, float, float] = (-10.3, -4.0, -17.2)
"""A bowl's centre (its footprint's centre, half its height up) minus the triangulated estimate of
its label, resting on the table in front of the open drawer (world x, y, z; measured with
`scripts/measure_fixture_priors.py --seeds 3-9` on libero_goal's turned layout with the arm at
home, spread +-3 mm): its box centres fall ~11 mm off its axis and 17 mm above its middle (the
views see its inside and upper wall); the near-side grip needs the axis within ~10 mm across the
fingers' line, and its height decides how far down the wall the pads close (17 mm too high,
they closed on the lip and slipped off)."""
FALLBACK_SIDE = np.array([-1.0, 0.0])
"""The grip side where no drawer this Executor opened is known (it was open from the start): the
rim point towards the robot."""


def side_shift(inputs: ExecutorInput, obj: CatalogEntry, side: np.ndarray) -> tuple[float, float]:
    """How far (x, y) to shift a rim-gripped vessel's estimate so that `perception`'s rim rule
    (the rim point along the fingers' axis on the side of its larger positive component:
    `perception.rim_offset`) grips, and carries, it by the rim point in `side` from its centre:
    the same shift for the pick and for the place, so the place knows where the centre is."""
    if obj.grasp != "rim":
        return 0.0, 0.0
    ox, oy = perception.rim_offset(inputs, obj)
    return obj.rim_radius_mm * float(side[0]) - ox, obj.rim_radius_mm * float(side[1]) - oy


def _shifted(inputs: ExecutorInput, t: TargetView, pos: tuple[float, float, float]) -> ExecutorInput:
    tool = inputs.robot.tool_pos_mm
    view = t.model_copy(update={"position_mm": pos, "offset_mm": tuple(p - q for p, q in zip(pos, tool, strict=True))})
    return inputs.model_copy(update={"target": view})


@dataclass
class _Run:
    """A recipe being played out: its commands, the next one's index, what it is for."""

    key: tuple[str, str]
    what: str
    cmds: list[dict[str, Any]]
    next: int = 0


@dataclass
class FixtureExecutor:
    """The Executor's answers for `acts_on` subgoals (see the module docstring)."""

    _run: _Run | None = None
    opened: dict[str, np.ndarray] = field(default_factory=dict)
    """Drawer label -> where its handle is after this Executor opened it: the handle estimate it
    hooked, moved by the pull it made (`OPENED_MM`), its own action's dead reckoning."""
    grip_side: np.ndarray | None = None
    """The rim side (unit xy from the vessel's centre) the last pick beside a drawer chose: the
    place into the drawer knows from it where the held vessel's centre is."""
    notes: list[str] = field(default_factory=list)

    def propose(self, inputs: ExecutorInput, scene: OracleScene, held: CatalogEntry | None = None) -> Proposal:
        """`scene` is read for the fixtures' placement yaw only (orientation; see the docstring).
        `held`: the catalog entry of what a pick grasps or a place into a drawer carries."""
        sub = inputs.subgoal
        if sub.expects_holding:
            assert held is not None
            return self.pick_beside_drawer(inputs, scene, held)
        if sub.expects_holding is False:
            assert held is not None
            return self.place_in_drawer(inputs, scene, held)
        key = (sub.description, sub.target)
        run = self._run
        if inputs.first_cycle or run is None or run.key != key:
            return self._start(inputs, scene, key)
        last = inputs.history[-1] if inputs.history else ""
        if run.next > 0 and ("blocked" in last or "safety" in last or "rejected" in last or inputs.last_error):
            self._run = None
            return {"assessment": f"the {run.what} did not go as planned ({inputs.last_error or last[-160:]}); "
                                  "ending the attempt", "done": True}
        return self._emit(run)

    def _emit(self, run: _Run) -> Proposal:
        cmd = run.cmds[run.next]
        run.next += 1
        done = run.next >= len(run.cmds)
        if done:
            self._run = None
        return {"assessment": f"{run.what}: step {run.next} of {len(run.cmds)}", "done": done,
                "command": cmd, "expect": run.what}

    def _start(self, inputs: ExecutorInput, scene: OracleScene, key: tuple[str, str]) -> Proposal:
        self._run = None
        t = inputs.target
        if t is None or not t.located or t.position_mm is None:
            return perception._not_located(inputs)
        if inputs.robot.holding or inputs.robot.gripper_closed and drawer_of(t.label) is None and knob_of(t.label) is None \
                and not inputs.subgoal.description.startswith("push "):
            return {"assessment": "the gripper is not free for this step", "done": True,
                    "command": {"actions": [{"type": "gripper", "state": "open"}]}}
        if tilt_deg(inputs) > 3.0:
            return {"assessment": f"the tool leans {tilt_deg(inputs):.0f} deg from pointing down (an earlier attempt "
                                  "stopped tilted); ending the attempt so the next one starts afresh", "done": True,
                    "command": {"actions": [{"type": "home"}]}}
        recipe, what = self._recipe(inputs, scene, t)
        if not recipe:
            return {"assessment": what, "done": True}
        cmds = commands(recipe, PUSH_CHUNK_MM if what.startswith("push") else skills.AXIS_CHUNK_MM, inputs.robot.tool_pos_mm)
        # then home: out of the cameras' way, so that the next subgoal's target is located unoccluded
        cmds.append({"actions": [{"type": "home"}]})
        self._run = _Run(key, what, cmds)
        return self._emit(self._run)

    def _recipe(self, inputs: ExecutorInput, scene: OracleScene, t: TargetView) -> tuple[list[skills.Step], str]:
        assert t.position_mm is not None
        tool = tool_pose(inputs)
        drawer = drawer_of(inputs.subgoal.target)
        if drawer is not None:
            instance, level = drawer
            yaw = scene.objects[instance].yaw_deg if instance in scene.objects else 0.0
            handle = handle_from_estimate(t.position_mm, level, yaw)
            pull = pull_direction(yaw)
            self.notes.append(f"handle {handle.round(1).tolist()} pull {pull.round(3).tolist()}")
            self.opened[inputs.subgoal.target] = handle + pull * OPENED_MM
            return skills.open_drawer(handle, pull, tool), f"open the {level} drawer by its handle"
        stove = knob_of(inputs.subgoal.target)
        if stove is not None:
            yaw = scene.objects[stove].yaw_deg if stove in scene.objects else 0.0
            d = to_world(KNOB_XY_PRIOR, yaw)
            knob = np.array([t.position_mm[0] + d[0], t.position_mm[1] + d[1], KNOB_TOP_ABOVE_BASE_MM])
            return skills.turn_knob(knob, ridge_direction(yaw), tool, angle_deg=KNOB_TURN_DEG), "turn the knob on"
        # a push: the destination is the task's table region (see the module docstring)
        dest = region_centre(_receiver_words(inputs.subgoal.description))
        if dest is None:
            return [], "no destination for this push"
        c = np.array([t.position_mm[0], t.position_mm[1], 0.0])
        d = np.array([dest[0] - c[0], dest[1] - c[1], 0.0])
        dist = float(np.linalg.norm(d))
        if dist < 10.0:
            return [], f"the {_words(t.label)} is already at its destination ({dist:.0f} mm)"
        return push_from_inside(c, d, dist, tool), f"push the {_words(t.label)} {dist:.0f} mm"

    def _drawer_frame(self, scene: OracleScene) -> drawer_grip.DrawerFrame | None:
        """The frame of the drawer this Executor opened last (its handle where the pull left it)."""
        if not self.opened:
            return None
        label, handle = list(self.opened.items())[-1]
        drawer = drawer_of(label)
        instance = drawer[0] if drawer is not None else ""
        yaw = scene.objects[instance].yaw_deg if instance in scene.objects else 0.0
        return drawer_grip.DrawerFrame((float(handle[0]), float(handle[1])), yaw)

    def pick_beside_drawer(self, inputs: ExecutorInput, scene: OracleScene, obj: CatalogEntry) -> Proposal:
        """`perception.pick`, gripping a vessel by a rim point where the gripper's housing clears
        the drawer this Executor opened (`CLEAR_SIDE`, `drawer_grip.grip_side`, chosen on the
        attempt's first cycle), and after closing sliding it out from under the drawer before
        lifting it (`drawer_grip.lift_moves`). First the fingers' closing axis is turned onto
        that side. Without a drawer it opened, the rim point towards the robot, lifted straight."""
        t = inputs.target
        if t is None or not t.located or t.position_mm is None or obj.grasp != "rim":
            return perception.pick(inputs, obj)
        if tilt_deg(inputs) > 3.0 and not inputs.robot.holding:
            self.grip_side = None  # chosen again from the estimate with the arm out of the views
            return {"assessment": f"the tool leans {tilt_deg(inputs):.0f} deg from pointing down (the drawer recipe "
                                  "stopped tilted); going home first, out of the cameras' way", "done": False,
                    "command": {"actions": [{"type": "home"}]}, "expect": "the tool pointing down at home"}
        on_table = t.position_mm[2] < obj.height_mm  # not in the drawer (it may have fallen in)
        bx, by, bz = BOWL_ESTIMATE_PRIOR if on_table else (0.0, 0.0, 0.0)
        p = t.position_mm
        centre = np.array([p[0] + bx, p[1] + by])
        frame = self._drawer_frame(scene) if on_table else None
        if inputs.first_cycle or self.grip_side is None:  # once an attempt: estimates move as the arm comes near
            self.grip_side = FALLBACK_SIDE
            if frame is not None:
                self.grip_side, clear = drawer_grip.grip_side(centre, obj.rim_radius_mm, frame)
                self.notes.append(f"grip side {self.grip_side.round(3).tolist()} clear of the drawer by {clear:.0f} mm")
        side = self.grip_side
        yaw = skills.yaw_to_align(tool_pose(inputs).finger_axis, (float(side[0]), float(side[1]), 0.0))
        if not inputs.robot.holding and abs(yaw) > 5.0:
            return {"assessment": f"turning the fingers' closing axis ({yaw:+.0f} deg) to grip the rim on the side "
                                  "clear of the drawer", "done": False,
                    "command": {"actions": [{"type": "rotate", "axis": "+z" if yaw > 0 else "-z", "angle_deg": round(abs(yaw), 1)}]},
                    "expect": "the fingers closing along the chosen side"}
        sx, sy = side_shift(inputs, obj, side)
        lift: list[tuple[float, float, float]] = [(0.0, 0.0, 100.0)]
        if frame is not None:
            tool_at = centre + obj.rim_radius_mm * side
            lift = drawer_grip.lift_moves(centre, obj.width_mm / 2, frame, tool_at, side)
        return perception.pick(_shifted(inputs, t, (p[0] + sx + bx, p[1] + sy + by, p[2] + bz)), obj, lift)

    def place_in_drawer(self, inputs: ExecutorInput, scene: OracleScene, held: CatalogEntry) -> Proposal:
        """Carry the held thing over the open drawer's inside and set it down on the drawer's
        floor (`perception.place`, with the drawer's inside as a receiver: its floor the model's).
        Where: from the handle of a drawer this Executor opened (`opened`,
        `DRAWER_INSIDE_FROM_HANDLE`); otherwise from the estimate of the open drawer, corrected by
        `OPEN_DRAWER_INSIDE_PRIOR` (measured with the arm at home: with the arm and the held thing
        in the views the estimate moves by up to 60 mm)."""
        t = inputs.target
        drawer = drawer_of(inputs.subgoal.target)
        assert drawer is not None
        instance, level = drawer
        if t is None or not t.located or t.position_mm is None or t.offset_mm is None:
            return perception.place(inputs, held, _drawer_inside(level), "in")
        yaw = scene.objects[instance].yaw_deg if instance in scene.objects else 0.0
        handle = self.opened.get(inputs.subgoal.target)
        if handle is not None:
            d = to_world(DRAWER_INSIDE_FROM_HANDLE, yaw)
            x, y = float(handle[0] + d[0]), float(handle[1] + d[1])
        else:
            d = to_world(OPEN_DRAWER_INSIDE_PRIOR, yaw)
            x, y = t.position_mm[0] + float(d[0]), t.position_mm[1] + float(d[1])
        inside = _drawer_inside(level)
        z = DRAWER_FLOOR_Z_MM[level] + inside.height_mm / 2  # the inside's middle: its bottom is the floor
        side = self.grip_side if self.grip_side is not None else FALLBACK_SIDE
        sx, sy = side_shift(inputs, held, side)  # held by the rim point on that side (`pick_beside_drawer`)
        pos = (x + sx, y + sy, z)
        return perception.place(_shifted(inputs, t, pos), held, inside, "in")


def _drawer_inside(level: str) -> CatalogEntry:
    """A drawer's inside as a receiver for `perception.place`: 60 mm deep to the cabinet's top,
    floor at its bottom (the model's)."""
    return CatalogEntry(f"{level} drawer", "receiver", (0.4, 0.26, 0.15, 1.0), 0.0, (100.0, 75.0, 30.0),
                        f"the inside of the {level} drawer", None, "box", (90.0, 60.0), 0.0)


def _receiver_words(description: str) -> str:
    """The region a push subgoal names (`... to the main table stove front region`)."""
    tail = description.rsplit(" to the ", 1)[-1]
    return tail.replace(" ", "_")


# ---- Verifier ----------------------------------------------------------------------------------------
def articulation_verdict(scene: OracleScene, subgoal: Subgoal | None, instruction: str) -> dict[str, Any] | None:
    """The verdict on an articulation subgoal (a drawer opened, the knob turned): the
    articulation's own state under LIBERO's thresholds; None for any other subgoal."""
    from sim.bddl.mapping import GoalSpec
    from sim.tasks.judge import check_articulation

    if subgoal is None or subgoal.expects_holding is not None or scene.world is None:
        return None
    drawer, stove = drawer_of(subgoal.target), knob_of(subgoal.target)
    if drawer is not None:
        spec = GoalSpec("articulation", subject=f"{drawer[0]}_{drawer[1]}_region",
                        state="closed" if "close" in subgoal.description else "open")
    elif stove is not None:
        spec = GoalSpec("articulation", subject=stove, state="off" if "off" in subgoal.description else "on")
    else:
        return None
    ok, line = check_articulation(scene.world, spec)
    return {"success": ok, "reason": line, "confidence": 1.0}
