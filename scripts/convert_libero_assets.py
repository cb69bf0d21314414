"""Convert LIBERO's object and fixture models into the compact assets shipped in sim/assets/libero/.

    python scripts/convert_libero_assets.py [SOURCE] [--out sim/assets/libero]

SOURCE defaults to ../shared/reference/libero-assets (LIBERO's asset folder, MIT). For every model
the project needs this loads LIBERO's MJCF in MuJoCo (legacy `.msh` meshes included), bakes each
visual mesh into the object frame, welds it by (position, UV), decimates it with quadric edge
collapses (`fast-simplification`, UV-chart borders kept so seams stay closed; every kept vertex
snaps to an original vertex so its UV is exact), writes it as OBJ with UVs, downscales textures to
at most 1024 px, keeps LIBERO's own collision boxes, and writes `model.json` (bodies, geoms,
materials, mass, size). Objects missing upstream (black bowl, basket meshes; several textures) get
stand-ins made here, flagged `stand_in` in their JSON and listed in PROVENANCE.md.

The run is deterministic; only this script reads SOURCE. `fast-simplification` comes from the
`assets` extra (`pip install -e .[assets]`); the project at run time reads the converted files only.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SOURCE = ROOT.parent / "shared" / "reference" / "libero-assets"
DEFAULT_OUT = ROOT / "sim" / "assets" / "libero"
MAX_TEX = 1024
HOPE_FACES = 2000  # target triangles for a scanned package (from ~15,000-29,000)
SCANNED_FACES = 1600
MIN_DECIMATE_FACES = 600  # meshes at or below this many triangles are kept as they are
# LIBERO's cabinet handles leave 16 mm between the bar and the drawer front; the xArm finger (8 mm
# pad, 12 mm link outside it) needs more to close on the bar, so the posts are lengthened by this.
HANDLE_EXTEND_MM = 14.0
SITE_TYPES = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
              int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere"}


@dataclass(frozen=True)
class Source:
    """One model to convert: LIBERO's MJCF, what kind of thing it is, the mass we give it."""

    name: str
    xml: str
    kind: str  # object (graspable) | receiver (free body that holds things) | fixture (static base)
    mass_kg: float
    mass_note: str
    description: str
    tilt_x_deg: float = 0.0  # rotation about x that stands LIBERO's model up (its y-up scans)
    faces: int = HOPE_FACES
    plain: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)  # material -> rgba stand-in
    stand_in: str = ""  # "", "bowl_of_revolution", "woven_box"
    grasp: str = "side"  # side: across a side narrower than the gripper's opening; rim: by the wall or handle
    handle_extend_mm: float = 0.0  # lengthen drawer handles' posts by this much (finger clearance behind the bar)


