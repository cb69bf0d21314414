"""The real arm for viewers: the xArm6's links as simple geometry (`scene_description`) and their
poses from measured joints by forward kinematics (`scene_poses`), so the dashboard mirrors a real
arm exactly as it mirrors the simulated one (`sim/scene_stream.py`).

Bodies: "world" (the table plane and the base column, never moving) and "link1".."link6", one per
DH frame of `kinematics.DH_PARAMS`; each link is drawn as capsules along its DH offsets (`d` along
the previous z, then `a` along x), link6 also carries the gripper up to the tool point. The tool
point is body "tcp" in the poses (a wrist camera's frustum follows it). Units: mm, wxyz quaternions,
robot base frame.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from hardware.xarm.kinematics import DH_PARAMS, Mat4, _dh, pose_matrix
from harness.events import BodyPose, SceneBody, SceneCamera, SceneDescriptionPayload, SceneGeom, ScenePosesPayload
from harness.state import CameraModel

LINK_RADIUS_MM = 45.0
LINK_RGBA = (0.86, 0.86, 0.88, 1.0)
GRIPPER_RGBA = (0.25, 0.25, 0.28, 1.0)
TABLE_RGBA = (0.72, 0.62, 0.5, 1.0)
LINKS = tuple(f"link{i}" for i in range(1, 7))


def quat_wxyz(r: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """A rotation matrix as a unit quaternion (w, x, y, z), w >= 0."""
    m = np.asarray(r, dtype=np.float64)
    tr = float(np.trace(m))
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k]) * 2
        v = [0.0, 0.0, 0.0]
        v[i], v[j], v[k] = 0.25 * s, (m[j, i] + m[i, j]) / s, (m[k, i] + m[i, k]) / s
        q = ((m[k, j] - m[j, k]) / s, v[0], v[1], v[2])
    w, x, y, z = (float(c) for c in q)
    sign = -1.0 if w < 0 else 1.0
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return (sign * w / n, sign * x / n, sign * y / n, sign * z / n)


def _rounded(v: Sequence[float] | NDArray[np.float64], digits: int) -> tuple[float, float, float]:
    return (round(float(v[0]), digits), round(float(v[1]), digits), round(float(v[2]), digits))


def _segment(a: NDArray[np.float64], b: NDArray[np.float64], radius: float,
             rgba: tuple[float, float, float, float]) -> SceneGeom | None:
    """A capsule from `a` to `b` (its body's frame), or None when they coincide."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length < 1e-6:
        return None
    z = axis / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    rot = np.column_stack([x, np.cross(z, x), z])
    return SceneGeom(type="capsule", size_mm=(radius, round(length / 2, 3), 0.0), pos_mm=_rounded((a + b) / 2, 3),
                     quat_wxyz=tuple(round(c, 6) for c in quat_wxyz(rot)), rgba=rgba)  # type: ignore[arg-type]


def _link_geoms(a: float, alpha: float, d: float) -> list[SceneGeom]:
    """A DH link in its own frame: the previous frame's origin lies at Rx(-alpha) (-a, 0, -d) and
    the corner between the `d` and `a` offsets at (-a, 0, 0), whatever the joint angle."""
    inv = np.linalg.inv(_dh(a, alpha, d, 0.0))
    p0, p1, p2 = np.asarray(inv[:3, 3], dtype=np.float64), np.array([-a, 0.0, 0.0]), np.zeros(3)
    geoms = [_segment(p0, p1, LINK_RADIUS_MM, LINK_RGBA), _segment(p1, p2, LINK_RADIUS_MM, LINK_RGBA)]
    return [g for g in geoms if g is not None]


def describe_arm(cameras: Sequence[CameraModel], tcp_offset: Sequence[float] = (0, 0, 172, 0, 0, 0),
                 table_z_mm: float = 0.0) -> SceneDescriptionPayload:
    """The `scene_description` of the arm: links, gripper, table and the cameras (base-frame poses)."""
    world = [SceneGeom(type="plane", size_mm=(600.0, 600.0, 0.0), pos_mm=(400.0, 0.0, round(table_z_mm - 1.0, 3)),
                       quat_wxyz=(1.0, 0.0, 0.0, 0.0), rgba=TABLE_RGBA),
             SceneGeom(type="cylinder", size_mm=(60.0, 60.0, 0.0), pos_mm=(0.0, 0.0, 60.0),
                       quat_wxyz=(1.0, 0.0, 0.0, 0.0), rgba=LINK_RGBA)]
    bodies = [SceneBody(name="world", geoms=world)]
    for name, (a, alpha, d, _offset) in zip(LINKS, DH_PARAMS, strict=True):
        geoms = _link_geoms(a, alpha, d)
        if name == "link6":
            tip = np.asarray(tcp_offset[:3], dtype=np.float64)
            gripper = _segment(np.zeros(3), tip, 30.0, GRIPPER_RGBA)
            geoms += [gripper] if gripper is not None else []
        bodies.append(SceneBody(name=name, geoms=geoms))
    cams = [SceneCamera(name=c.name, width=c.width, height=c.height, fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy,
                        pose=np.round(c.pose, 4).tolist(), mounted=c.mounted) for c in cameras]  # type: ignore[arg-type]
    return SceneDescriptionPayload(bodies=bodies, cameras=cams)


def _pose(t: Mat4) -> BodyPose:
    return BodyPose(pos_mm=_rounded(t[:3, 3], 2), quat_wxyz=tuple(round(c, 5) for c in quat_wxyz(t[:3, :3])))  # type: ignore[arg-type]


def link_poses(joints_deg: Sequence[float], tcp_offset: Sequence[float] = (0, 0, 0, 0, 0, 0)) -> dict[str, BodyPose]:
    """Base-frame poses of link1..link6 and the tool point ("tcp") at the measured joints."""
    if len(joints_deg) < 6:
        raise ValueError(f"the xArm6 has 6 joints; got {len(joints_deg)} angles")
    out: dict[str, BodyPose] = {}
    t = np.eye(4)
    for name, (a, alpha, d, offset), q in zip(LINKS, DH_PARAMS, joints_deg[:6], strict=False):
        t = t @ _dh(a, alpha, d, float(q) + offset)
        out[name] = _pose(t)
    out["tcp"] = _pose(t @ pose_matrix(tcp_offset))
    return out


class PoseStream:
    """A thread that emits `poses()` every `period_s` (default 10 Hz) while they change, and at
    least every `idle_s` when they do not; `stop()` ends it."""

    def __init__(self, poses: Callable[[], ScenePosesPayload], emit: Callable[[ScenePosesPayload], object],
                 period_s: float = 0.1, idle_s: float = 1.0) -> None:
        self._poses, self._emit, self._period, self._idle = poses, emit, period_s, idle_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="arm-pose-stream", daemon=True)
        self.emitted = 0

    def start(self) -> PoseStream:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        last: dict[str, BodyPose] | None = None
        quiet = 0.0
        while not self._stop.wait(self._period):
            try:
                payload = self._poses()
            except Exception:  # noqa: BLE001 - a failed read skips one sample; the episode reports faults
                continue
            quiet += self._period
            if payload.bodies != last or quiet >= self._idle:
                self._emit(payload)
                self.emitted += 1
                last, quiet = payload.bodies, 0.0
