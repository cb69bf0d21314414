"""Scene composition with mujoco.MjSpec: table, the xArm6, catalog objects and receivers, cameras.

A scene is described by placements (catalog name, instance name, x_mm, y_mm, yaw_deg) in the
robot base frame; the table top is the z = 0 plane and the robot stands on it at the origin.
Objects get free joints (physical grasps); receivers are static mocap bodies. Placements whose
footprint circles (`footprint_radius_mm`) overlap are rejected with a SceneError.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from sim.cameras import add_cameras
from sim.catalog import CatalogEntry, Part, get_entry
from sim.errors import SceneError
from sim.xarm6 import add_xarm6, set_model_options

TABLE_RGBA = (0.62, 0.62, 0.65, 1.0)
TABLE_HALF_M = (0.55, 0.65, 0.02)
TABLE_CENTER_M = (0.30, 0.0, -0.02)
OBJ_FRICTION = (0.9, 0.01, 0.0005)
OBJ_SOLREF = (0.01, 1.0)
OBJ_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class Placement:
    """One catalog item in the scene: where its footprint centre sits on the table and its yaw."""

    catalog: str
    name: str
    x_mm: float
    y_mm: float
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class SceneItem:
    name: str
    entry: CatalogEntry
    body_id: int
    geom_ids: tuple[int, ...]
    qpos_adr: int  # free-joint qpos address, -1 for receivers
    qvel_adr: int
    mocap_id: int  # -1 for objects


@dataclass
class Scene:
    """A compiled scene: the model plus what tasks need to find their objects in it."""

    model: mujoco.MjModel
    placements: tuple[Placement, ...]
    items: dict[str, SceneItem]
    table_geom: int

    def item(self, name: str) -> SceneItem:
        from sim.errors import UnknownObject

        try:
            return self.items[name]
        except KeyError:
            raise UnknownObject(f"unknown scene object {name!r}; valid: {', '.join(sorted(self.items))}") from None


def footprint_radius_mm(entry: CatalogEntry) -> float:
    """The radius of a circle around the item's footprint on the table: exact for cylinders and
    round receivers, the circumscribed circle of the half extents otherwise (conservative)."""
    hx, hy, _ = entry.half_extents_mm
    if entry.round_inner or (len(entry.parts) == 1 and entry.parts[0].shape == "cylinder"):
        return max(hx, hy)
    return math.hypot(hx, hy)


def check_overlaps(placements: Sequence[Placement]) -> None:
    """Raise SceneError naming the first two placements whose footprint circles overlap."""
    circles = [(p, footprint_radius_mm(get_entry(p.catalog))) for p in placements]
    for i, (a, ra) in enumerate(circles):
        for b, rb in circles[i + 1:]:
            gap = math.hypot(a.x_mm - b.x_mm, a.y_mm - b.y_mm) - ra - rb
            if gap < 0.0:
                raise SceneError(
                    f"placements {a.name!r} ({a.catalog} at {a.x_mm:.0f}, {a.y_mm:.0f} mm) and {b.name!r} "
                    f"({b.catalog} at {b.x_mm:.0f}, {b.y_mm:.0f} mm) overlap: their footprint circles "
                    f"(r {ra:.0f} and {rb:.0f} mm) intersect by {-gap:.0f} mm")


def _yaw_quat(yaw_deg: float) -> list[float]:
    h = math.radians(yaw_deg) / 2
    return [math.cos(h), 0.0, 0.0, math.sin(h)]


def _part_volume(p: Part) -> float:
    if p.shape == "box":
        return 8.0 * p.half_mm[0] * p.half_mm[1] * p.half_mm[2]
    return 2.0 * math.pi * p.half_mm[0] ** 2 * p.half_mm[1]


def _add_parts(body: mujoco.MjsBody, inst: str, entry: CatalogEntry, free: bool) -> None:
    total = sum(_part_volume(p) for p in entry.parts)
    for k, p in enumerate(entry.parts):
        shape = mujoco.mjtGeom.mjGEOM_BOX if p.shape == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
        size = [v / 1000.0 for v in p.half_mm] + [0.0] * (3 - len(p.half_mm))
        geom = body.add_geom(
            name=f"{inst}/{k}", type=shape, size=size, pos=[v / 1000.0 for v in p.pos_mm], quat=_yaw_quat(p.yaw_deg),
            rgba=list(p.rgba or entry.rgba), condim=4, friction=list(OBJ_FRICTION), solref=list(OBJ_SOLREF),
            solimp=list(OBJ_SOLIMP), contype=1, conaffinity=1,
        )
        if free:
            geom.mass = entry.mass_kg * _part_volume(p) / total


def _add_environment(spec: mujoco.MjSpec) -> None:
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


def build_spec(placements: list[Placement] | tuple[Placement, ...]) -> mujoco.MjSpec:
    """The scene's MjSpec (not compiled), for callers that want to add fixtures of their own."""
    spec = mujoco.MjSpec()
    spec.modelname = "motormind_scene"
    set_model_options(spec)
    _add_environment(spec)
    add_xarm6(spec)
    add_cameras(spec)
    seen: set[str] = set()
    for p in placements:
        if p.name in seen:
            raise SceneError(f"duplicate instance name {p.name!r}")
        seen.add(p.name)
        entry = get_entry(p.catalog)
        pos = [p.x_mm / 1000.0, p.y_mm / 1000.0, 0.0005 if entry.kind == "object" else 0.0]
        is_obj = entry.kind == "object"
        body = spec.worldbody.add_body(name=p.name, pos=pos, quat=_yaw_quat(p.yaw_deg), mocap=not is_obj)
        if is_obj:
            body.add_freejoint(name=f"{p.name}/free")
        _add_parts(body, p.name, entry, free=is_obj)
    return spec


def build_scene(placements: Sequence[Placement | tuple[str, str, float, float, float]]) -> Scene:
    """Compile a scene from placements (Placement objects or plain 5-tuples). Raises SceneError
    for duplicate names or overlapping footprints."""
    pl = tuple(p if isinstance(p, Placement) else Placement(*p) for p in placements)
    check_overlaps(pl)
    model = build_spec(pl).compile()
    items: dict[str, SceneItem] = {}
    for p in pl:
        entry = get_entry(p.catalog)
        bid = model.body(p.name).id
        geoms = tuple(int(g) for g in np.nonzero(model.geom_bodyid == bid)[0])
        if entry.kind == "object":
            jid = model.joint(f"{p.name}/free").id
            items[p.name] = SceneItem(p.name, entry, bid, geoms, int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid]), -1)
        else:
            items[p.name] = SceneItem(p.name, entry, bid, geoms, -1, -1, int(model.body_mocapid[bid]))
    return Scene(model=model, placements=pl, items=items, table_geom=model.geom("table").id)
