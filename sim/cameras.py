"""The cameras: two fixed RealSense-D455-like views ("front", "side"), LIBERO's "agentview", the
"wrist" camera; their harness CameraModels; rendering. `docs/cameras.md` says what each one is.

- Size: every camera renders at one image size per SimRobot, `DEFAULT_SIZE` (640x480, the D455
  colour stream's 4:3 mode) unless a caller passes `image_size` or the environment variable
  `MOTORMIND_SIM_IMAGE_SIZE` ("WxH") says otherwise (`image_size()`); the test suite sets it to
  320x240 in `tests/conftest.py` because a 640x480 frame costs ~4x a 320x240 one.
- Which cameras a SimRobot observes: `CAMERA_NAMES` (front, side, wrist) unless it is given
  `cameras` or `MOTORMIND_SIM_CAMERAS` ("front,side,wrist,agentview") lists them (`observed_cameras()`);
  `ALL_CAMERAS` is every camera the scene has. Depth (with `depth=True`): `DEPTH_CAMERAS` only.
- Intrinsics: `fy = (h/2) / tan(fovy/2)`, square pixels, principal point at the image centre;
  they follow from the vertical FOV at any size, so a smaller test size scales them exactly.

MuJoCo cameras look down their -z with y up; the harness wants OpenCV optical frames (x right,
y down, z forward): pose_cv = pose_mj @ diag(1, -1, -1, 1). Renderers hold a GL context bound to
the thread that made them, so a CameraRig must live on the simulation thread.
"""

from __future__ import annotations

import importlib
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray

from harness.state import CameraModel

if TYPE_CHECKING:
    from sim.bddl.mapping import WorkspaceTransform

DEFAULT_SIZE = (640, 480)  # width, height: the D455 colour stream's 640x480 mode
IMAGE_SIZE_ENV = "MOTORMIND_SIM_IMAGE_SIZE"
CAMERAS_ENV = "MOTORMIND_SIM_CAMERAS"

# Intel RealSense D455 colour camera (OmniVision OV9782, 1280x800, 16:10, global shutter): the
# datasheet's colour FOV is 90 x 65 deg (H x V, +-3 deg) at the native 1280x800. Its 4:3 640x480
# mode keeps the full sensor height and crops the width, so it keeps the 65 deg vertical FOV:
# fy = 240 / tan(32.5 deg) = 376.7 px and, square pixels, HFOV = 2 atan(320 / 376.7) = 80.7 deg
# (the same focal length over 1280x800 gives 91.1 x 65 deg: the datasheet's figure).
D455_COLOUR_FOV_DEG = (90.0, 65.0)
D455_FOVY = D455_COLOUR_FOV_DEG[1]

# LIBERO's agentview (Libero_Tabletop_Manipulation._setup_camera, LIBERO-PRO's
# libero-envs/problems/libero_tabletop_manipulation.py; the scene XML's own agentview is
# overridden there), in LIBERO's world frame (m, wxyz). Its table's top is at z = 0.90
# (table_offset) over the table centre (0, 0), the workspace origin the BDDL regions use. No
# fovy is given anywhere, so it is MuJoCo's default, 45 deg (vertical; LIBERO renders it square,
# 128x128, where the horizontal FOV is 45 deg too; at 4:3 it is 57.8 deg wide).
LIBERO_AGENTVIEW_POS_M = (0.6586131746834771, 0.0, 1.6103500240372423)
LIBERO_AGENTVIEW_QUAT = (0.6380177736282349, 0.3048497438430786, 0.30484986305236816, 0.6380177736282349)
LIBERO_TABLE_TOP_Z_M = 0.90
LIBERO_FOVY = 45.0


@dataclass(frozen=True)
class CameraSpec:
    """One camera of the scene: its pose in its parent body (metres, wxyz), vertical FOV, and
    whether it gives depth (a RealSense does; LIBERO's agentview and the wrist camera here do not)."""

    name: str
    pos_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    fovy_deg: float
    depth: bool
    body: Literal["world", "gripper"]
    source: str  # where the pose and the FOV come from, for docs/cameras.md and the sample script


def look_at_quat(eye: tuple[float, ...], target: tuple[float, ...], up: tuple[float, ...]) -> list[float]:
    """wxyz quaternion of a MuJoCo camera at `eye` looking at `target` with image-up near `up`."""
    f = np.asarray(target, float) - np.asarray(eye, float)
    f /= np.linalg.norm(f)
    x = np.cross(f, np.asarray(up, float))
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    mat = np.column_stack([x, y, -f])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.reshape(-1))
    return list(quat)


