"""The seeded layout of a LIBERO task: its `:init` placements in the xArm6's base frame.

- On/In a workspace region: a point drawn uniformly from one of the region's rectangles (after
  the mapping's rigid transform), the yaw drawn from LIBERO's yaw range for the region, or
  uniformly over a full turn where LIBERO gives none (its sampler's `rotation=None`). A draw whose
  footprint overlaps an item already placed is redrawn.
- On another instance: centred on it, resting on its top (a fixture's top surface site, the
  cabinet's `top_side` or the stove's `cook_region`, where it has one).
- In/On a fixture region (a drawer's inside, the stove's cooking zone): centred on the region's
  site, resting on its floor (In) or on its top (On). Site poses come from the model's metadata
  and the fixture's placement, so the layout is known before the scene is compiled.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from numpy.typing import NDArray

from sim.bddl.mapping import InitPlacement, MappedTask, WorkspaceRegion
from sim.catalog import get_entry
from sim.errors import SceneError
from sim.libero_assets import get_model
from sim.scene import Placement, footprint_gap_mm
from sim.tasks.predicates import RegionBox, quat_matrix

CLEARANCE_MM = 2.0
TRIES = 60
MAX_PUSH_MM = 60.0
SURFACE_SITES = {"wooden_cabinet": "top_side", "flat_stove": "cook_region", "wine_rack": "top_region"}
"""The site a thing put On a fixture instance (not one of its regions) rests on."""


def _rz(yaw_deg: float) -> NDArray[np.float64]:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@cache
def _body_frames(model: str) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]:
    """Each body's (position mm, rotation) in the model's own frame, at zero joints."""
    frames: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    for k, b in enumerate(get_model(model).meta["bodies"]):
        pos = np.asarray(b.get("pos", (0.0, 0.0, 0.0)), float) * 1000.0
        rot = quat_matrix(tuple(b.get("quat", (1.0, 0.0, 0.0, 0.0))))  # type: ignore[arg-type]
        if k == 0:
            frames.append((np.zeros(3), np.eye(3)))
        else:
            ppos, prot = frames[int(b["parent"])]
            frames.append((ppos + prot @ pos, prot @ rot))
    return tuple(frames)


def _boxes(model: str, key: str) -> list[tuple[dict[str, object], NDArray[np.float64], NDArray[np.float64]]]:
    """(entry, position mm, rotation) of each box in the bodies' `key` list ("sites", "collisions")."""
    out = []
    for b, (bpos, brot) in zip(get_model(model).meta["bodies"], _body_frames(model), strict=True):
        for e in b.get(key, []):
            if e["type"] != "box":
                continue
            out.append((e, bpos + brot @ (np.asarray(e["pos"], float) * 1000.0),
                        brot @ quat_matrix(tuple(e["quat"]))))  # type: ignore[arg-type]
    return out


@cache
def model_sites(model: str) -> dict[str, tuple[tuple[float, ...], tuple[tuple[float, ...], ...], tuple[float, ...]]]:
    """{site: (position mm, rotation, half size mm)} in the model's own frame, at zero joints."""
    return {str(e["name"]): (tuple(float(v) for v in p), tuple(tuple(float(v) for v in row) for row in r),
                             tuple(float(v) * 1000.0 for v in e["size"]))  # type: ignore[attr-defined]
            for e, p, r in _boxes(model, "sites")}


def surface_top_mm(placement: Placement, x_mm: float, y_mm: float) -> float | None:
    """The highest top of `placement`'s collision boxes over the point (x, y) (base frame, mm),
    at zero joints; None where none lies under it. LIBERO's surface sites do not always sit on
    the collision surface (the stove's cook_region lies 23 mm under its burner plate's top):
    what is put there rests on the geometry, not on the site."""
    entry = get_entry(placement.catalog)
    k = entry.look.scale if entry.look is not None else 1.0  # a LIBERO-PRO size variant
    origin = np.array([placement.x_mm, placement.y_mm, placement.z_mm])
    q = _rz(placement.yaw_deg).T @ (np.array([x_mm, y_mm, 0.0]) - origin) / k
    top = None
    for e, p, r in _boxes(entry.asset, "collisions"):
        if abs(r[2, 2]) < 0.999:  # only upright boxes make a surface to rest on
            continue
        half = np.asarray(e["size"], float) * 1000.0  # type: ignore[arg-type]
        d = r.T @ (q - p)
        if abs(d[0]) <= half[0] and abs(d[1]) <= half[1]:
            z = float(origin[2] + k * (p[2] + abs(r[2, 2]) * half[2]))
            top = z if top is None else max(top, z)
    return top


