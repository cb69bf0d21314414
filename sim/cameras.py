"""Scene cameras ("front", "side") and the "wrist" camera, their harness CameraModels, rendering.

MuJoCo cameras look down their -z with y up; the harness wants OpenCV optical frames (x right,
y down, z forward): pose_cv = pose_mj @ diag(1, -1, -1, 1). Renderers hold a GL context bound to
the thread that made them, so a CameraRig must live on the simulation thread.
"""

from __future__ import annotations

import importlib
import math
import os

import mujoco
import numpy as np
from numpy.typing import NDArray

from harness.state import CameraModel

DEFAULT_SIZE = (320, 240)  # width, height
FIXED_CAMERAS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float], float]] = {
    # name: (eye m, look-at m, fovy deg)
    "front": ((1.35, 0.0, 0.80), (0.33, 0.0, 0.12), 50.0),
    "side": ((0.40, -1.15, 0.75), (0.38, 0.0, 0.10), 50.0),
}
WRIST_EYE_M = (0.065, 0.0, 0.065)  # in the gripper frame
WRIST_TARGET_M = (0.0, 0.0, 0.22)
WRIST_FOVY = 70.0
CAMERA_NAMES: tuple[str, ...] = ("front", "side", "wrist")
_CV_FROM_MJ = np.diag([1.0, -1.0, -1.0, 1.0])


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


def add_cameras(spec: mujoco.MjSpec) -> None:
    for name, (eye, target, fovy) in FIXED_CAMERAS.items():
        spec.worldbody.add_camera(name=name, pos=list(eye), quat=look_at_quat(eye, target, (0, 0, 1)), fovy=fovy)
    gripper = spec.body("gripper")
    gripper.add_camera(name="wrist", pos=list(WRIST_EYE_M), quat=look_at_quat(WRIST_EYE_M, WRIST_TARGET_M, (1, 0, 0)),
                       fovy=WRIST_FOVY)


def camera_model(model: mujoco.MjModel, data: mujoco.MjData, name: str, size: tuple[int, int] = DEFAULT_SIZE) -> CameraModel:
    """The harness CameraModel of camera `name` at the current state (data must be forwarded)."""
    cid = model.camera(name).id
    width, height = size
    fy = (height / 2.0) / math.tan(math.radians(float(model.cam_fovy[cid])) / 2.0)
    pose = np.eye(4)
    pose[:3, :3] = data.cam_xmat[cid].reshape(3, 3)
    pose[:3, 3] = data.cam_xpos[cid] * 1000.0
    return CameraModel(
        name=name, width=width, height=height, fx=fy, fy=fy, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0,
        pose=pose @ _CV_FROM_MJ, mounted="wrist" if name == "wrist" else "fixed",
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
        r = self._renderer(size)
        r.enable_depth_rendering()
        try:
            r.update_scene(data, camera=camera)
            return r.render().astype(np.float32)
        finally:
            r.disable_depth_rendering()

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