def _quat4(q: list[float] | NDArray[np.float64]) -> tuple[float, float, float, float]:
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def libero_agentview(transform: WorkspaceTransform | None = None
                     ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """LIBERO's agentview placed in the xArm6 base frame (eye in metres, wxyz quaternion) by the
    rigid map that moves a LIBERO table layout there (default `sim.bddl.mapping.TABLE_TRANSFORM`,
    libero_goal's): the camera keeps its pose relative to LIBERO's table, whose top is our z = 0."""
    from sim.bddl.mapping import TABLE_TRANSFORM

    t = transform or TABLE_TRANSFORM
    x_mm, y_mm = t.point(LIBERO_AGENTVIEW_POS_M[0], LIBERO_AGENTVIEW_POS_M[1])
    eye = (x_mm / 1000.0, y_mm / 1000.0, LIBERO_AGENTVIEW_POS_M[2] - LIBERO_TABLE_TOP_Z_M)
    half = math.radians(t.yaw_deg) / 2.0
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), np.array(LIBERO_AGENTVIEW_QUAT))
    quat /= np.linalg.norm(quat)
    return (round(eye[0], 6), round(eye[1], 6), round(eye[2], 6)), _quat4(quat)


def _looking(name: str, eye: tuple[float, float, float], target: tuple[float, float, float], fovy: float,
             depth: bool, source: str) -> CameraSpec:
    return CameraSpec(name, eye, _quat4(look_at_quat(eye, target, (0, 0, 1))), fovy, depth, "world", source)


# The D455 views look at what the former 50 deg views looked at, from 0.9 of their distance
# (front 1.10 m, side 1.19 m; a D455 measures depth from 0.4 m, best from 0.6 m): the wider lens
# shows the whole table and arm, and at 640x480 an object spans 1.6x the pixels (linear) it did
# at 320x240. Chosen among 0.73 (the workspace keeps its image size) to 1.0 of the distance by the
# triangulation error on sim renders, with and without a wrist view (docs/cameras.md).
FRONT_EYE_M, FRONT_TARGET_M = (1.248, 0.0, 0.732), (0.33, 0.0, 0.12)
SIDE_EYE_M, SIDE_TARGET_M = (0.398, -1.035, 0.685), (0.38, 0.0, 0.10)
_AGENTVIEW_EYE_M, _AGENTVIEW_QUAT = libero_agentview()
FIXED_CAMERAS: dict[str, CameraSpec] = {
    "front": _looking("front", FRONT_EYE_M, FRONT_TARGET_M, D455_FOVY, True,
                      "RealSense D455 colour (65 deg vertical FOV), facing the robot across the table"),
    "side": _looking("side", SIDE_EYE_M, SIDE_TARGET_M, D455_FOVY, True,
                     "RealSense D455 colour (65 deg vertical FOV), on the robot's right"),
    "agentview": CameraSpec("agentview", _AGENTVIEW_EYE_M, _AGENTVIEW_QUAT, LIBERO_FOVY, False, "world",
                            "LIBERO's agentview relative to its table, through sim.bddl.mapping.TABLE_TRANSFORM"),
}
WRIST_EYE_M = (0.065, 0.0, 0.065)  # in the gripper frame
WRIST_TARGET_M = (0.0, 0.0, 0.22)
WRIST_FOVY = 70.0
WRIST_CAMERA = CameraSpec("wrist", WRIST_EYE_M, _quat4(look_at_quat(WRIST_EYE_M, WRIST_TARGET_M, (1, 0, 0))),
                          WRIST_FOVY, False, "gripper", "on the gripper, looking past the fingers (RGB only)")
SCENE_CAMERAS: dict[str, CameraSpec] = {**FIXED_CAMERAS, "wrist": WRIST_CAMERA}
ALL_CAMERAS: tuple[str, ...] = ("front", "side", "wrist", "agentview")
CAMERA_NAMES: tuple[str, ...] = ("front", "side", "wrist")  # what a SimRobot observes by default
DEPTH_CAMERAS: tuple[str, ...] = tuple(n for n in ALL_CAMERAS if SCENE_CAMERAS[n].depth)
_CV_FROM_MJ = np.diag([1.0, -1.0, -1.0, 1.0])


def parse_size(text: str) -> tuple[int, int]:
    """"640x480" -> (640, 480)."""
    try:
        w, h = (int(v) for v in text.lower().replace("×", "x").split("x"))
    except ValueError:
        raise ValueError(f"an image size is WIDTHxHEIGHT, e.g. 640x480, not {text!r}") from None
    if w < 16 or h < 16:
        raise ValueError(f"image size {text!r} is too small (16x16 at least)")
    return w, h


def image_size() -> tuple[int, int]:
    """The image size a SimRobot renders when it is not given one: `$MOTORMIND_SIM_IMAGE_SIZE`
    ("WxH") when set, else DEFAULT_SIZE (640x480)."""
    text = os.environ.get(IMAGE_SIZE_ENV, "").strip()
    return parse_size(text) if text else DEFAULT_SIZE