HOPE = "stable_hope_objects"
SCAN = "stable_scanned_objects"
TURBO = "turbosquid_objects"
SOURCES: tuple[Source, ...] = (
    Source("alphabet_soup", f"{HOPE}/alphabet_soup/alphabet_soup.xml", "object", 0.30, "a ~300 ml soup can", "an alphabet soup can", 90),
    Source("bbq_sauce", f"{HOPE}/bbq_sauce/bbq_sauce.xml", "object", 0.25, "a small sauce bottle", "a bbq sauce bottle"),
    Source("butter", f"{HOPE}/butter/butter.xml", "object", 0.12, "a 113 g butter pack", "a butter box"),
    Source("chocolate_pudding", f"{HOPE}/chocolate_pudding/chocolate_pudding.xml", "object", 0.10, "a pudding-mix box", "a chocolate pudding box"),
    Source("cookies", f"{HOPE}/cookies/cookies.xml", "object", 0.12, "a small cookie box", "a cookies box", 90),
    Source("cream_cheese", f"{HOPE}/cream_cheese/cream_cheese.xml", "object", 0.11, "a 113 g cream cheese pack", "a cream cheese box"),
    Source("ketchup", f"{HOPE}/ketchup/ketchup.xml", "object", 0.30, "a ~300 g ketchup bottle", "a ketchup bottle", 90),
    Source("milk", f"{HOPE}/milk/milk.xml", "object", 0.35, "a ~350 ml carton", "a milk carton", 90),
    Source("orange_juice", f"{HOPE}/orange_juice/orange_juice.xml", "object", 0.35, "a ~350 ml carton", "an orange juice carton", 90),
    Source("salad_dressing", f"{HOPE}/salad_dressing/salad_dressing.xml", "object", 0.30, "a ~250 ml dressing bottle", "a salad dressing bottle", 90),
    Source("tomato_sauce", f"{HOPE}/tomato_sauce/tomato_sauce.xml", "object", 0.28, "an 8 oz can", "a tomato sauce can", 90),
    Source("ramekin", f"{SCAN}/glazed_rim_porcelain_ramekin/glazed_rim_porcelain_ramekin.xml", "object", 0.15,
           "a small porcelain ramekin", "a glazed porcelain ramekin", faces=SCANNED_FACES, grasp="rim"),
    Source("plate", f"{SCAN}/plate/plate.xml", "receiver", 0.35, "a ceramic plate", "a white plate", faces=SCANNED_FACES,
           plain={"model": (0.93, 0.93, 0.91, 1.0)}),
    Source("red_bowl", f"{SCAN}/red_bowl/red_bowl.xml", "receiver", 0.25, "a ceramic bowl", "a red bowl", faces=SCANNED_FACES,
           plain={"model": (0.72, 0.10, 0.08, 1.0)}),
    Source("white_bowl", f"{SCAN}/white_bowl/white_bowl.xml", "receiver", 0.25, "a ceramic bowl", "a white bowl", faces=SCANNED_FACES,
           plain={"model": (0.92, 0.92, 0.90, 1.0)}),
    Source("black_bowl", f"{SCAN}/akita_black_bowl/akita_black_bowl.xml", "receiver", 0.20, "a small ceramic bowl",
           "a black bowl", stand_in="bowl_of_revolution"),
    Source("basket", f"{SCAN}/basket/basket.xml", "receiver", 0.40, "a woven basket", "a basket", stand_in="woven_box"),
    Source("wine_bottle", f"{TURBO}/wine_bottle/wine_bottle.xml", "object", 0.45,
           "a small (157 mm) full bottle, capped at the 0.5 kg the gripper is sized for", "a red wine bottle", faces=SCANNED_FACES),
    Source("wine_rack", f"{TURBO}/wine_rack/wine_rack.xml", "receiver", 1.20, "a wooden wine rack", "a wine rack",
           plain={"wine_rack_stoppers": (0.0, 0.345, 0.545, 0.35)}),
    Source("wooden_tray", f"{TURBO}/wooden_tray/wooden_tray.xml", "receiver", 0.50, "a wooden tray", "a wooden tray",
           plain={"wooden_tray": (0.52, 0.34, 0.18, 1.0)}),
    Source("porcelain_mug", f"{TURBO}/porcelain_mug/porcelain_mug.xml", "object", 0.30, "a porcelain mug", "a white porcelain mug",
           0.0, SCANNED_FACES, plain={"porcelain_mug": (0.94, 0.94, 0.92, 1.0)}, grasp="rim"),
    Source("red_coffee_mug", f"{TURBO}/red_coffee_mug/red_coffee_mug.xml", "object", 0.30, "a ceramic mug", "a red coffee mug",
           0.0, SCANNED_FACES, plain={"red_coffee_mug": (0.75, 0.08, 0.07, 1.0)}, grasp="rim"),
    Source("white_yellow_mug", f"{TURBO}/white_yellow_mug/white_yellow_mug.xml", "object", 0.30, "a ceramic mug",
           "a white and yellow mug", 0.0, SCANNED_FACES, plain={"white_yellow_mug": (0.96, 0.86, 0.42, 1.0)}, grasp="rim"),
    Source("wooden_cabinet", "articulated_objects/wooden_cabinet.xml", "fixture", 6.0, "a small wooden cabinet",
           "a wooden cabinet with three drawers", handle_extend_mm=HANDLE_EXTEND_MM),
    Source("flat_stove", "articulated_objects/flat_stove.xml", "fixture", 4.0, "a flat electric stove", "a flat stove with a knob"),
)
TEXTURES = ("martin_novak_wood_table.png", "table_light_wood.png", "light-gray-floor-tile.png", "gray_plaster.png",
            "light_gray_plaster.png")


# ---------------------------------------------------------------- loading LIBERO's MJCF


def _prepared_xml(path: Path) -> tuple[str, list[str], list[str]]:
    """LIBERO's MJCF with absolute file paths, textures that are absent dropped (their materials
    keep their rgba), repeated texture names made unique, meshes that are absent and geoms using
    them removed. Returns the text, the missing textures and the missing meshes."""
    tree = ET.parse(path)
    root = tree.getroot()
    comp = root.find("compiler")
    meshdir = comp.get("meshdir", "") if comp is not None else ""
    if comp is not None:
        comp.attrib.pop("meshdir", None)
    asset = root.find("asset")
    assert asset is not None
    missing_tex: list[str] = []
    missing_mesh: list[str] = []
    names: dict[str, int] = {}
    material_tex: dict[str, str] = {}
    for el in list(asset):
        file = el.get("file")
        if el.tag == "texture":
            assert file is not None
            full = path.parent / file
            if not full.exists():
                missing_tex.append(el.get("name", ""))
                asset.remove(el)
                continue
            name = el.get("name", "")
            if name in names:  # flat_stove.xml names two textures 'tex-stove_knob'
                names[name] += 1
                el.set("name", f"{name}_{names[name]}")
            else:
                names[name] = 0
            el.set("file", str(full))
            material_tex[name] = el.get("name", "")  # a later material refers to the latest one
        elif el.tag == "material":
            tex = el.get("texture")
            if tex is not None:
                if tex in missing_tex or tex not in material_tex:
                    del el.attrib["texture"]
                else:
                    el.set("texture", material_tex[tex])
        elif el.tag == "mesh":
            assert file is not None
            full = (path.parent / meshdir / file).resolve()
            if not full.exists():
                missing_mesh.append(el.get("name", ""))
                asset.remove(el)
                continue
            el.set("file", str(full))
    for parent in root.iter():
        for g in list(parent):
            if g.tag == "geom" and g.get("mesh") in missing_mesh:
                parent.remove(g)
    return ET.tostring(root, encoding="unicode"), missing_tex, missing_mesh