def site_box(placement: Placement, site: str, joints: dict[str, float] | None = None) -> RegionBox:
    """A fixture's or receiver's site in the base frame, for the item placed at `placement`, its
    slide joints at `joints` (`<instance>/<joint>`; zero where absent)."""
    entry = get_entry(placement.catalog)
    sites = model_sites(entry.asset)
    if site not in sites:
        raise SceneError(f"{placement.catalog} has no site {site!r}; sites: {', '.join(sorted(sites)) or 'none'}")
    p, r, half = sites[site]
    k = entry.look.scale if entry.look is not None else 1.0  # a LIBERO-PRO size variant scales its sites
    half = (half[0] * k, half[1] * k, half[2] * k)
    rz = _rz(placement.yaw_deg)
    local = (np.asarray(p) + _joint_shift(entry.asset, site, joints or {}, placement.name)) * k
    c = np.array([placement.x_mm, placement.y_mm, placement.z_mm]) + rz @ local
    rot = rz @ np.asarray(r)
    return RegionBox(f"{placement.name}_{site}", (float(c[0]), float(c[1]), float(c[2])),
                     tuple(tuple(float(v) for v in row) for row in rot), (half[0], half[1], half[2]),
                     owner=placement.name)


INIT_JOINT = {"Open": -0.15, "Close": 0.0, "TurnOn": 1.0, "TurnOff": 0.0}
"""Joint values for LIBERO's initial articulation states: inside LIBERO's ranges (a drawer is
open below -0.14 m, closed above 0; the stove is on from 0.5 rad, off below 0)."""


def initial_joints(task: MappedTask) -> dict[str, float]:
    """`<instance>/<joint>` -> value for the task's `(:init (Open ...))` and the like."""
    from sim.tasks.judge import articulation_joint

    return {articulation_joint(st.subject)[1]: INIT_JOINT[st.predicate] for st in task.init_states}


def _joint_shift(model: str, site: str, joints: dict[str, float], instance: str) -> NDArray[np.float64]:
    """How far (model frame, mm) a site moves with its body's slide joints at `joints`."""
    shift = np.zeros(3)
    for b in get_model(model).meta["bodies"]:
        if any(s["name"] == site for s in b.get("sites", [])):
            for j in b.get("joints", []):
                q = joints.get(f"{instance}/{j['name']}", 0.0)
                if j["type"] == "slide":
                    shift += np.asarray(j["axis"], float) * q * 1000.0
    return shift


def world_extent_z(box: RegionBox) -> float:
    return float((np.abs(np.asarray(box.rotation)) @ np.asarray(box.half_mm))[2])


def workspace_boxes(task: MappedTask) -> dict[str, RegionBox]:
    """The task's table (or floor) regions as flat boxes on the surface, for On(x, region)."""
    out: dict[str, RegionBox] = {}
    for r in task.regions:
        (cx, cy), (hx, hy) = r.centers_mm[0], r.half_sizes_mm[0]
        rot = _rz(r.frame_yaw_deg)
        out[r.name] = RegionBox(r.name, (cx, cy, 0.0), tuple(tuple(float(v) for v in row) for row in rot),
                                (hx, hy, 1.0), owner=None)
    return out


