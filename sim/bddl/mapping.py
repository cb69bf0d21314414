"""A parsed LIBERO problem -> what MotorMind needs from it, as data (`MappedTask`).

- Model names: LIBERO's categories -> the converted assets in `sim/assets/libero/` (MODEL_NAMES).
- Placement regions: LIBERO's `:ranges` (metres, in the frame of its table or floor) moved
  into the xArm6 base frame (mm) by a rigid `WorkspaceTransform` (a yaw about the LIBERO
  workspace origin, then a shift), and refused where the tool, pointing down, cannot reach them.
- The goal: a tree of `GoalSpec` (relation, object, receiver or fixture region, articulation).

Why a transform at all: LIBERO mounts a Panda (855 mm reach) at the table's edge, 0.66 m behind
the table centre (robosuite's MountedPanda "table" offset -0.16 - L/2, L = 1.0 m; the floor
scene's OnTheGroundPanda stands 0.60 m behind the floor origin). The xArm6 here stands at the
origin and reaches about 700 mm with the tool down, so a layout keeps its shape (no scaling:
LIBERO's layouts are tight, scaling would make objects collide) and moves closer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from harness.safety import SafetyEnvelope
from sim.bddl.errors import BddlError
from sim.bddl.model import And, Atom, BddlProblem, Formula, Instance, Not, Or, Predicate, Rect, Region

# LIBERO category -> model name of the converted asset (sim/assets/libero/<model>/model.json).
MODEL_NAMES: dict[str, str] = {
    "akita_black_bowl": "black_bowl",
    "alphabet_soup": "alphabet_soup",
    "basket": "basket",
    "bbq_sauce": "bbq_sauce",
    "butter": "butter",
    "chocolate_pudding": "chocolate_pudding",
    "cookies": "cookies",
    "cream_cheese": "cream_cheese",
    "flat_stove": "flat_stove",
    "glazed_rim_porcelain_ramekin": "ramekin",
    "ketchup": "ketchup",
    "milk": "milk",
    "orange_juice": "orange_juice",
    "plate": "plate",
    "porcelain_mug": "porcelain_mug",
    "red_bowl": "red_bowl",
    "red_coffee_mug": "red_coffee_mug",
    "salad_dressing": "salad_dressing",
    "tomato_sauce": "tomato_sauce",
    "white_bowl": "white_bowl",
    "white_yellow_mug": "white_yellow_mug",
    "wine_bottle": "wine_bottle",
    "wine_rack": "wine_rack",
    "wooden_cabinet": "wooden_cabinet",
    "wooden_tray": "wooden_tray",
}

Arena = Literal["table", "floor"]
ARENAS: dict[str, tuple[Arena, str]] = {
    "libero_tabletop_manipulation": ("table", "table"),
    "libero_floor_manipulation": ("floor", "floor"),
}
"""LIBERO problem class (lower case, as LIBERO matches it) -> (arena, its workspace category)."""

RegionRole = Literal["drawer", "surface", "container"]
FIXTURE_REGIONS: dict[str, dict[str, RegionRole]] = {
    "wooden_cabinet": {"top_region": "drawer", "middle_region": "drawer", "bottom_region": "drawer",
                       "top_side": "surface"},
    "flat_stove": {"cook_region": "surface"},
    "wine_rack": {"top_region": "surface"},
    "basket": {"contain_region": "container"},
}
"""The named sites of LIBERO's models that BDDL regions refer to (from the models' XML), and what
they are: a drawer's inside (In, Open, Close), a surface to put things on (On), a container (In)."""
SWITCHABLE: frozenset[str] = frozenset({"flat_stove"})
"""Categories with LIBERO's turn_on/turn_off (TurnOn, TurnOff)."""

SUITES = ("libero_spatial", "libero_object", "libero_goal")

# Reach with the tool pointing down, measured on sim.xarm6 with sim.ik.DiffIK (600 steps from
# home, tool axis straight down): converges to 710 mm at z = 20 mm, 670 mm at z = 200 mm, and
# from 200 mm inwards at z = 20 mm (150 mm misses by 12 mm). The limits keep a margin for the
# approach from above.
REACH_MIN_MM = 200.0
REACH_MAX_MM = 650.0

