"""Scene composition with mujoco.MjSpec: table, the xArm6, catalog objects and receivers, cameras.

A scene is described by placements (catalog name, instance name, x_mm, y_mm, yaw_deg, and for
things resting on something else their height and support) in the robot base frame; the table
top is the z = 0 plane and the robot stands on it at the origin. Every item is a converted LIBERO
model (`sim.libero_assets.add_object`): objects and receivers are free bodies with their real
mass (a basket can be pushed and tipped), fixtures have a static base and jointed parts. Table-
level placements whose footprint circles (`footprint_radius_mm`) overlap are rejected with a
SceneError. The arena is LIBERO's: a wood-textured table, or for LIBERO-Object's floor scene the
same surface drawn with LIBERO's floor tiles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.cameras import add_cameras
from sim.catalog import CatalogEntry, get_entry
from sim.conveyor import ConveyorSpec, add_belt
from sim.errors import SceneError
from sim.libero_assets import add_object, add_texture_material
from sim.xarm6 import add_xarm6, set_model_options

TABLE_RGBA = (0.62, 0.62, 0.65, 1.0)
TABLE_HALF_M = (0.55, 0.65, 0.02)
TABLE_CENTER_M = (0.30, 0.0, -0.02)
ARENA_TEXTURES = {"table": ("martin_novak_wood_table.png", 2.0), "floor": ("light-gray-floor-tile.png", 4.0)}
"""Arena -> (LIBERO texture drawn on the work surface, repeats per metre)."""


@dataclass(frozen=True)
class Placement:
    """One catalog item in the scene: where its footprint centre sits on the table and its yaw."""

    catalog: str
    name: str
    x_mm: float
    y_mm: float
    yaw_deg: float = 0.0
    z_mm: float = 0.0
    support: str | None = None  # the instance or fixture it rests on or in; None: the table

    @property
    def on_table(self) -> bool:
        return self.support is None


@dataclass(frozen=True)
class SceneItem:
    name: str
    entry: CatalogEntry
    body_id: int
    geom_ids: tuple[int, ...]
    qpos_adr: int  # free-joint qpos address, -1 for fixtures
    qvel_adr: int
    mocap_id: int  # -1 unless a mocap body (none today: receivers are free bodies)


@dataclass
class Scene:
    """A compiled scene: the model plus what tasks need to find their objects in it."""

    model: mujoco.MjModel
    placements: tuple[Placement, ...]
    items: dict[str, SceneItem]
    table_geom: int
    arena: str = "table"
    initial_joints: dict[str, float] = field(default_factory=dict)  # fixture joints at the start (LIBERO's :init)

    def item(self, name: str) -> SceneItem:
        from sim.errors import UnknownObject

        try:
            return self.items[name]
        except KeyError:
            raise UnknownObject(f"unknown scene object {name!r}; valid: {', '.join(sorted(self.items))}") from None


def footprint_radius_mm(entry: CatalogEntry) -> float:
    """The radius of a circle around the item's footprint on the table: the larger half extent
    for round things, the circumscribed circle of the half extents otherwise (conservative)."""
    hx, hy, _ = entry.half_extents_mm
    if entry.shape == "round":
        return max(hx, hy)
    return math.hypot(hx, hy)


def footprint_gap_mm(a: Placement, b: Placement) -> float:
    """The gap between two placements' footprints on the table (< 0: they overlap by that much):
    turned rectangles of the half extents, or circles for two round things (separating axes)."""
    ea, eb = get_entry(a.catalog), get_entry(b.catalog)
    if ea.shape == "round" and eb.shape == "round":
        return math.hypot(a.x_mm - b.x_mm, a.y_mm - b.y_mm) - footprint_radius_mm(ea) - footprint_radius_mm(eb)
    if ea.shape == "round" or eb.shape == "round":  # a circle and a turned rectangle
        (rp, re), (bp, be) = ((a, ea), (b, eb)) if ea.shape == "round" else ((b, eb), (a, ea))
        c, s = math.cos(math.radians(bp.yaw_deg)), math.sin(math.radians(bp.yaw_deg))
        dx, dy = rp.x_mm - bp.x_mm, rp.y_mm - bp.y_mm
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        hx, hy = be.half_extents_mm[0], be.half_extents_mm[1]
        qx, qy = max(abs(lx) - hx, 0.0), max(abs(ly) - hy, 0.0)
        outside = math.hypot(qx, qy) if (qx > 0 or qy > 0) else -min(hx - abs(lx), hy - abs(ly))
        return outside - footprint_radius_mm(re)
    d = np.array([b.x_mm - a.x_mm, b.y_mm - a.y_mm])
    boxes = []
    for p, e in ((a, ea), (b, eb)):
        c, s = math.cos(math.radians(p.yaw_deg)), math.sin(math.radians(p.yaw_deg))
        boxes.append((np.array([[c, s], [-s, c]]), np.array(e.half_extents_mm[:2])))
    gap = -math.inf
    for axes, _ in boxes:
        for axis in axes:
            reach = sum(float(np.sum(np.abs(ax @ axis) * half)) for ax, half in boxes)
            gap = max(gap, abs(float(d @ axis)) - reach)
    return gap


def check_overlaps(placements: Sequence[Placement]) -> None:
    """Raise SceneError naming the first two table-level placements whose footprints overlap
    (what rests on something else overlaps its support by design)."""
    table = [p for p in placements if p.on_table]
    for i, a in enumerate(table):
        for b in table[i + 1:]:
            gap = footprint_gap_mm(a, b)
            if gap < 0.0:
                raise SceneError(
                    f"placements {a.name!r} ({a.catalog} at {a.x_mm:.0f}, {a.y_mm:.0f} mm) and {b.name!r} "
                    f"({b.catalog} at {b.x_mm:.0f}, {b.y_mm:.0f} mm) overlap: their footprints "
                    f"intersect by {-gap:.0f} mm")


def _add_environment(spec: mujoco.MjSpec, arena: str) -> None:
    if arena not in ARENA_TEXTURES:
        raise SceneError(f"unknown arena {arena!r}; valid: {', '.join(ARENA_TEXTURES)}")
    spec.visual.quality.shadowsize = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.headlight.specular = [0.05, 0.05, 0.05]
    spec.visual.map.znear = 0.01
    spec.stat.extent = 1.5
    spec.stat.center = [0.3, 0.0, 0.2]
    wb = spec.worldbody
    wb.add_light(name="top", pos=[0.4, 0.0, 1.6], dir=[0, 0, -1], type=int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL), castshadow=0,
                 diffuse=[0.55, 0.55, 0.55], specular=[0.1, 0.1, 0.1])
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], pos=[0, 0, -0.75],
                rgba=[0.3, 0.32, 0.35, 1])
    wb.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(TABLE_HALF_M), pos=list(TABLE_CENTER_M),
                rgba=list(TABLE_RGBA), friction=[0.8, 0.01, 0.0005], condim=4, contype=1, conaffinity=1)
    for sx in (1, -1):
        for sy in (1, -1):
            pos = [TABLE_CENTER_M[0] + sx * (TABLE_HALF_M[0] - 0.05), sy * (TABLE_HALF_M[1] - 0.05), -0.385]
            wb.add_geom(name=f"table_leg_{sx}_{sy}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, 0.345],
                        pos=pos, rgba=[0.4, 0.4, 0.42, 1], contype=0, conaffinity=0)


def build_spec(placements: Sequence[Placement], arena: str = "table", environment: object | None = None,
               belt: ConveyorSpec | None = None) -> mujoco.MjSpec:
    """The scene's MjSpec (not compiled), for callers that want to add things of their own.
    `environment`: a LIBERO-PRO scene variant (sim.perturb.EnvironmentVariant) restyling the arena;
    `belt`: a conveyor drawn on the table (`sim.conveyor.add_belt`)."""
    spec = mujoco.MjSpec()
    spec.modelname = "motormind_scene"
    set_model_options(spec)
    _add_environment(spec, arena)
    texture, repeat = ARENA_TEXTURES[arena]
    spec.geom("table").material = add_texture_material(spec, texture, texrepeat=(repeat, repeat))
    spec.geom("table").rgba = [1.0, 1.0, 1.0, 1.0]
    add_xarm6(spec)
    add_cameras(spec)
    if belt is not None:
        add_belt(spec, belt)
    seen: set[str] = set()
    for p in placements:
        if p.name in seen:
            raise SceneError(f"duplicate instance name {p.name!r}")
        seen.add(p.name)
        entry = get_entry(p.catalog)
        lift = 0.0005 if entry.kind != "fixture" else 0.0  # free bodies start just above what they rest on
        add_object(spec, entry.asset, p.name, (p.x_mm / 1000.0, p.y_mm / 1000.0, p.z_mm / 1000.0 + lift), p.yaw_deg,
                   look=entry.look)
    if environment is not None:
        from sim.perturb import EnvironmentVariant, apply_environment

        assert isinstance(environment, EnvironmentVariant)
        apply_environment(spec, environment)
    return spec


def subtree_bodies(model: mujoco.MjModel, root: int) -> list[int]:
    """`root` and every body below it (a fixture's drawers and knob)."""
    out = [root]
    for b in range(root + 1, model.nbody):
        parent = int(model.body_parentid[b])
        if parent in out:
            out.append(b)
    return out


def build_scene(placements: Sequence[Placement | tuple[str, str, float, float, float]], arena: str = "table",
                initial_joints: dict[str, float] | None = None, environment: object | None = None,
                belt: ConveyorSpec | None = None) -> Scene:
    """Compile a scene from placements (Placement objects or plain 5-tuples), fixture joints at
    `initial_joints` (`<instance>/<joint>`: m or rad) when it starts. Raises SceneError for
    duplicate names, overlapping footprints or an unknown joint."""
    pl = tuple(p if isinstance(p, Placement) else Placement(*p) for p in placements)
    check_overlaps(pl)
    model = build_spec(pl, arena, environment, belt).compile()
    items: dict[str, SceneItem] = {}
    for p in pl:
        entry = get_entry(p.catalog)
        bid = model.body(p.name).id
        geoms = tuple(int(g) for g in np.nonzero(np.isin(model.geom_bodyid, subtree_bodies(model, bid)))[0])
        if entry.kind != "fixture":
            jid = model.joint(f"{p.name}/free").id
            items[p.name] = SceneItem(p.name, entry, bid, geoms, int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid]), -1)
        else:
            items[p.name] = SceneItem(p.name, entry, bid, geoms, -1, -1, -1)
    joints = dict(initial_joints or {})
    for name in joints:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) < 0:
            raise SceneError(f"initial joint {name!r} is not in the scene")
    return Scene(model=model, placements=pl, items=items, table_geom=model.geom("table").id, arena=arena,
                 initial_joints=joints)
