"""The embodiment's scene for viewers: geometry once per episode, then body poses.

Everything a dashboard needs to draw the simulated robot and scene without the simulator:
bodies with their geoms (type, half sizes, local pose, colour) and the cameras with their
models, then world poses of every movable body (and the tool point, as body "tcp").
Units: millimetres, wxyz quaternions, robot base frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from harness.events import BodyPose, GeomType, SceneBody, SceneCamera, SceneDescriptionPayload, SceneGeom
from sim.cameras import CAMERA_NAMES, camera_model
from sim.libero_assets import COLLISION_GROUP

if TYPE_CHECKING:
    from sim.armsim import ArmSim

_GEOM_TYPES: dict[int, GeomType] = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
}


def _body_name(m: mujoco.MjModel, b: int) -> str:
    return m.body(b).name or ("world" if b == 0 else f"body{b}")


def _mm(values: np.ndarray, digits: int) -> tuple[float, float, float]:
    return (round(float(values[0]) * 1000.0, digits), round(float(values[1]) * 1000.0, digits),
            round(float(values[2]) * 1000.0, digits))


def _quat(values: np.ndarray, digits: int) -> tuple[float, float, float, float]:
    return (round(float(values[0]), digits), round(float(values[1]), digits), round(float(values[2]), digits),
            round(float(values[3]), digits))


def describe(sim: ArmSim, image_size: tuple[int, int], cameras: Sequence[str] = CAMERA_NAMES) -> SceneDescriptionPayload:
    """Bodies (with visible geoms) and the models of `cameras` (the ones observed) at `image_size`.
    A scene item drawn with meshes (LIBERO's scanned objects) is described by its collision boxes
    in the item's catalog colour: the event schema carries primitives, not meshes. Runs on the
    sim thread."""
    m, d = sim.model, sim.data
    bodies: dict[int, list[SceneGeom]] = {}
    items = list(sim.scene.items.values())
    for g in range(m.ngeom):
        kind = _GEOM_TYPES.get(int(m.geom_type[g]))
        if kind is None or m.geom_rgba[g][3] <= 0.0:
            continue
        rgba = m.geom_rgba[g]
        if int(m.geom_group[g]) >= 3:
            k = int(sim.geom_item[g])
            if k < 0 or int(m.geom_group[g]) != COLLISION_GROUP:
                continue
            rgba = np.asarray(items[k].entry.rgba, float)
        bodies.setdefault(int(m.geom_bodyid[g]), []).append(SceneGeom(
            type=kind, size_mm=_mm(m.geom_size[g], 3), pos_mm=_mm(m.geom_pos[g], 3),
            quat_wxyz=_quat(m.geom_quat[g], 6), rgba=_quat(rgba, 3)))
    cams = []
    for name in cameras:
        cm = camera_model(m, d, name, image_size)
        cams.append(SceneCamera.model_validate({
            "name": cm.name, "width": cm.width, "height": cm.height, "fx": cm.fx, "fy": cm.fy, "cx": cm.cx,
            "cy": cm.cy, "pose": np.round(cm.pose, 4).tolist(), "mounted": cm.mounted}))
    return SceneDescriptionPayload(
        bodies=[SceneBody(name=_body_name(m, b), geoms=geoms) for b, geoms in sorted(bodies.items())],
        cameras=cams)


def moving_bodies(sim: ArmSim) -> list[int]:
    """Bodies whose pose can change: anything below a joint, and mocap bodies."""
    m = sim.model
    out = []
    for b in range(1, m.nbody):
        root = b
        moving = False
        while root != 0:
            if m.body_jntnum[root] > 0 or m.body_mocapid[root] >= 0:
                moving = True
                break
            root = int(m.body_parentid[root])
        if moving:
            out.append(b)
    return out


def poses(sim: ArmSim, bodies: list[int]) -> dict[str, BodyPose]:
    """World poses of `bodies` plus the tool point. Runs on the sim thread."""
    m, d = sim.model, sim.data
    out: dict[str, BodyPose] = {}
    for b in bodies:
        out[_body_name(m, b)] = BodyPose(pos_mm=_mm(d.xpos[b], 2), quat_wxyz=_quat(d.xquat[b], 5))
    pos, mat = sim.tcp()
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.reshape(-1))
    out["tcp"] = BodyPose(pos_mm=_mm(pos, 2), quat_wxyz=_quat(quat, 5))
    return out


def body_names(sim: ArmSim, bodies: list[int]) -> list[str]:
    """The names `poses` gives `bodies`, then "tcp": the rows of `pose_array`."""
    return [_body_name(sim.model, b) for b in bodies] + ["tcp"]


def pose_array(model: mujoco.MjModel, data: mujoco.MjData, bodies: list[int], tcp_site: int) -> np.ndarray:
    """The poses of `poses` as one array, one row per body of `body_names` (x, y, z in mm, then
    w, x, y, z), rounded as `poses` rounds them: a vectorised read cheap enough for the stepping
    thread to take 20 times a second (the dashboard's live stream, `sim.live_stream`)."""
    rows = np.empty((len(bodies) + 1, 7))
    rows[:-1, :3] = np.round(data.xpos[bodies] * 1000.0, 2)
    rows[:-1, 3:] = np.round(data.xquat[bodies], 5)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[tcp_site])
    rows[-1, :3] = np.round(data.site_xpos[tcp_site] * 1000.0, 2)
    rows[-1, 3:] = np.round(quat, 5)
    return rows


class PoseStreamer:
    """A control hook that emits body poses every `period_s` of sim time (default 10 Hz)."""

    def __init__(self, sim_bodies: list[int], emit: Callable[[dict[str, BodyPose]], None],
                 period_s: float = 0.1) -> None:
        self._bodies, self._emit, self._period = sim_bodies, emit, period_s
        self._next = -1.0

    def __call__(self, sim: ArmSim) -> None:
        t = float(sim.data.time)
        if t + 1e-9 >= self._next:
            self._next = t + self._period
            self._emit(poses(sim, self._bodies))