FIXTURE_REACH_POINTS_MM: dict[str, tuple[tuple[float, float], ...]] = {
    # the knob's hinge (measured: sim.fixtures.knob_position_mm, 96.5 mm along the model's -x),
    # with the 30 mm its fingers sweep while turning it
    "flat_stove": ((-126.5, 0.0), (-66.5, 0.0), (-96.5, -30.0), (-96.5, 30.0)),
    # the drawers' handle bar (sim.fixtures.handle_position_mm, 109.8 mm along -y, 6.7 mm along -x),
    # closed and pulled 160 mm out (sim.oracle.skills.open_drawer), 40 mm either side of its centre
    "wooden_cabinet": ((-46.7, -109.8), (33.3, -109.8), (-46.7, -269.8), (33.3, -269.8)),
}
"""Points of a fixture (model frame, mm, x/y at zero yaw) that the gripper must reach to work it:
where a task's goal works a fixture (Open, Close, TurnOn, TurnOff), they count in its region's
`reach_margin_mm`, which the transform search maximises (a knob the arm cannot touch makes "turn
on the stove" impossible whatever the origin's margin). A file is refused only for region
corners out of reach: a LIBERO-PRO swap that moves the cabinet where its handles cannot be
pulled still maps, and its negative margin says so. A fixture that is only scenery or a surface
(the bowl on the stove) counts its origin's region alone."""


@dataclass(frozen=True)
class WorkspaceTransform:
    """LIBERO workspace frame (m) -> xArm6 base frame (mm): rotate by `yaw_deg` about the LIBERO
    workspace origin (its table's centre, or the floor origin), then shift by (dx_mm, dy_mm)."""

    yaw_deg: float
    dx_mm: float
    dy_mm: float
    note: str = ""

    def point(self, x_m: float, y_m: float) -> tuple[float, float]:
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        return (1000.0 * (c * x_m - s * y_m) + self.dx_mm, 1000.0 * (s * x_m + c * y_m) + self.dy_mm)

    def describe(self) -> str:
        rot = f"rotate {self.yaw_deg:g} deg about the LIBERO workspace origin, then " if self.yaw_deg else ""
        return f"{rot}x + {self.dx_mm:g} mm, y + {self.dy_mm:g} mm"


# One rigid transform per LIBERO layout, chosen so that every used region fits the reach limits
# with the widest margin (a grid search over yaw, dx, dy; test_bddl checks each file fits).
FLOOR_TRANSFORM = WorkspaceTransform(0.0, 445.0, 0.0, "libero_object's floor layout: LIBERO's Panda stands "
                                     "600 mm behind the floor origin, the xArm6 445 mm")
TABLE_TRANSFORM = WorkspaceTransform(
    -31.0, 525.0, -170.0, "libero_goal's table layout: LIBERO's Panda stands 660 mm behind the table centre, "
    "with the stove beside it; moved straight in (x + 575 mm), the stove's knob lay at x ~ 60 mm, inside the "
    "base's keep-out (x >= 150 mm): turned -31 deg so the knob, the drawers pulled out and every region fit "
    "(3 mm margin, the widest of a grid search, scripts/fit_workspace_transform.py)")
SPATIAL_TABLE_TRANSFORM = WorkspaceTransform(
    26.5, 472.5, 110.0, "libero_spatial's table layout spans 560 x 610 mm of object centres, more than a "
    "translation fits in the tool-down reach (34 mm short): turned 26.5 deg so it lies along the reach")
DEFAULT_TRANSFORMS: dict[Arena, WorkspaceTransform] = {"table": TABLE_TRANSFORM, "floor": FLOOR_TRANSFORM}
SUITE_TRANSFORMS: dict[str, WorkspaceTransform] = {"libero_spatial": SPATIAL_TABLE_TRANSFORM}


def transform_for(arena: Arena, suite: str | None) -> WorkspaceTransform:
    return SUITE_TRANSFORMS.get(suite or "", DEFAULT_TRANSFORMS[arena]) if arena == "table" else DEFAULT_TRANSFORMS[arena]


