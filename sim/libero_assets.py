"""LIBERO's objects and fixtures, converted into `sim/assets/libero/` (see its PROVENANCE.md), added
to a `mujoco.MjSpec`.

Each converted model is a folder with `model.json` (bodies, geoms, materials, mass, size), OBJ
visual meshes with UVs and PNG textures, written by `scripts/convert_libero_assets.py`. Model
names (`black_bowl`) are separate from instance names (`black_bowl_2`), so one scene can hold
two of a model: meshes, textures and materials are added to the spec once per model, bodies and
geoms once per instance, named `<instance>`, `<instance>/v<k>` (visual), `<instance>/c<k>`
(collision), `<instance>/free` (the free joint).

Objects and receivers are free bodies with their mass spread over LIBERO's collision boxes by
volume; fixtures (cabinet, stove) have a static base and keep LIBERO's joints on their parts.
Collision geoms use condim 4 (what the fingers touch) and live in geom group 3, which cameras do
not draw; visual geoms are group 1 and collide with nothing. Frames: z up, origin at the centre
of the collision footprint, bottom at z = 0, so `pos` is where the footprint centre sits.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import mujoco

from sim.errors import SceneError, UnknownCatalogEntry

ASSET_DIR = Path(__file__).resolve().parent / "assets" / "libero"
TEXTURE_DIR = ASSET_DIR / "textures"
VISUAL_GROUP = 1
COLLISION_GROUP = 3
FRICTION = (0.9, 0.01, 0.0005)  # as sim.scene's primitives
SOLREF = (0.01, 1.0)
SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
CONDIM = 4
SITE_GROUP = 4  # LIBERO's named sites (BDDL regions): drawn by no camera
_SITE_TYPES = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
               "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
FIXTURE_PART_DENSITY = 500.0  # kg/m^3 for a fixture's moving parts (wood)
_JOINT_TYPES = {"slide": mujoco.mjtJoint.mjJNT_SLIDE, "hinge": mujoco.mjtJoint.mjJNT_HINGE}


@dataclass(frozen=True)
class AssetModel:
    """One converted model: its metadata (model.json) and folder."""

    name: str
    kind: str  # object | receiver | fixture
    mass_kg: float
    size_mm: tuple[float, float, float]
    stand_in: bool
    description: str
    folder: Path
    meta: dict[str, Any]

    @property
    def graspable(self) -> bool:
        return self.kind == "object"

    @property
    def min_side_mm(self) -> float:
        return min(self.size_mm)


@dataclass(frozen=True)
class ObjectLook:
    """How one instance departs from its model (LIBERO-PRO's colour and size variants).

    `scale` multiplies every length of the instance: visual meshes (MuJoCo mesh `scale`),
    primitive visual and collision geoms (size and position), part bodies, joint positions, slide
    ranges and sites; the frame keeps its bottom at z = 0. An object's or receiver's mass stays the
    model's (a bigger package is not filled more; the gripper is sized for 0.5 kg); a fixture's
    moving parts keep their density. `rgba` colours the materials named in `materials` (all of the
    model's when empty): `paint=False` multiplies the texture by it (a tinted label), `paint=True`
    drops the texture for the plain colour. Materials and meshes the look changes are added once
    per spec as `libero/<model>/<name>@<look.name>`, so a tinted instance never recolours the
    other instances of its model; `name` must therefore identify the look within a spec."""

    name: str
    scale: float = 1.0
    rgba: tuple[float, float, float, float] | None = None
    paint: bool = False
    materials: tuple[str, ...] = ()

    def check(self, m: AssetModel) -> None:
        """Raise SceneError for a look that cannot apply to model `m`."""
        if not self.name or "/" in self.name or "@" in self.name:
            raise SceneError(f"look name {self.name!r}: give a non-empty name without '/' or '@'")
        if not (math.isfinite(self.scale) and 0.2 <= self.scale <= 5.0):
            raise SceneError(f"look {self.name!r}: scale {self.scale!r} outside 0.2..5")
        if self.rgba is not None and (len(self.rgba) != 4 or not all(0.0 <= c <= 1.0 for c in self.rgba)):
            raise SceneError(f"look {self.name!r}: rgba {self.rgba!r} is not 4 values in 0..1")
        have = sorted({v["material"]["name"] for b in m.meta["bodies"] for v in b["visuals"]})
        unknown = [x for x in self.materials if x not in have]
        if unknown:
            raise SceneError(f"look {self.name!r}: {m.name} has no material {', '.join(unknown)}; valid: {', '.join(have)}")
        if self.materials and self.rgba is None:
            raise SceneError(f"look {self.name!r}: materials {', '.join(self.materials)} named without an rgba")

    def tints(self, material: str) -> bool:
        return self.rgba is not None and (not self.materials or material in self.materials)


def _look_name(base: str, look: ObjectLook | None, changed: bool) -> str:
    return f"{base}@{look.name}" if look is not None and changed else base


def _scaled(values: Sequence[float], k: float) -> list[float]:
    return [float(v) * k for v in values]


@cache
def model_names() -> tuple[str, ...]:
    """Every converted model, sorted."""
    if not ASSET_DIR.is_dir():
        return ()
    return tuple(sorted(p.parent.name for p in ASSET_DIR.glob("*/model.json")))


@cache
def get_model(name: str) -> AssetModel:
    path = ASSET_DIR / name / "model.json"
    if not path.is_file():
        raise UnknownCatalogEntry(f"unknown LIBERO asset {name!r}; valid: {', '.join(model_names())}")
    meta = json.loads(path.read_text())
    return AssetModel(name=name, kind=meta["kind"], mass_kg=float(meta["mass_kg"]),
                      size_mm=(float(meta["size_mm"][0]), float(meta["size_mm"][1]), float(meta["size_mm"][2])),
                      stand_in=bool(meta["stand_in"]), description=meta["description"], folder=path.parent, meta=meta)


def _yaw_quat(yaw_deg: float) -> list[float]:
    h = math.radians(yaw_deg) / 2
    return [math.cos(h), 0.0, 0.0, math.sin(h)]


def _box_volume(size: Sequence[float]) -> float:
    return 8.0 * size[0] * size[1] * size[2]


def _ensure_assets(spec: mujoco.MjSpec, m: AssetModel, look: ObjectLook | None = None) -> None:
    """Meshes, textures and materials of model `m`, once per spec, named `libero/<model>/...`
    (`...@<look>` for those a look changes)."""
    prefix = f"libero/{m.name}/"
    scale = look.scale if look is not None else 1.0
    for body in m.meta["bodies"]:
        for vis in body["visuals"]:
            mat = vis["material"]
            tinted = look is not None and look.tints(mat["name"])
            mat_name = _look_name(prefix + mat["name"], look, tinted)
            rgba = list(look.rgba) if tinted and look is not None and look.rgba is not None else list(mat["rgba"])
            existing = spec.material(mat_name)
            if existing is not None and tinted and [round(float(c), 6) for c in existing.rgba] != [round(c, 6) for c in rgba]:
                raise SceneError(f"look {mat_name.split('@')[-1]!r} is used with two colours in one spec; give each look its own name")
            if existing is None:
                textures = ["", ""]
                if mat["texture"] and not (tinted and look is not None and look.paint):
                    tex_name = prefix + mat["texture"]
                    if spec.texture(tex_name) is None:
                        ttype = mujoco.mjtTexture.mjTEXTURE_CUBE if mat.get("texture_type") == "cube" else mujoco.mjtTexture.mjTEXTURE_2D
                        spec.add_texture(name=tex_name, type=ttype, file=str(m.folder / mat["texture"]))
                    textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = tex_name
                spec.add_material(name=mat_name, rgba=rgba, specular=float(mat["specular"]),
                                  shininess=float(mat["shininess"]), reflectance=0.0, textures=textures,
                                  texrepeat=list(mat.get("texrepeat", [1, 1])), texuniform=bool(mat.get("texuniform", False)))
            mesh_name = _look_name(prefix + vis["mesh"], look, scale != 1.0) if vis["type"] == "mesh" else ""
            if mesh_name and spec.mesh(mesh_name) is None:
                spec.add_mesh(name=mesh_name, file=str(m.folder / vis["mesh"]), scale=[scale] * 3)


def _add_geoms(body: mujoco.MjsBody, instance: str, m: AssetModel, spec_body: dict[str, Any], counter: list[int],
               mass_per_m3: float, look: ObjectLook | None = None) -> None:
    prefix = f"libero/{m.name}/"
    k = look.scale if look is not None else 1.0
    for vis in spec_body["visuals"]:
        material = _look_name(prefix + vis["material"]["name"], look, look is not None and look.tints(vis["material"]["name"]))
        kw: dict[str, Any] = {"name": f"{instance}/v{counter[0]}", "material": material,
                              "contype": 0, "conaffinity": 0, "group": VISUAL_GROUP, "density": 0.0}
        counter[0] += 1
        if vis["type"] == "mesh":
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=_look_name(prefix + vis["mesh"], look, k != 1.0), **kw)
        else:
            gtype = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
                     "sphere": mujoco.mjtGeom.mjGEOM_SPHERE, "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE}[vis["type"]]
            body.add_geom(type=gtype, size=_scaled(vis["size"], k), pos=_scaled(vis["pos"], k), quat=list(vis["quat"]), **kw)
    for col in spec_body["collisions"]:
        size = _scaled(col["size"], k)
        body.add_geom(name=f"{instance}/c{counter[1]}", type=mujoco.mjtGeom.mjGEOM_BOX, size=size,
                      pos=_scaled(col["pos"], k), quat=list(col["quat"]), group=COLLISION_GROUP, contype=1, conaffinity=1,
                      condim=CONDIM, friction=list(FRICTION), solref=list(SOLREF), solimp=list(SOLIMP),
                      mass=mass_per_m3 * _box_volume(size), rgba=[0.8, 0.8, 0.8, 0.3])
        counter[1] += 1


def _add_sites(body: mujoco.MjsBody, instance: str, spec_body: dict[str, Any]) -> None:
    """LIBERO's named sites of one body (the BDDL regions) as `<instance>/<site>`, group 4, invisible."""
    for site in spec_body.get("sites", ()):
        body.add_site(name=f"{instance}/{site['name']}", type=_SITE_TYPES[site["type"]], pos=list(site["pos"]),
                      quat=list(site["quat"]), size=list(site["size"]), group=SITE_GROUP, rgba=[0.8, 0.8, 0.0, 0.0])


def add_object(spec: mujoco.MjSpec, model: str, instance: str, pos: Sequence[float] = (0.0, 0.0, 0.0),
               yaw_deg: float = 0.0, *, parent: mujoco.MjsBody | None = None,
               look: ObjectLook | None = None) -> mujoco.MjsBody:
    """Add an instance of converted model `model` to `spec` with its footprint centre at `pos`
    (metres, in `parent`'s frame, the world by default) turned by `yaw_deg` about z. Objects and
    receivers get a free joint `<instance>/free`; fixtures are static with their parts' joints
    named `<instance>/<joint>`. LIBERO's named sites (BDDL regions) become sites `<instance>/<site>`
    on their part's body (a drawer's region moves with the drawer), group 4, transparent. Returns
    the instance's body. `look` scales or recolours this instance only (ObjectLook). Raises
    SceneError for a name the spec already holds or a look that does not fit the model,
    UnknownCatalogEntry for an unknown model."""
    m = get_model(model)
    if spec.body(instance) is not None:
        raise SceneError(f"duplicate instance name {instance!r}")
    if look is not None:
        look.check(m)
    k = look.scale if look is not None else 1.0
    _ensure_assets(spec, m, look)
    bodies = m.meta["bodies"]
    free = m.kind != "fixture"
    if free:
        vol = sum(_box_volume(_scaled(c["size"], k)) for c in bodies[0]["collisions"])
        root_density = m.mass_kg / vol
    else:
        root_density = 0.0
    where = parent if parent is not None else spec.worldbody
    root = where.add_body(name=instance, pos=list(pos), quat=_yaw_quat(yaw_deg))
    if free:
        root.add_freejoint(name=f"{instance}/free")
    else:
        root.add_geom(name=f"{instance}/anchor", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.001], contype=0,
                      conaffinity=0, group=COLLISION_GROUP, mass=m.mass_kg)
    counter = [0, 0]
    made = [root]
    _add_geoms(root, instance, m, bodies[0], counter, root_density, look)
    _add_sites(root, instance, bodies[0])
    for b in bodies[1:]:
        child = made[b["parent"]].add_body(name=f"{instance}/{b['name']}", pos=_scaled(b["pos"], k), quat=list(b["quat"]))
        for j in b["joints"]:
            jtype = _JOINT_TYPES.get(j["type"])
            if jtype is None:
                raise SceneError(f"{m.name}: joint {j['name']!r} has type {j['type']!r}; valid: {', '.join(_JOINT_TYPES)}")
            rng = [float(v) for v in j["range"]]  # radians for a hinge in model.json; the spec may read degrees
            if jtype == mujoco.mjtJoint.mjJNT_HINGE and spec.compiler.degree:
                rng = [math.degrees(v) for v in rng]
            if jtype == mujoco.mjtJoint.mjJNT_SLIDE:
                rng = _scaled(rng, k)  # a drawer's travel scales with the drawer
            child.add_joint(name=f"{instance}/{j['name']}", type=jtype, axis=list(j["axis"]), pos=_scaled(j["pos"], k),
                            range=rng, limited=int(mujoco.mjtLimited.mjLIMITED_TRUE if j["limited"]
                                                              else mujoco.mjtLimited.mjLIMITED_FALSE),
                            damping=float(j["damping"]), armature=0.001)
        _add_geoms(child, instance, m, b, counter, FIXTURE_PART_DENSITY, look)
        _add_sites(child, instance, b)
        made.append(child)
    if k != 1.0:
        for body in made:  # the named sites (BDDL regions) scale with their part
            for site in body.sites:
                site.pos = _scaled(site.pos, k)
                site.size = _scaled(site.size, k)
    return root


def texture_path(name: str) -> Path:
    """A converted scene texture (table, floor, walls) by file name, e.g. `martin_novak_wood_table.png`."""
    p = TEXTURE_DIR / name
    if not p.is_file():
        have = sorted(x.name for x in TEXTURE_DIR.glob("*.png")) if TEXTURE_DIR.is_dir() else []
        raise UnknownCatalogEntry(f"unknown LIBERO texture {name!r}; valid: {', '.join(have)}")
    return p


def add_texture_material(spec: mujoco.MjSpec, texture: str, name: str | None = None,
                         texrepeat: tuple[float, float] = (1.0, 1.0), specular: float = 0.1) -> str:
    """A material showing a converted scene texture (2D, uniform repeat per metre); returns its name."""
    mat_name = name or f"libero/textures/{texture}"
    if spec.material(mat_name) is None:
        tex_name = f"libero/textures/{texture}"
        if spec.texture(tex_name) is None:
            spec.add_texture(name=tex_name, type=mujoco.mjtTexture.mjTEXTURE_2D, file=str(texture_path(texture)))
        textures = ["", ""]
        textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = tex_name
        spec.add_material(name=mat_name, textures=textures, texrepeat=list(texrepeat), texuniform=True,
                          specular=specular, reflectance=0.0)
    return mat_name