def _compile(path: Path) -> tuple[mujoco.MjModel, list[str], list[str]]:
    text, missing_tex, missing_mesh = _prepared_xml(path)
    return mujoco.MjModel.from_xml_string(text), missing_tex, missing_mesh


# ---------------------------------------------------------------- geometry helpers


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _quat_mat(q: np.ndarray) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, float))
    return m.reshape(3, 3)


def _box_corners(pos: np.ndarray, quat: np.ndarray, size: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return pos + (signs * size) @ _quat_mat(quat).T


def _weld(pos: np.ndarray, uv: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Corner arrays (3 per face) to an indexed mesh, merging corners equal in position and UV."""
    cols = [np.round(pos / 1e-6)]
    if uv is not None:
        cols.append(np.round(uv / 1e-6))
    key = np.hstack(cols).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    faces = inv.reshape(-1, 3)
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return pos[first], (uv[first] if uv is not None else None), faces[keep]


def _decimate(v: np.ndarray, uv: np.ndarray | None, f: np.ndarray, target: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Quadric decimation to about `target` triangles, borders (UV seams) kept; each output vertex
    is the original vertex nearest to the optimised one among those it absorbed, so its UV is exact."""
    import fast_simplification  # tooling-only dependency (the `assets` extra)

    if len(f) <= max(target, MIN_DECIMATE_FACES):
        return v, uv, f
    pts = v.astype(np.float64)
    tri = f.astype(np.int64)
    _, _, collapses = fast_simplification.simplify(pts, tri, target_count=target, return_collapses=True, preserve_border=True)
    p_out, f_out, mapping = fast_simplification.replay_simplification(pts, tri, collapses)
    n_out = len(p_out)
    best = np.full(n_out, -1, np.int64)
    best_d = np.full(n_out, np.inf)
    d = np.linalg.norm(pts - p_out[mapping], axis=1)
    for i in np.argsort(d, kind="stable")[::-1]:  # the nearest written last
        j = mapping[i]
        if d[i] <= best_d[j]:
            best[j], best_d[j] = i, d[i]
    used = np.unique(f_out)
    remap = np.full(n_out, -1, np.int64)
    remap[used] = np.arange(len(used))
    src = best[used]
    return pts[src], (uv[src] if uv is not None else None), remap[f_out]


def _write_obj(path: Path, v: np.ndarray, uv: np.ndarray | None, f: np.ndarray) -> None:
    """OBJ in metres; MuJoCo flips v (1 - v) when it reads an OBJ, so write 1 - v."""
    lines = [f"# converted from LIBERO by scripts/convert_libero_assets.py: {len(v)} vertices, {len(f)} triangles"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
    if uv is not None:
        lines += [f"vt {a:.5f} {1.0 - b:.5f}" for a, b in uv]
        lines += [f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}" for a, b, c in f]
    else:
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    path.write_text("\n".join(lines) + "\n")


def _write_texture(src: Path, dst: Path) -> tuple[int, int, int, int]:
    img = cv2.imread(str(src), cv2.IMREAD_COLOR)
    if img is None:
        raise RuntimeError(f"cannot read texture {src}")
    h, w = img.shape[:2]
    s = min(1.0, MAX_TEX / max(h, w))
    if s < 1.0:
        img = cv2.resize(img, (round(w * s), round(h * s)), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(dst), img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return w, h, img.shape[1], img.shape[0]


# ---------------------------------------------------------------- stand-ins


def _bowl_of_revolution(boxes: list[dict[str, Any]], segments: int = 48) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A bowl mesh of revolution fitted to LIBERO's collision boxes of the bowl: rim radius and
    height from the boxes' corners, a foot of 60 % of the rim, 3 mm wall. UV: u around, v along
    the profile."""
    corners = np.vstack([_box_corners(np.array(b["pos"]), np.array(b["quat"]), np.array(b["size"])) for b in boxes])
    r_rim = float(np.max(np.hypot(corners[:, 0], corners[:, 1])))
    z0, z1 = float(corners[:, 2].min()), float(corners[:, 2].max())
    h, t = z1 - z0, 0.003
    r_foot = 0.6 * r_rim
    prof = []  # (r, z) from the outer foot centre, up the outside, over the rim, down the inside
    prof.append((0.0, 0.0))
    prof.append((r_foot, 0.0))
    for k in range(1, 9):
        s = k / 8
        prof.append((r_foot + (r_rim - r_foot) * math.sin(s * math.pi / 2), h * s))
    prof.append((r_rim - t, h))
    for k in range(8, 0, -1):
        s = k / 8
        prof.append((r_foot - t + (r_rim - r_foot) * math.sin(s * math.pi / 2), t + (h - t) * s))
    prof.append((0.0, t))
    n = len(prof)
    verts, uvs = [], []
    for j in range(segments + 1):
        a = 2 * math.pi * j / segments
        for i, (r, z) in enumerate(prof):
            verts.append((r * math.cos(a), r * math.sin(a), z0 + z))
            uvs.append((j / segments, i / (n - 1)))
    faces = []
    for j in range(segments):
        for i in range(n - 1):
            a, b = j * n + i, (j + 1) * n + i
            faces.append((a, b, b + 1))
            faces.append((a, b + 1, a + 1))
    f = np.array(faces)
    v = np.array(verts)
    keep = [k for k, (a, b, c) in enumerate(f) if np.linalg.norm(np.cross(v[b] - v[a], v[c] - v[a])) > 1e-12]
    return v, np.array(uvs), f[keep]


def _woven_texture(path: Path, size: int = 256) -> None:
    """A basket-weave image: tan strands over and under, with dark gaps."""
    img = np.zeros((size, size, 3), np.uint8)
    img[:] = (40, 70, 95)  # BGR dark gaps
    cell, gap = 32, 4
    for r in range(size // cell):
        for c in range(size // cell):
            y0, x0 = r * cell, c * cell
            horizontal = (r + c) % 2 == 0
            for k in range(3):
                off = gap // 2 + k * (cell - gap) // 3
                w = (cell - gap) // 3 - 2
                shade = (95 + 25 * k, 150 + 20 * k, 190 + 15 * k)
                if horizontal:
                    cv2.rectangle(img, (x0 + 1, y0 + off), (x0 + cell - 2, y0 + off + w), shade, -1)
                else:
                    cv2.rectangle(img, (x0 + off, y0 + 1), (x0 + off + w, y0 + cell - 2), shade, -1)
    cv2.imwrite(str(path), img)


# ---------------------------------------------------------------- one model


def _descendants(model: mujoco.MjModel, root: int) -> list[int]:
    out = [root]
    for b in range(root + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.append(b)
    return out


def _material(model: mujoco.MjModel, geom: int, src: Source, tex_files: dict[int, str]) -> dict[str, Any]:
    mat_id = int(model.geom_matid[geom])
    if mat_id < 0:  # LIBERO colours this geom by its rgba
        return {"name": f"rgba_{geom}", "rgba": [float(x) for x in model.geom_rgba[geom]], "texture": None,
                "specular": 0.5, "shininess": 0.5, "plain_stand_in": False}
    name = model.mat(mat_id).name
    tex_id = int(model.mat_texid[mat_id][int(mujoco.mjtTextureRole.mjTEXROLE_RGB)])
    rgba = [float(x) for x in model.mat_rgba[mat_id]]
    plain = name in src.plain
    if plain:
        rgba = list(src.plain[name])
    return {"name": name, "rgba": rgba, "texture": tex_files.get(tex_id) if tex_id >= 0 else None,
            "specular": float(model.mat_specular[mat_id]), "shininess": float(model.mat_shininess[mat_id]),
            "plain_stand_in": plain or (tex_id < 0 and bool(src.plain))}


def convert(src: Source, source_dir: Path, out_dir: Path) -> dict[str, Any]:
    model, missing_tex, missing_mesh = _compile(source_dir / src.xml)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    dst = out_dir / src.name
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir(parents=True)
    tex_files: dict[int, str] = {}
    tex_notes: list[str] = []
    by_source: dict[Path, str] = {}
    for t in range(model.ntex):
        orig = _texture_source(source_dir / src.xml, model.tex(t).name)
        if orig not in by_source:  # LIBERO names one image under several textures
            by_source[orig] = orig.stem.replace("-", "_") + ".png"
            w, h, w2, h2 = _write_texture(orig, dst / by_source[orig])
            tex_notes.append(f"{orig.name} {w}x{h} -> {w2}x{h2}")
        tex_files[t] = by_source[orig]
    root = model.body("object").id
    bodies = _descendants(model, root)
    tilt = np.array([math.cos(math.radians(src.tilt_x_deg) / 2), math.sin(math.radians(src.tilt_x_deg) / 2), 0.0, 0.0])
    R = _quat_mat(tilt)
    out_bodies: list[dict[str, Any]] = []
    mesh_notes: list[str] = []
    geometry_notes: list[str] = []  # where we changed LIBERO's geometry (for the gripper)
    mesh_scales: dict[str, list[float]] = {}
    n_mesh = 0
    for b in bodies:
        visuals, collisions = [], []
        for g in (int(x) for x in np.nonzero(model.geom_bodyid == b)[0]):
            gpos, gquat = model.geom_pos[g].copy(), model.geom_quat[g].copy()
            gtype = int(model.geom_type[g])
            is_visual = int(model.geom_group[g]) == 1
            if is_visual and gtype == int(mujoco.mjtGeom.mjGEOM_MESH):
                mid = int(model.geom_dataid[g])
                va, nv = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
                fa, nf = model.mesh_faceadr[mid], model.mesh_facenum[mid]
                verts = model.mesh_vert[va:va + nv] @ _quat_mat(gquat).T + gpos
                faces = model.mesh_face[fa:fa + nf]
                corners = verts[faces].reshape(-1, 3)
                uv = None
                if model.mesh_texcoordnum[mid] > 0:
                    ta = model.mesh_texcoordadr[mid]
                    tc = model.mesh_texcoord[ta:ta + model.mesh_texcoordnum[mid]]
                    uv = tc[model.mesh_facetexcoord[fa:fa + nf]].reshape(-1, 2)
                v, u, f = _weld(corners, uv)
                v2, u2, f2 = _decimate(v, u, f, src.faces)
                file = f"visual_{n_mesh}.obj"
                n_mesh += 1
                visuals.append({"type": "mesh", "mesh": file, "material": _material(model, g, src, tex_files),
                                "_verts": v2, "_uv": u2, "_faces": f2})
                mesh_notes.append(f"{model.mesh(mid).name}: {len(v)} vertices / {len(f)} triangles -> {len(v2)} / {len(f2)}")
                mesh_scales[model.mesh(mid).name] = [float(x) for x in model.mesh_scale[mid]]
            elif is_visual:
                visuals.append({"type": mujoco.mjtGeom(gtype).name.removeprefix("mjGEOM_").lower(), "pos": gpos, "quat": gquat,
                                "size": model.geom_size[g].copy(),
                                "material": _material(model, g, src, tex_files)})
            elif int(model.geom_group[g]) == 0 and gtype == int(mujoco.mjtGeom.mjGEOM_BOX):
                if float(np.min(model.geom_size[g])) <= 0.0:
                    continue
                collisions.append({"type": "box", "pos": gpos, "quat": gquat, "size": model.geom_size[g].copy()})
        jnts = []
        for j in (int(x) for x in np.nonzero(model.jnt_bodyid == b)[0]):
            jnts.append({"name": model.joint(j).name, "type": mujoco.mjtJoint(int(model.jnt_type[j])).name.removeprefix("mjJNT_").lower(),
                         "axis": [float(x) for x in model.jnt_axis[j]], "pos": [float(x) for x in model.jnt_pos[j]],
                         "range": [float(x) for x in model.jnt_range[j]], "limited": bool(model.jnt_limited[j]),
                         "damping": float(model.dof_damping[model.jnt_dofadr[j]])})
        sites = [{"name": model.site(i).name, "type": SITE_TYPES[int(model.site_type[i])], "pos": model.site_pos[i].copy(),
                  "quat": model.site_quat[i].copy(), "size": model.site_size[i].copy()}
                 for i in (int(x) for x in np.nonzero(model.site_bodyid == b)[0]) if model.site(i).name]
        out_bodies.append({"name": "root" if b == root else model.body(b).name,
                           "parent": None if b == root else bodies.index(int(model.body_parentid[b])),
                           "pos": model.body_pos[b].copy() if b != root else np.zeros(3),
                           "quat": model.body_quat[b].copy() if b != root else np.array([1.0, 0, 0, 0]),
                           "joints": jnts, "visuals": visuals, "collisions": collisions, "sites": sites})
        if src.handle_extend_mm and any(j["type"] == "slide" for j in jnts):
            geometry_notes.append(_extend_handle(out_bodies[-1], src.handle_extend_mm / 1000.0))
    # Tilt the root's contents, then put the collision footprint's centre at the origin, bottom at z = 0.
    rootb = out_bodies[0]
    for item in rootb["visuals"] + rootb["collisions"] + rootb["sites"]:
        if "_verts" in item:
            item["_verts"] = item["_verts"] @ R.T
        else:
            item["pos"], item["quat"] = R @ item["pos"], _quat_mul(tilt, item["quat"])
    for ob in out_bodies[1:]:
        if ob["parent"] == 0:
            ob["pos"], ob["quat"] = R @ ob["pos"], _quat_mul(tilt, ob["quat"])
    world_boxes = _world_boxes(out_bodies)
    lo, hi = world_boxes.min(0), world_boxes.max(0)
    shift = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    for item in rootb["visuals"] + rootb["collisions"] + rootb["sites"]:
        if "_verts" in item:
            item["_verts"] = item["_verts"] + shift
        else:
            item["pos"] = item["pos"] + shift
    for ob in out_bodies[1:]:
        if ob["parent"] == 0:
            ob["pos"] = ob["pos"] + shift
    lib_lo, lib_hi = _libero_extents(model, root)
    stand_in_notes: list[str] = []
    if src.stand_in == "bowl_of_revolution":
        v, u, f = _bowl_of_revolution(rootb["collisions"])
        rootb["visuals"].append({"type": "mesh", "mesh": "visual_0.obj", "_verts": v, "_uv": u, "_faces": f,
                                 "material": {"name": "glazed_black", "rgba": [0.06, 0.06, 0.07, 1.0], "texture": None,
                                              "specular": 0.8, "shininess": 0.8, "plain_stand_in": True}})
        stand_in_notes.append(f"visual mesh of revolution fitted to LIBERO's {len(rootb['collisions'])} collision boxes, "
                              f"{len(v)} vertices, glazed black material")
    elif src.stand_in == "woven_box":
        _woven_texture(dst / "woven.png")
        for c in rootb["collisions"]:
            rootb["visuals"].append({"type": "box", "pos": c["pos"], "quat": c["quat"], "size": c["size"],
                                     "material": {"name": "woven", "rgba": [1, 1, 1, 1], "texture": "woven.png",
                                                  "texture_type": "cube", "texrepeat": [12, 12], "texuniform": True,
                                                  "specular": 0.1, "shininess": 0.1, "plain_stand_in": True}})
        stand_in_notes.append(f"visual: LIBERO's {len(rootb['collisions'])} collision boxes drawn with a generated basket-weave texture")
    for ob in out_bodies:
        for item in ob["visuals"]:
            if "_verts" in item:
                _write_obj(dst / item["mesh"], item.pop("_verts"), item.pop("_uv"), item.pop("_faces"))
    boxes = _world_boxes(out_bodies)
    size = boxes.max(0) - boxes.min(0)
    plain = sorted({v["material"]["name"] for ob in out_bodies for v in ob["visuals"] if v["material"]["plain_stand_in"]})
    meta = {
        "name": src.name, "kind": src.kind, "description": src.description, "mass_kg": src.mass_kg, "mass_note": src.mass_note,
        "grasp": src.grasp if src.kind == "object" else None,
        "libero_source": src.xml, "libero_mass_kg": round(_libero_mass(model, root), 4),
        "tilt_x_deg": src.tilt_x_deg, "scale": 1.0, "libero_mesh_scale": mesh_scales, "size_mm": [round(float(s) * 1000, 1) for s in size],
        "libero_collision_extents_mm": [round(float(s) * 1000, 1) for s in (lib_hi - lib_lo)],
        "stand_in": bool(src.stand_in) or bool(missing_mesh), "stand_in_notes": stand_in_notes,
        "plain_materials": plain, "missing_upstream": {"textures": missing_tex, "meshes": missing_mesh},
        "mesh_notes": mesh_notes, "texture_notes": tex_notes, **({"geometry_notes": geometry_notes} if geometry_notes else {}),
        "bodies": _jsonable(out_bodies),
    }
    (dst / "model.json").write_text(json.dumps(meta, indent=1) + "\n")
    return meta


def _extend_handle(body: dict[str, Any], extra: float) -> str:
    """Lengthen a drawer handle's posts by `extra` metres along the drawer's opening direction
    (the slide axis, signed towards the longer side of its range): the bar moves out by `extra`,
    the posts grow by it, the handle's visual mesh is stretched the same way (vertices between
    the drawer front and the bar's inner face linearly, the bar's rigidly). The drawer front is
    the outer face of the drawer's wide boxes (>= 100 mm across); the handle is what lies beyond."""
    j = next(j for j in body["joints"] if j["type"] == "slide")
    axis = np.asarray(j["axis"], float)
    out = axis if abs(j["range"][1]) > abs(j["range"][0]) else -axis

    def extent(c: dict[str, Any]) -> np.ndarray:
        return _box_corners(c["pos"], c["quat"], c["size"]) @ out

    def across(c: dict[str, Any]) -> float:
        pts = _box_corners(c["pos"], c["quat"], c["size"])
        return float(np.max(np.ptp(pts - np.outer(pts @ out, out), axis=0)))

    front = max(float(extent(c).max()) for c in body["collisions"] if across(c) >= 0.1)
    handle = [c for c in body["collisions"] if float(np.asarray(c["pos"]) @ out) > front]
    bar_inner = max(float(extent(c).min()) for c in handle)  # the outermost box is the bar
    s_in = bar_inner - front
    for c in handle:
        if float(extent(c).min()) >= bar_inner - 1e-6:  # the bar: moved out
            c["pos"] = np.asarray(c["pos"]) + extra * out
        else:  # a post: longer by `extra`, its outer end at the moved bar
            rot = _quat_mat(c["quat"])
            k = int(np.argmax(np.abs(rot.T @ out)))
            c["size"] = np.asarray(c["size"], float).copy()
            c["size"][k] += extra / 2
            c["pos"] = np.asarray(c["pos"]) + extra / 2 * out
    n = 0
    for v in body["visuals"]:
        if "_verts" not in v:
            continue
        s = v["_verts"] @ out - front
        if float(np.median(s)) <= 0.0:  # not the handle's mesh
            continue
        shift = np.clip(s / s_in, 0.0, 1.0) * extra
        v["_verts"] = v["_verts"] + np.outer(shift, out)
        n += 1
    return f"{body['name']}: handle posts lengthened by {extra * 1000:.0f} mm ({len(handle)} boxes, {n} mesh)"


def _texture_source(xml: Path, tex_name: str) -> Path:
    text, _, _ = _prepared_xml(xml)
    for el in ET.fromstring(text).iter("texture"):
        if el.get("name") == tex_name:
            return Path(el.get("file", ""))
    raise KeyError(tex_name)


def _world_boxes(bodies: list[dict[str, Any]]) -> np.ndarray:
    """Corners of every collision box in the root frame (bodies at their reference pose)."""
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    pts = []
    for ob in bodies:
        if ob["parent"] is None:
            p, q = np.zeros(3), np.array([1.0, 0, 0, 0])
        else:
            pp, pq = poses[ob["parent"]]
            p, q = pp + _quat_mat(pq) @ ob["pos"], _quat_mul(pq, ob["quat"])
        poses.append((p, q))
        for c in ob["collisions"]:
            pts.append(p + _box_corners(c["pos"], c["quat"], c["size"]) @ _quat_mat(q).T)
    return np.vstack(pts)


def _libero_extents(model: mujoco.MjModel, root: int) -> tuple[np.ndarray, np.ndarray]:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    inv_r, org = data.xmat[root].reshape(3, 3).T, data.xpos[root]
    pts = []
    for g in range(model.ngeom):
        if int(model.geom_group[g]) == 0 and int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_BOX) and min(model.geom_size[g]) > 0:
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, data.geom_xmat[g])
            c = _box_corners(data.geom_xpos[g], q, model.geom_size[g])
            pts.append((c - org) @ inv_r.T)
    allp = np.vstack(pts)
    return allp.min(0), allp.max(0)


def _libero_mass(model: mujoco.MjModel, root: int) -> float:
    return float(sum(model.body_mass[b] for b in _descendants(model, root)))


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return [round(float(v), 6) for v in x.reshape(-1)]
    if isinstance(x, float | np.floating):
        return round(float(x), 6)
    return x


# ---------------------------------------------------------------- provenance


def _provenance(metas: list[dict[str, Any]], textures: list[str], out_dir: Path) -> str:
    rows = []
    for m in metas:
        verts = sum(int(n.split("-> ")[1].split(" /")[0]) for n in m["mesh_notes"]) if m["mesh_notes"] else 0
        src_v = sum(int(n.split(": ")[1].split(" vertices")[0]) for n in m["mesh_notes"]) if m["mesh_notes"] else 0
        tex = "; ".join(m["texture_notes"]) or ("plain material" if not m["stand_in"] else "generated")
        stand = []
        if m["stand_in"]:
            stand.append("STAND-IN: " + "; ".join(m["stand_in_notes"]))
        if m["plain_materials"]:
            stand.append("plain material for " + ", ".join(m["plain_materials"]))
        if m.get("geometry_notes"):
            stand.append("CHANGED: " + "; ".join(m["geometry_notes"]))
        size = "x".join(f"{s:.0f}" for s in m["size_mm"])
        rows.append(f"| {m['name']} | `{m['libero_source']}` | {m['kind']} | {src_v} -> {verts} | {tex} | "
                    f"{m['libero_mass_kg']:.3f} -> {m['mass_kg']:.2f} ({m['mass_note']}) | {size} | {'; '.join(stand) or '-'} |")
    total = sum(f.stat().st_size for f in out_dir.rglob("*") if f.is_file())
    return "\n".join([
        "# Provenance of sim/assets/libero",
        "",
        "Generated by `scripts/convert_libero_assets.py` from LIBERO's asset folder (the copy in",
        "`shared/reference/libero-assets/`, MIT licence: `LICENSE` here is LIBERO's). Regenerate with",
        "`python scripts/convert_libero_assets.py` (needs the `assets` extra for `fast-simplification`).",
        "",
        "What was changed, for every model:",
        f"- Visual meshes: baked into the object frame, welded by (position, UV), decimated by quadric edge collapse "
        f"to about {HOPE_FACES} triangles (scanned packages) or {SCANNED_FACES} (other scans) with UV-chart borders kept; every "
        "kept vertex is an original vertex, so texture coordinates are exact. Written as OBJ with UVs, metres.",
        f"- Textures: downscaled (INTER_AREA) to at most {MAX_TEX} px, PNG. LIBERO's `reflectance=0.5` is dropped (reflections cost "
        "render passes).",
        "- Collision: LIBERO's own boxes from the MJCF, unchanged in size; the project's friction/solref/solimp and condim 4 are "
        "applied by the loader (`sim/libero_assets.py`) instead of LIBERO's `solref=0.001`.",
        "- Frame: rotated about x by `tilt_x_deg` where LIBERO stands its y-up scans upright (the x part of LIBERO's placement "
        "rotation; LIBERO's extra yaw is left to the scene), then shifted so that the collision footprint's centre is the "
        "origin and its bottom is z = 0.",
        "- Scale: LIBERO's mesh `scale` (0.005-1.0, listed per mesh as `libero_mesh_scale` in model.json) is baked in: the OBJ "
        "files are in metres and load at scale 1.",
        "- Fixtures (cabinet, stove): LIBERO's body tree and joints are kept as they are (the drawers' slide joints, the knob's "
        "hinge, their ranges and damping); the base is static. The cabinet's handle posts are lengthened by "
        f"{HANDLE_EXTEND_MM:.0f} mm (collision boxes and visual mesh) so a finger fits between the bar and the drawer front.",
        "- Sites: LIBERO's named sites inside the model (the BDDL regions: a drawer's inside, the cabinet's top, the stove's cook "
        "region, a basket's inside) are kept in `sites` of their body, in the same converted frame as the geoms.",
        "- Mass: LIBERO gives density 100 kg/m^3 (10-70 g for a package); we set plausible real masses (0.05-0.5 kg for what "
        "the gripper lifts), spread over the collision boxes by volume.",
        "",
        "Vertex counts are of the welded meshes (one vertex per distinct position and UV); MuJoCo's own count for LIBERO's "
        "`.msh` is three per triangle (e.g. the ketchup's 46,605 for 15,535 triangles). Triangle counts are in each model.json.",
        "",
        "| model | LIBERO source | kind | visual vertices (source -> shipped) | textures | mass kg (LIBERO -> ours) | size mm | stand-in |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "Scene textures (`textures/`): " + "; ".join(textures) + ".",
        "",
        "Stand-ins, because the files are absent from the upstream snapshot (`MISSING.txt`):",
        "- black_bowl: LIBERO's collision boxes are real; the visual is a mesh of revolution fitted to them, glazed black.",
        "- basket: LIBERO's collision boxes are real; the visual is those boxes with a generated basket-weave texture.",
        "- plain materials (colour named after the model) where LIBERO's texture is absent: plate, red/white bowls, wooden tray, "
        "the three mugs, the wine rack's stoppers (`template.png`).",
        "- tomato_sauce: its OBJ is absent upstream; converted from its `.msh`, nothing is a stand-in.",
        "",
        f"Total size of this folder when generated: {total / 1e6:.1f} MB.",
        "",
    ])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("source", nargs="?", default=str(DEFAULT_SOURCE), help="LIBERO asset folder")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (replaced model by model)")
    ap.add_argument("--only", nargs="*", default=None, help="convert only these models")
    args = ap.parse_args(argv)
    source, out = Path(args.source).resolve(), Path(args.out).resolve()
    if not (source / "LICENSE").exists():
        print(f"{source} is not LIBERO's asset folder (no LICENSE)", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    metas = []
    for src in SOURCES:
        if args.only and src.name not in args.only:
            continue
        meta = convert(src, source, out)
        metas.append(meta)
        print(f"{src.name:18s} size {meta['size_mm']} mm  mass {src.mass_kg} kg  {'; '.join(meta['mesh_notes'])}")
    tex_dir = out / "textures"
    tex_dir.mkdir(exist_ok=True)
    tex_notes = []
    for t in TEXTURES:
        w, h, w2, h2 = _write_texture(source / "textures" / t, tex_dir / t)
        tex_notes.append(f"{t} {w}x{h} -> {w2}x{h2}")
    shutil.copyfile(source / "LICENSE", out / "LICENSE")
    if not args.only:
        index = {m["name"]: {"kind": m["kind"], "stand_in": m["stand_in"]} for m in metas}
        (out / "index.json").write_text(json.dumps(index, indent=1) + "\n")
        with tempfile.NamedTemporaryFile("w", dir=out, delete=False, suffix=".md") as fh:
            fh.write(_provenance(metas, tex_notes, out))
        os.replace(fh.name, out / "PROVENANCE.md")
    total = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    print(f"total {total / 1e6:.1f} MB in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