def suite_of(path: str | Path) -> str | None:
    """LIBERO files its suites in folders named after them; None for any other folder."""
    parent = Path(path).parent.name
    return parent if parent in SUITES else None


@dataclass(frozen=True)
class MappedInstance:
    name: str  # LIBERO's instance name, kept as the scene's instance name
    category: str  # LIBERO's category
    model: str  # the converted asset's model name
    kind: Literal["fixture", "object"]


@dataclass(frozen=True)
class WorkspaceRegion:
    """A LIBERO placement region on the table or floor, in the base frame (mm).

    Each rectangle becomes an oriented box: `centers_mm[i]`, `half_sizes_mm[i]`, turned by
    `frame_yaw_deg` (the transform's yaw). `object_yaw_deg` is LIBERO's yaw range for what is
    placed there plus the transform's yaw (None when LIBERO gives none). `used`: named by
    `:init` or `:goal`; only used regions are refused when out of reach. `reach_margin_mm`:
    how far the worst corner lies inside the limits (negative: outside, by that much)."""

    name: str
    libero_ranges: tuple[Rect, ...]
    centers_mm: tuple[tuple[float, float], ...]
    half_sizes_mm: tuple[tuple[float, float], ...]
    corners_mm: tuple[tuple[tuple[float, float], ...], ...]
    frame_yaw_deg: float
    object_yaw_deg: tuple[float, float] | None
    used: bool
    reach_margin_mm: float


@dataclass(frozen=True)
class FixtureRegion:
    """A named site of a fixture or object (`wooden_cabinet_1_top_region`): where it is comes
    from the model, not the BDDL file."""

    name: str
    owner: str
    site: str
    role: RegionRole


@dataclass(frozen=True)
class InitPlacement:
    """`(On|In instance where)` from `:init`: `where` is a workspace region (sampled), a fixture
    region or another instance (placed on or in it)."""

    instance: str
    relation: Literal["on", "in"]
    where: str
    where_kind: Literal["workspace_region", "fixture_region", "instance"]


@dataclass(frozen=True)
class InitState:
    """An articulation state from `:init`, e.g. (Open wooden_cabinet_1_top_region)."""

    predicate: Predicate  # Open, Close, TurnOn or TurnOff
    subject: str


@dataclass(frozen=True)
class GoalSpec:
    """One goal atom as a predicate specification.

    relation "on"/"in": `object` on/in `receiver` (an instance) or `region` (a workspace or
    fixture region; `region_role` says which kind). relation "articulation": `subject` (a drawer
    region or a switchable instance) must be in `state`."""

    relation: Literal["on", "in", "articulation"]
    object: str | None = None
    receiver: str | None = None
    region: str | None = None
    region_role: Literal["drawer", "surface", "container", "workspace"] | None = None
    subject: str | None = None
    state: Literal["open", "closed", "on", "off"] | None = None

    def describe(self) -> str:
        if self.relation == "articulation":
            return f"{self.subject} is {self.state}"
        return f"{self.object} {self.relation} {self.receiver or self.region}"


@dataclass(frozen=True)
class AllOf:
    items: tuple[GoalTree, ...]


@dataclass(frozen=True)
class AnyOf:
    items: tuple[GoalTree, ...]


@dataclass(frozen=True)
class NoneOf:
    item: GoalTree


GoalTree = GoalSpec | AllOf | AnyOf | NoneOf


def goal_specs(tree: GoalTree) -> tuple[GoalSpec, ...]:
    if isinstance(tree, GoalSpec):
        return (tree,)
    if isinstance(tree, NoneOf):
        return goal_specs(tree.item)
    return tuple(s for item in tree.items for s in goal_specs(item))


def describe_goal(tree: GoalTree) -> str:
    if isinstance(tree, GoalSpec):
        return tree.describe()
    if isinstance(tree, NoneOf):
        return f"not ({describe_goal(tree.item)})"
    joiner = " and " if isinstance(tree, AllOf) else " or "
    parts = [describe_goal(i) for i in tree.items]
    return parts[0] if len(parts) == 1 else "(" + joiner.join(parts) + ")"