class _Sampler:
    def __init__(self, task: MappedTask, seed: int) -> None:
        self.task = task
        self.rng = np.random.default_rng(seed)
        self.models = {i.name: i.model for i in (*task.fixtures, *task.objects)}
        self.regions = {r.name: r for r in task.regions}
        self.placed: dict[str, Placement] = {}
        self.joints = initial_joints(task)

    def run(self) -> list[Placement]:
        pending = list(self.task.placements)
        # fixtures, then what stands on the table, then what rests on something placed before it
        pending.sort(key=lambda p: (get_entry(self.models[p.instance]).kind != "fixture" and
                                    get_entry(self.models[p.instance]).asset != "wine_rack",
                                    p.where_kind != "workspace_region"))
        for _ in range(len(pending) + 1):
            waiting = []
            for p in pending:
                if p.where_kind == "workspace_region":
                    self.placed[p.instance] = self.on_region(p)
                elif self.support_of(p) in self.placed:
                    self.placed[p.instance] = self.on_support(p)
                else:
                    waiting.append(p)
            pending = waiting
            if not pending:
                break
        if pending:
            raise SceneError(f"{self.task.source}: cannot place {', '.join(p.instance for p in pending)}: "
                             "their supports are never placed")
        return [self.placed[p.instance] for p in self.task.placements]

    def support_of(self, p: InitPlacement) -> str:
        if p.where_kind == "instance":
            return p.where
        owner = next(f.owner for f in self.task.fixture_regions if f.name == p.where)
        return owner

    def on_region(self, p: InitPlacement) -> Placement:
        region: WorkspaceRegion = self.regions[p.where]
        model = self.models[p.instance]
        for _ in range(TRIES):
            k = int(self.rng.integers(len(region.centers_mm)))
            (cx, cy), (hx, hy) = region.centers_mm[k], region.half_sizes_mm[k]
            u, v = float(self.rng.uniform(-hx, hx)), float(self.rng.uniform(-hy, hy))
            c, s = math.cos(math.radians(region.frame_yaw_deg)), math.sin(math.radians(region.frame_yaw_deg))
            x, y = cx + c * u - s * v, cy + s * u + c * v
            if region.object_yaw_deg is not None:
                lo, hi = region.object_yaw_deg
                yaw = float(self.rng.uniform(lo, hi)) if lo != hi else lo
            elif get_entry(model).kind == "fixture":
                yaw = region.frame_yaw_deg  # a fixture keeps LIBERO's orientation (its knob, its drawers)
            else:
                yaw = float(self.rng.uniform(-180.0, 180.0))
            cand = Placement(model, p.instance, round(x, 1), round(y, 1), round(yaw, 1))
            if self.clear(cand):
                return cand
        return self.pushed_apart(p, model, region)

    def clear(self, cand: Placement) -> bool:
        return all(footprint_gap_mm(cand, q) >= CLEARANCE_MM for q in self.placed.values() if q.on_table)

    def pushed_apart(self, p: InitPlacement, model: str, region: WorkspaceRegion) -> Placement:
        """LIBERO's regions are often 20 mm squares laid out tighter than our footprints (LIBERO
        checks a smaller `horizontal_radius`): move the region's centre away from what it
        overlaps, in 2 mm steps, at most MAX_PUSH_MM."""
        x, y = region.centers_mm[0]
        yaw = region.frame_yaw_deg if get_entry(model).kind == "fixture" else 0.0
        for _ in range(int(MAX_PUSH_MM / 2.0)):
            cand = Placement(model, p.instance, round(x, 1), round(y, 1), round(yaw, 1))
            hits = [q for q in self.placed.values() if q.on_table and footprint_gap_mm(cand, q) < CLEARANCE_MM]
            if not hits:
                return cand
            dx = sum(x - q.x_mm for q in hits)
            dy = sum(y - q.y_mm for q in hits)
            n = math.hypot(dx, dy) or 1.0
            x, y = x + 2.0 * dx / n, y + 2.0 * dy / n
        raise SceneError(f"{self.task.source}: no spot in {p.where} for {p.instance} ({model}) clear of "
                         f"{', '.join(self.placed)}, even {MAX_PUSH_MM:g} mm from the region")

    def on_support(self, p: InitPlacement) -> Placement:
        model = self.models[p.instance]
        support = self.placed[self.support_of(p)]
        if p.where_kind == "fixture_region":
            site = p.where[len(support.name) + 1:]
            box = site_box(support, site, self.joints)
            dz = world_extent_z(box)
            z = box.center_mm[2] - dz if p.relation == "in" else box.center_mm[2] + dz
            x, y = box.center_mm[0], box.center_mm[1]
            if p.relation == "on":
                z = max(z, surface_top_mm(support, x, y) or z)
        elif get_entry(support.catalog).asset in SURFACE_SITES:
            box = site_box(support, SURFACE_SITES[get_entry(support.catalog).asset])
            x, y, z = box.center_mm[0], box.center_mm[1], box.center_mm[2] + world_extent_z(box)
            z = max(z, surface_top_mm(support, x, y) or z)
        else:
            x, y = support.x_mm, support.y_mm
            z = support.z_mm + get_entry(support.catalog).height_mm
        yaw = float(self.rng.uniform(-180.0, 180.0))
        return Placement(model, p.instance, round(x, 1), round(y, 1), round(yaw, 1), z_mm=round(z + 1.0, 1),
                         support=support.name)


def sample_bddl_layout(task: MappedTask, seed: int) -> list[Placement]:
    """The seeded placements of every fixture and object of `task` (base frame, mm)."""
    return _Sampler(task, seed).run()