def observed_cameras() -> tuple[str, ...]:
    """The cameras a SimRobot observes when it is not told: `$MOTORMIND_SIM_CAMERAS` (names,
    comma-separated) when set, else CAMERA_NAMES."""
    text = os.environ.get(CAMERAS_ENV, "").strip()
    if not text:
        return CAMERA_NAMES
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in SCENE_CAMERAS]
    if unknown or not names:
        raise ValueError(f"{CAMERAS_ENV}={text!r}: unknown camera(s) {unknown}; known: {', '.join(ALL_CAMERAS)}")
    return names


def add_cameras(spec: mujoco.MjSpec) -> None:
    """Every camera of SCENE_CAMERAS, in the world or on the gripper body."""
    for cam in SCENE_CAMERAS.values():
        body = spec.worldbody if cam.body == "world" else spec.body(cam.body)
        body.add_camera(name=cam.name, pos=list(cam.pos_m), quat=list(cam.quat_wxyz), fovy=cam.fovy_deg)


def camera_model(model: mujoco.MjModel, data: mujoco.MjData, name: str, size: tuple[int, int] = DEFAULT_SIZE) -> CameraModel:
    """The harness CameraModel of camera `name` at the current state (data must be forwarded).
    `mounted` is "fixed" for a camera in the world body, "wrist" for one that moves with a body."""
    cid = model.camera(name).id
    width, height = size
    fy = (height / 2.0) / math.tan(math.radians(float(model.cam_fovy[cid])) / 2.0)
    pose = np.eye(4)
    pose[:3, :3] = data.cam_xmat[cid].reshape(3, 3)
    pose[:3, 3] = data.cam_xpos[cid] * 1000.0
    return CameraModel(
        name=name, width=width, height=height, fx=fy, fy=fy, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0,
        pose=pose @ _CV_FROM_MJ, mounted="fixed" if int(model.cam_bodyid[cid]) == 0 else "wrist",
    )
def project(camera: CameraModel, point_mm: NDArray[np.float64]) -> tuple[float, float, float]:
    """Pixel (u, v) and depth (mm) of a base-frame point, through the CameraModel."""
    inv = np.linalg.inv(camera.pose)
    pc = inv[:3, :3] @ np.asarray(point_mm, float) + inv[:3, 3]
    return camera.fx * pc[0] / pc[2] + camera.cx, camera.fy * pc[1] / pc[2] + camera.cy, float(pc[2])


def _ensure_gl_backend() -> None:
    """If mujoco was imported before `sim` set MUJOCO_GL, its renderer picked a backend from the
    empty variable (GLFW, which needs a display). Rebind it to the backend MUJOCO_GL names now."""
    from mujoco.rendering.classic import gl_context

    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    if getattr(gl_context, "_MUJOCO_GL", wanted) == wanted or wanted not in ("egl", "osmesa"):
        return
    gl_context.GLContext = importlib.import_module(f"mujoco.{wanted}").GLContext
    gl_context._MUJOCO_GL = wanted


class CameraRig:
    """Renderers for one model, one per image size, created lazily on the calling (sim) thread."""

    def __init__(self, model: mujoco.MjModel) -> None:
        _ensure_gl_backend()
        self._model = model
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}

    def _renderer(self, size: tuple[int, int]) -> mujoco.Renderer:
        r = self._renderers.get(size)
        if r is None:
            width, height = size
            r = mujoco.Renderer(self._model, height=height, width=width)
            self._renderers[size] = r
        return r

    def rgb(self, data: mujoco.MjData, camera: str, size: tuple[int, int] = DEFAULT_SIZE) -> NDArray[np.uint8]:
        r = self._renderer(size)
        r.update_scene(data, camera=camera)
        return r.render().copy()

    def depth(self, data: mujoco.MjData, camera: str, size: tuple[int, int] = DEFAULT_SIZE) -> NDArray[np.float32]:
        """Depth in metres along the optical axis (z, as a RealSense reports it); 0 where no
        surface is in view (the far clip plane), as a RealSense marks a pixel without depth."""
        r = self._renderer(size)
        r.enable_depth_rendering()
        try:
            r.update_scene(data, camera=camera)
            depth = r.render().astype(np.float32)
        finally:
            r.disable_depth_rendering()
        far = float(self._model.vis.map.zfar * self._model.stat.extent)
        depth[depth >= far * 0.999] = 0.0
        return depth

    def segmentation(self, data: mujoco.MjData, camera: str, size: tuple[int, int] = DEFAULT_SIZE) -> NDArray[np.int32]:
        """Per-pixel geom id (-1 where no geom is seen)."""
        r = self._renderer(size)
        r.enable_segmentation_rendering()
        try:
            r.update_scene(data, camera=camera)
            seg = r.render()
        finally:
            r.disable_segmentation_rendering()
        ids = seg[..., 0].astype(np.int32)
        ids[seg[..., 1] != int(mujoco.mjtObj.mjOBJ_GEOM)] = -1
        return ids

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()