@dataclass(frozen=True)
class MappedTask:
    source: str
    suite: str | None
    problem_name: str
    instruction: str
    arena: Arena
    workspace: str  # the workspace instance (main_table, floor): not a model
    transform: WorkspaceTransform
    fixtures: tuple[MappedInstance, ...]
    objects: tuple[MappedInstance, ...]
    regions: tuple[WorkspaceRegion, ...]
    fixture_regions: tuple[FixtureRegion, ...]
    placements: tuple[InitPlacement, ...]
    init_states: tuple[InitState, ...]
    goal: GoalTree
    obj_of_interest: tuple[str, ...]
    dropped_regions: tuple[str, ...]
    reach_margin_mm: float  # the smallest distance of a used region corner inside the limits

    def describe(self) -> dict[str, object]:
        """A JSON-ready summary."""
        return {
            "source": self.source,
            "suite": self.suite,
            "problem": self.problem_name,
            "instruction": self.instruction,
            "arena": self.arena,
            "transform": {"yaw_deg": self.transform.yaw_deg, "dx_mm": self.transform.dx_mm,
                          "dy_mm": self.transform.dy_mm, "text": self.transform.describe(),
                          "note": self.transform.note},
            "fixtures": [_inst(i) for i in self.fixtures],
            "objects": [_inst(i) for i in self.objects],
            "regions": [{"name": r.name, "used": r.used, "reach_margin_mm": round(r.reach_margin_mm, 1),
                         "centers_mm": [[round(c, 1) for c in p] for p in r.centers_mm],
                         "half_sizes_mm": [[round(c, 1) for c in p] for p in r.half_sizes_mm],
                         "frame_yaw_deg": r.frame_yaw_deg,
                         "object_yaw_deg": None if r.object_yaw_deg is None else [round(v, 1) for v in r.object_yaw_deg],
                         "libero_ranges": [list(x.as_tuple()) for x in r.libero_ranges]} for r in self.regions],
            "fixture_regions": [{"name": f.name, "owner": f.owner, "site": f.site, "role": f.role}
                                for f in self.fixture_regions],
            "placements": [{"instance": p.instance, "relation": p.relation, "where": p.where,
                            "where_kind": p.where_kind} for p in self.placements],
            "init_states": [{"predicate": s.predicate, "subject": s.subject} for s in self.init_states],
            "goal": _goal_json(self.goal),
            "goal_text": describe_goal(self.goal),
            "obj_of_interest": list(self.obj_of_interest),
            "dropped_regions": list(self.dropped_regions),
            "reach": {"min_mm": REACH_MIN_MM, "max_mm": REACH_MAX_MM, "margin_mm": round(self.reach_margin_mm, 1)},
        }


def _inst(i: MappedInstance) -> dict[str, str]:
    return {"name": i.name, "category": i.category, "model": i.model, "kind": i.kind}


def _goal_json(tree: GoalTree) -> dict[str, object]:
    if isinstance(tree, GoalSpec):
        return {k: v for k, v in vars(tree).items() if v is not None}
    if isinstance(tree, NoneOf):
        return {"not": _goal_json(tree.item)}
    return {"all" if isinstance(tree, AllOf) else "any": [_goal_json(i) for i in tree.items]}


def _known_models() -> tuple[str, ...]:
    from sim.libero_assets import model_names

    return model_names()


