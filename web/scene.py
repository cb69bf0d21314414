"""The 3D mirror: bodies and geoms from `scene_description`, poses from `scene_poses`, camera
frustums with their images, the proposed action path and the Locator's target with its rays.

Poses have two sources: the episode's `scene_poses` events (10 Hz, stored, what a replay shows)
and, live, the dashboard stream's poses (20 Hz, never stored; web/live.py). `sync` applies
whichever set is the newer in sim time, so the faster stream leads while it runs and the events
take over when it stops; a body whose pose did not change is not sent to viser again.

It draws into any viser `SceneApi` (the server's, or one client's), in metres (events are mm).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser
import viser.transforms as tf

from harness.events import BodyPose, SceneCamera, SceneDescriptionPayload, SceneGeom, TargetEstimatePayload
from web.live import LivePoses
from web.state import EpisodeState

ROOT = "/mm"
MM = 0.001
PATH_COLOUR = (255, 140, 0)
TARGET_COLOUR = (214, 51, 132)
RAY_COLOUR = (214, 51, 132)
FRUSTUM_COLOURS = {"fixed": (40, 40, 40), "wrist": (28, 126, 214)}
WRIST_BODY = "tcp"  # a wrist camera moves with the tool point


def _name(text: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in text) or "_"


def _rgb(rgba: tuple[float, ...]) -> tuple[int, int, int]:
    return (int(rgba[0] * 255), int(rgba[1] * 255), int(rgba[2] * 255))


def _se3(pos_mm: tuple[float, ...], wxyz: tuple[float, ...]) -> tf.SE3:
    return tf.SE3.from_rotation_and_translation(tf.SO3(np.asarray(wxyz, dtype=float)),
                                                np.asarray(pos_mm, dtype=float) * MM)


class SceneMirror:
    """Keeps one scene API in step with an `EpisodeState`; cheap to call `sync` often."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene
        self._key: tuple[str, int] | None = None
        self._frames: dict[str, Any] = {}
        self._cameras: dict[str, SceneCamera] = {}
        self._frustums: dict[str, Any] = {}
        self._wrist_pending: dict[str, dict[str, Any]] = {}
        self._poses_key: tuple[str, int] = ("", -1)
        self._applied: dict[str, BodyPose] = {}
        self.poses_applied = 0  # pose sets sent to viser (events and stream alike)
        self._path_key: tuple[str, int] = ("", -1)
        self._target_key: tuple[str, int] = ("", -1)
        self.built = False
        self._root: Any = None

    # ---- whole scene -------------------------------------------------------------------
    def clear(self) -> None:
        """Remove everything: the root node's removal cascades to every node below it."""
        if self._root is not None:
            self._root.remove()
        self._root = None
        self._h_path = self._h_path_end = self._h_target = self._h_rays = None
        self._frames.clear()
        self._frustums.clear()
        self._cameras.clear()
        self._wrist_pending.clear()
        self._applied.clear()
        self._key, self._poses_key, self.built = None, ("", -1), False
        self._path_key, self._target_key = ("", -1), ("", -1)

    def _remove(self, name: str) -> None:
        handle = getattr(self, f"_h_{name}", None)
        if handle is not None:
            handle.remove()
            setattr(self, f"_h_{name}", None)

    def sync(self, s: EpisodeState, live: LivePoses | None = None) -> bool:
        """Bring the scene up to `s` (and the stream's `live` poses, when newer); True when the
        stream's poses were the ones applied."""
        key = (s.episode_id, s.scene_seq)
        if s.scene is not None and key != self._key:
            self.clear()
            self._build(s.scene)
            self._key = key
        streamed = False
        if live is not None and live.t_sim >= s.poses_t_sim:
            if ("live", live.index) != self._poses_key and self.built:
                self._poses_key = ("live", live.index)
                self._apply_poses(live.bodies)
                streamed = True
        elif ("event", s.poses_seq) != self._poses_key and self.built:
            self._poses_key = ("event", s.poses_seq)
            self._apply_poses(s.poses)
        if (s.episode_id, s.path_seq) != self._path_key:
            self._path_key = (s.episode_id, s.path_seq)
            self._draw_path(s.path_mm)
        if (s.episode_id, s.target_seq) != self._target_key:
            self._target_key = (s.episode_id, s.target_seq)
            self._draw_target(s.target)
        return streamed

    def _ensure_root(self) -> None:
        if self._root is None:
            self._root = self.scene.add_frame(ROOT, show_axes=False)

    def _build(self, desc: SceneDescriptionPayload) -> None:
        self._ensure_root()
        for body in desc.bodies:
            frame = self._body_frame(body.name)
            base = f"{frame.name}/g"
            for i, geom in enumerate(body.geoms):
                self._add_geom(f"{base}{i}", geom)
        for cam in desc.cameras:
            self._add_camera(cam)
        self.built = True

    def _body_frame(self, name: str) -> Any:
        frame = self._frames.get(name)
        if frame is None:
            frame = self.scene.add_frame(f"{ROOT}/b/{_name(name)}", show_axes=False)
            self._frames[name] = frame
        return frame

    def _add_geom(self, path: str, g: SceneGeom) -> None:
        size = [v * MM for v in g.size_mm]
        colour, opacity = _rgb(g.rgba), (g.rgba[3] if g.rgba[3] < 1.0 else None)
        pose: dict[str, Any] = {"position": np.asarray(g.pos_mm, dtype=float) * MM,
                                "wxyz": np.asarray(g.quat_wxyz, dtype=float)}
        pose.update(cast_shadow=False, receive_shadow=False)
        kind = g.type
        if kind == "box":
            self.scene.add_box(path, colour, (2 * size[0], 2 * size[1], 2 * size[2]), opacity=opacity, **pose)
        elif kind == "sphere":
            self.scene.add_icosphere(path, size[0], colour, opacity=opacity, subdivisions=1, **pose)
        elif kind == "cylinder":
            self.scene.add_cylinder(path, size[0], 2 * size[1], colour, opacity=opacity, radial_segments=16, **pose)
        elif kind == "capsule":
            self.scene.add_frame(path, show_axes=False, position=pose["position"], wxyz=pose["wxyz"])
            self.scene.add_cylinder(f"{path}/c", size[0], 2 * size[1], colour, opacity=opacity, radial_segments=16,
                                    cast_shadow=False,
                                    receive_shadow=False)
            for end, z in (("a", size[1]), ("b", -size[1])):
                self.scene.add_icosphere(f"{path}/{end}", size[0], colour, opacity=opacity, subdivisions=1,
                                         position=(0.0, 0.0, z), cast_shadow=False, receive_shadow=False)
        elif kind == "plane":
            half_x, half_y = size[0] or 1.0, size[1] or 1.0
            self.scene.add_box(path, colour, (2 * half_x, 2 * half_y, 0.001), opacity=opacity,
                               position=pose["position"] - np.array([0.0, 0.0, 0.0005]), wxyz=pose["wxyz"],
                               cast_shadow=False, receive_shadow=False)

    def _add_camera(self, cam: SceneCamera) -> None:
        name, width, height, fy = cam.name, float(cam.width), float(cam.height), cam.fy
        self._cameras[name] = cam
        pose = np.asarray(cam.pose, dtype=float)
        pose[:3, 3] *= MM
        mounted = cam.mounted
        frustum_args: dict[str, Any] = {"fov": 2 * math.atan(height / 2 / fy), "aspect": width / height, "scale": 0.07,
                        "thickness": 0.002, "color": FRUSTUM_COLOURS.get(mounted, (40, 40, 40))}
        if mounted == "wrist":
            self._wrist_pending[name] = {"pose": tf.SE3.from_matrix(pose), "args": frustum_args, "body": WRIST_BODY}
            return
        se3 = tf.SE3.from_matrix(pose)
        self._frustums[name] = self.scene.add_camera_frustum(
            f"{ROOT}/cam/{_name(name)}", wxyz=se3.rotation().wxyz, position=se3.translation(), **frustum_args)

    def _apply_poses(self, poses: dict[str, BodyPose]) -> None:
        if not self.built:
            return
        self.poses_applied += 1
        for name, pose in poses.items():
            if self._applied.get(name) == pose:
                continue
            self._applied[name] = pose
            frame = self._body_frame(name)
            frame.position = np.asarray(pose.pos_mm, dtype=float) * MM
            frame.wxyz = np.asarray(pose.quat_wxyz, dtype=float)
        for name, pending in list(self._wrist_pending.items()):
            body = poses.get(pending["body"])
            if body is None:
                continue
            rel = _se3(body.pos_mm, body.quat_wxyz).inverse() @ pending["pose"]
            parent = self._body_frame(pending["body"]).name
            self._frustums[name] = self.scene.add_camera_frustum(
                f"{parent}/cam_{_name(name)}", wxyz=rel.rotation().wxyz, position=rel.translation(), **pending["args"])
            del self._wrist_pending[name]

    def pose_of(self, body: str) -> BodyPose | None:
        """The pose last sent to viser for `body` (None: none yet)."""
        return self._applied.get(body)

    def set_camera_image(self, camera: str, rgb: np.ndarray) -> None:
        frustum = self._frustums.get(camera)
        if frustum is not None:
            frustum.image = rgb

    # ---- the proposed path and the target ---------------------------------------------
    def _draw_path(self, path_mm: list[list[float]]) -> None:
        self._remove("path")
        self._remove("path_end")
        if len(path_mm) < 2:
            return
        self._ensure_root()
        pts = np.asarray(path_mm, dtype=float) * MM
        segments = np.stack([pts[:-1], pts[1:]], axis=1)
        self._h_path = self.scene.add_line_segments(f"{ROOT}/path", segments, PATH_COLOUR, thickness=0.004)
        self._h_path_end = self.scene.add_icosphere(f"{ROOT}/path_end", 0.008, PATH_COLOUR, position=pts[-1])

    def _draw_target(self, target: TargetEstimatePayload | None) -> None:
        self._remove("target")
        self._remove("rays")
        if target is None or not target.located or target.position_mm is None:
            return
        self._ensure_root()
        centre = np.asarray(target.position_mm, dtype=float)
        radius = max(target.uncertainty_mm or 0.0, 4.0) * MM
        self._h_target = self.scene.add_icosphere(f"{ROOT}/target", radius, TARGET_COLOUR, opacity=0.45,
                                                  position=centre * MM)
        segments = []
        for ray in target.rays:
            origin = np.asarray(ray.origin, dtype=float)
            direction = np.asarray(ray.direction, dtype=float)
            norm = float(np.linalg.norm(direction)) or 1.0
            length = float(np.linalg.norm(centre - origin)) * 1.1
            segments.append([origin * MM, (origin + direction / norm * length) * MM])
        if segments:
            self._h_rays = self.scene.add_line_segments(f"{ROOT}/rays", np.asarray(segments), RAY_COLOUR,
                                                        thickness=0.0015)

    _h_path: Any = None
    _h_path_end: Any = None
    _h_target: Any = None
    _h_rays: Any = None