class _Mapper:
    def __init__(self, problem: BddlProblem, suite: str | None, transform: WorkspaceTransform | None,
                 envelope: SafetyEnvelope, refuse_unreachable: bool = True) -> None:
        self.p = problem
        self.refuse_unreachable = refuse_unreachable
        self.src = problem.source
        key = problem.problem_name.lower()
        if key not in ARENAS:
            raise BddlError(f"{self.src}: problem {problem.problem_name!r} is a LIBERO scene MotorMind has no "
                            f"arena for; valid: {', '.join(n.title().replace('Libero', 'LIBERO') for n in ARENAS)}")
        self.arena, ws_category = ARENAS[key]
        ws = [f for f in problem.fixtures if f.category == ws_category]
        if len(ws) != 1:
            raise BddlError(f"{self.src}: a {problem.problem_name} problem declares one workspace fixture "
                            f"`NAME - {ws_category}` in (:fixtures ...), found {len(ws)}")
        self.workspace = ws[0].name
        self.suite = suite
        self.transform = transform or transform_for(self.arena, suite)
        self.envelope = envelope
        self.instances = {i.name: i for i in problem.instances}

    def fail(self, line: int, msg: str) -> BddlError:
        return BddlError(f"{self.src}:{line}: {msg}" if line else f"{self.src}: {msg}")

    def model_of(self, inst: Instance) -> MappedInstance:
        model = MODEL_NAMES.get(inst.category)
        if model is None:
            raise self.fail(0, f"{inst.kind} {inst.name!r} has LIBERO category {inst.category!r}, which has no "
                               f"converted model; known categories: {', '.join(sorted(MODEL_NAMES))}")
        known = _known_models()
        if model not in known:
            raise self.fail(0, f"{inst.name!r} ({inst.category}) maps to model {model!r}, which is not among the "
                               f"converted assets in sim/assets/libero: {', '.join(known) or 'none'}")
        return MappedInstance(inst.name, inst.category, model, inst.kind)

    def fixture_region(self, r: Region) -> FixtureRegion:
        owner = self.instances[r.target]
        sites = FIXTURE_REGIONS.get(owner.category, {})
        if r.name not in sites:
            valid = ", ".join(sites) if sites else "none (it has no named regions)"
            raise self.fail(r.line, f"region {r.name!r} of {r.target!r} ({owner.category}) is no site of that model; "
                                    f"valid for {owner.category}: {valid}")
        if r.ranges:
            raise self.fail(r.line, f"region {r.full_name!r}: a fixture's region is placed by its model, "
                                    f"(:ranges ...) applies only to regions of {self.workspace!r}")
        return FixtureRegion(r.full_name, r.target, r.name, sites[r.name])

    def workspace_region(self, r: Region, used: bool, fixture_model: str | None = None) -> WorkspaceRegion:
        if not r.ranges:
            raise self.fail(r.line, f"region {r.full_name!r} on {self.workspace!r} has no (:ranges ((x0 y0 x1 y1)))")
        t = self.transform
        centers = tuple(t.point(*rect.center) for rect in r.ranges)
        halves = tuple((500.0 * (rect.x1 - rect.x0), 500.0 * (rect.y1 - rect.y0)) for rect in r.ranges)
        corners = tuple(tuple(t.point(x, y) for x, y in rect.corners) for rect in r.ranges)
        yaw = None if r.yaw_rotation is None else tuple(math.degrees(v) + t.yaw_deg for v in r.yaw_rotation)
        corner_pts = [p for rect in corners for p in rect]
        parts = []
        for fyaw in (yaw or (t.yaw_deg,)) if fixture_model in FIXTURE_REACH_POINTS_MM else ():
            c, s = math.cos(math.radians(fyaw)), math.sin(math.radians(fyaw))
            parts += [(x + c * px - s * py, y + s * px + c * py) for x, y in corner_pts
                      for px, py in FIXTURE_REACH_POINTS_MM[fixture_model or ""]]
        corner_margin, (wx, wy) = min((self.corner_margin(x, y), (x, y)) for x, y in corner_pts)
        margin = min([corner_margin, *(self.corner_margin(x, y) for x, y in parts)])
        if used and corner_margin < 0 and self.refuse_unreachable:
            env = self.envelope
            raise self.fail(r.line, f"region {r.full_name!r} falls outside what the xArm6 reaches with the "
                                    f"tool pointing down: corner ({wx:.0f}, {wy:.0f}) mm, {math.hypot(wx, wy):.0f} mm "
                                    f"from the base, after {t.describe()}; valid: x {env.x_mm[0]:g}..{env.x_mm[1]:g} mm, "
                                    f"y {env.y_mm[0]:g}..{env.y_mm[1]:g} mm (the safety envelope), "
                                    f"{REACH_MIN_MM:g}..{REACH_MAX_MM:g} mm from the base")
        return WorkspaceRegion(r.full_name, r.ranges, centers, halves, corners, t.yaw_deg,
                               None if yaw is None else (yaw[0], yaw[1]), used, margin)

    def corner_margin(self, x: float, y: float) -> float:
        """How far (mm) a point lies inside the safety box and the reach annulus (< 0: outside)."""
        env, r = self.envelope, math.hypot(x, y)
        return min(x - env.x_mm[0], env.x_mm[1] - x, y - env.y_mm[0], env.y_mm[1] - y,
                   r - REACH_MIN_MM, REACH_MAX_MM - r)

    def target(self, arg: str, atom: Atom) -> tuple[str, Literal["workspace_region", "fixture_region", "instance"]]:
        if arg in self.instances and arg != self.workspace:
            return arg, "instance"
        if arg == self.workspace:
            ws_regions = [r.full_name for r in self.p.regions if r.target == self.workspace]
            raise self.fail(atom.line, f"{atom.render()}: things go on a region of {self.workspace!r}, not on "
                                       f"{self.workspace!r} itself; its regions: {', '.join(ws_regions) or 'none'}")
        region = self.p.region(arg)
        if region is None:
            raise self.fail(atom.line, f"{atom.render()}: {arg!r} is neither an object, a fixture nor a region")
        return arg, "workspace_region" if region.target == self.workspace else "fixture_region"

    def subject(self, arg: str, atom: Atom) -> str:
        if arg not in self.instances or arg == self.workspace:
            raise self.fail(atom.line, f"{atom.render()}: the first argument must be an object or fixture, "
                                       f"not {arg!r}; objects and fixtures: "
                                       f"{', '.join(sorted(n for n in self.instances if n != self.workspace))}")
        return arg

    def run(self) -> MappedTask:
        p = self.p
        fixtures = tuple(self.model_of(f) for f in p.fixtures if f.name != self.workspace)
        objects = tuple(self.model_of(o) for o in p.objects)
        fixture_regions: dict[str, FixtureRegion] = {}
        for r in p.regions:
            if r.target != self.workspace:
                fixture_regions[r.full_name] = self.fixture_region(r)
        used = {a for atom in (*p.init, *p.goal_atoms) for a in atom.args}
        goal = self.goal(p.goal, fixture_regions)
        worked = {fixture_regions[g.subject].owner if g.subject in fixture_regions else g.subject
                  for g in goal_specs(goal) if g.relation == "articulation"}
        fixture_at = {atom.args[1]: MODEL_NAMES.get(self.instances[atom.args[0]].category)
                      for atom in p.init if atom.predicate in ("On", "In") and atom.args[0] in worked}
        regions = [self.workspace_region(r, r.full_name in used, fixture_at.get(r.full_name))
                   for r in p.regions if r.target == self.workspace]
        margin = min((r.reach_margin_mm for r in regions if r.used), default=math.inf)
        placements: list[InitPlacement] = []
        states: list[InitState] = []
        for atom in p.init:
            if atom.predicate in ("On", "In"):
                subj = self.subject(atom.args[0], atom)
                where, kind = self.target(atom.args[1], atom)
                if kind == "fixture_region":
                    self.check_role(atom, fixture_regions[where])
                placements.append(InitPlacement(subj, "on" if atom.predicate == "On" else "in", where, kind))
            else:
                self.articulation(atom, fixture_regions)
                states.append(InitState(atom.predicate, atom.args[0]))
        placed = [pl.instance for pl in placements]
        for name in (*[f.name for f in fixtures], *[o.name for o in objects]):
            n = placed.count(name)
            if n != 1:
                raise self.fail(0, f"{name!r} needs exactly one placement (On/In ...) in (:init ...), found {n}")
        return MappedTask(
            source=self.src, suite=self.suite, problem_name=p.problem_name, instruction=p.language, arena=self.arena,
            workspace=self.workspace, transform=self.transform, fixtures=fixtures, objects=objects,
            regions=tuple(regions), fixture_regions=tuple(fixture_regions.values()), placements=tuple(placements),
            init_states=tuple(states), goal=goal, obj_of_interest=p.obj_of_interest,
            dropped_regions=tuple(d.region.full_name for d in p.dropped_regions),
            reach_margin_mm=margin if math.isfinite(margin) else 0.0)

    def check_role(self, atom: Atom, region: FixtureRegion) -> None:
        ok: dict[Predicate, tuple[RegionRole, ...]] = {"On": ("surface",), "In": ("drawer", "container")}
        if region.role not in ok[atom.predicate]:
            fitting = [f.name for f in self.fixture_regions_all() if f.role in ok[atom.predicate]]
            raise self.fail(atom.line, f"{atom.render()}: {region.name!r} is a {region.role}, which {atom.predicate} "
                                       f"does not apply to; regions {atom.predicate} applies to here: "
                                       f"{', '.join(fitting) or 'none'}")

    def fixture_regions_all(self) -> list[FixtureRegion]:
        return [self.fixture_region(r) for r in self.p.regions if r.target != self.workspace]

    def articulation(self, atom: Atom, fixture_regions: dict[str, FixtureRegion]) -> str:
        arg = atom.args[0]
        if atom.predicate in ("Open", "Close"):
            fr = fixture_regions.get(arg)
            if fr is None or fr.role != "drawer":
                drawers = [f.name for f in fixture_regions.values() if f.role == "drawer"]
                raise self.fail(atom.line, f"{atom.render()}: {atom.predicate} applies to a drawer region; "
                                           f"drawers here: {', '.join(drawers) or 'none'}")
            return arg
        inst = self.instances.get(arg)
        if inst is None or inst.category not in SWITCHABLE:
            switches = [i.name for i in self.instances.values() if i.category in SWITCHABLE]
            raise self.fail(atom.line, f"{atom.render()}: {atom.predicate} applies to a switchable fixture "
                                       f"({', '.join(sorted(SWITCHABLE))}); here: {', '.join(switches) or 'none'}")
        return arg

    def goal(self, f: Formula, fixture_regions: dict[str, FixtureRegion]) -> GoalTree:
        if isinstance(f, And):
            return AllOf(tuple(self.goal(i, fixture_regions) for i in f.items))
        if isinstance(f, Or):
            return AnyOf(tuple(self.goal(i, fixture_regions) for i in f.items))
        if isinstance(f, Not):
            return NoneOf(self.goal(f.item, fixture_regions))
        if f.predicate in ("On", "In"):
            obj = self.subject(f.args[0], f)
            where, kind = self.target(f.args[1], f)
            rel: Literal["on", "in"] = "on" if f.predicate == "On" else "in"
            if kind == "instance":
                return GoalSpec(rel, object=obj, receiver=where)
            if kind == "fixture_region":
                self.check_role(f, fixture_regions[where])
                return GoalSpec(rel, object=obj, region=where, region_role=fixture_regions[where].role)
            if rel == "in":
                raise self.fail(f.line, f"{f.render()}: In needs a drawer, a container or an object, not the "
                                        f"{self.workspace} region {where!r}")
            return GoalSpec(rel, object=obj, region=where, region_role="workspace")
        subject = self.articulation(f, fixture_regions)
        state: dict[str, Literal["open", "closed", "on", "off"]] = {
            "Open": "open", "Close": "closed", "TurnOn": "on", "TurnOff": "off"}
        return GoalSpec("articulation", subject=subject, state=state[f.predicate])


def map_problem(problem: BddlProblem, *, suite: str | None = None, transform: WorkspaceTransform | None = None,
                envelope: SafetyEnvelope | None = None, refuse_unreachable: bool = True) -> MappedTask:
    """Map a parsed problem; `suite` picks the layout's transform (default: from the file's folder).
    `refuse_unreachable=False` maps a layout that does not fit (its regions' `reach_margin_mm` say
    by how much), for a search over transforms."""
    if suite is None:
        suite = suite_of(problem.source)
    if suite is not None and suite not in SUITES:
        raise BddlError(f"{problem.source}: unknown suite {suite!r}; valid: {', '.join(SUITES)}")
    return _Mapper(problem, suite, transform, envelope or SafetyEnvelope(), refuse_unreachable).run()
