"""Target grounding: triangulate labelled boxes from calibrated cameras into a base-frame target.

Fixed cameras with known intrinsics and extrinsics give rays through each box centre; pairs of
views are triangulated with OpenCV and combined. A wrist view that sees the target refines the
estimate (the point nearest all the views' rays); depth, where
a view has it, is a consistency check (or the estimate itself when fewer than two fixed views
saw the target). The result carries its uncertainty, the disagreement between views (the
reprojection error turned into millimetres at the target's range, and the spread of the pair
estimates) and the tool offset in the action vocabulary.

Only boxes whose label names the requested target are used (`label_matches`); the Locator's
other boxes are context, never triangulated as the target.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from harness.geometry import offset_in_words
from harness.state import CameraFrame, CameraModel, Vec3

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels


@dataclass(frozen=True)
class TargetEstimate:
    """A located target in the base frame (mm)."""

    label: str
    position_mm: Vec3
    uncertainty_mm: float
    disagreement_mm: float
    views: tuple[str, ...]
    method: str  # "triangulated", "triangulated+depth", "depth", each "+wrist" when a wrist view refined it
    rays: tuple[tuple[str, Vec3, Vec3], ...] = ()  # (camera, origin, direction) for drawing

    def offset_from(self, tool_mm: Vec3) -> Vec3:
        return (self.position_mm[0] - tool_mm[0], self.position_mm[1] - tool_mm[1], self.position_mm[2] - tool_mm[2])

    def describe(self, tool_mm: Vec3) -> str:
        x, y, z = self.position_mm
        return (f"{self.label} at x={x:.0f} y={y:.0f} z={z:.0f} mm (+/- {self.uncertainty_mm:.0f} mm, views disagree by "
                f"{self.disagreement_mm:.0f} mm, from {', '.join(self.views)}); from the tool: "
                f"{offset_in_words(self.offset_from(tool_mm))}")


_ARTICLES = {"the", "a", "an"}


def _words(label: str) -> list[str]:
    text = label.lower().replace("_", " ").replace("-", " ")
    return [w for w in "".join(c if c.isalnum() or c == " " else " " for c in text).split() if w not in _ARTICLES]


def label_matches(requested: str, label: str) -> bool:
    """Whether a Locator box labelled `label` is the requested target: the same words, or one's
    words all contained in the other's ("ketchup" ~ "the ketchup bottle", never "mug" ~ "plate")."""
    want, got = _words(requested), _words(label)
    if not want or not got:
        return False
    return set(want) <= set(got) or set(got) <= set(want)


def same_words(requested: str, label: str) -> bool:
    """Whether a label names the requested target with exactly its words (articles, case,
    underscores and word order aside)."""
    want = _words(requested)
    return bool(want) and set(want) == set(_words(label))


def projection_matrix(cam: CameraModel) -> NDArray[np.float64]:
    """3x4 P = K [R | t] mapping base-frame millimetres to pixels (pose is base <- camera)."""
    world_to_cam = np.linalg.inv(cam.pose)
    return cam.intrinsic_matrix() @ world_to_cam[:3, :]


def pixel_ray(cam: CameraModel, u: float, v: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Origin and unit direction (base frame) of the ray through pixel (u, v)."""
    d_cam = np.array([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0])
    rot, origin = cam.pose[:3, :3], cam.pose[:3, 3]
    d = rot @ d_cam
    return origin.copy(), d / np.linalg.norm(d)


def box_center(box: Box) -> tuple[float, float]:
    return ((box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0)


def triangulate_pair(a: CameraModel, box_a: Box, b: CameraModel, box_b: Box) -> NDArray[np.float64]:
    ua = np.array(box_center(box_a), dtype=float).reshape(2, 1)
    ub = np.array(box_center(box_b), dtype=float).reshape(2, 1)
    h = cv2.triangulatePoints(projection_matrix(a), projection_matrix(b), ua, ub)
    return (h[:3] / h[3]).reshape(3)


def reprojection_error_px(cam: CameraModel, point: NDArray[np.float64], box: Box) -> float:
    p = projection_matrix(cam) @ np.append(point, 1.0)
    u, v = p[0] / p[2], p[1] / p[2]
    cu, cv_ = box_center(box)
    return math.hypot(u - cu, v - cv_)


def depth_point(frame: CameraFrame, box: Box) -> NDArray[np.float64] | None:
    """Back-project the median depth inside the box's central region (depth in metres)."""
    if frame.depth is None:
        return None
    cam = frame.camera
    x0, y0, x1, y1 = box
    cx, cy = box_center(box)
    w, h = max(2.0, (x1 - x0) / 4), max(2.0, (y1 - y0) / 4)
    ys = slice(max(0, int(cy - h)), min(cam.height, int(cy + h) + 1))
    xs = slice(max(0, int(cx - w)), min(cam.width, int(cx + w) + 1))
    patch = frame.depth[ys, xs]
    patch = patch[np.isfinite(patch) & (patch > 0)]
    if patch.size == 0:
        return None
    z_mm = float(np.median(patch)) * 1000.0
    origin, d = pixel_ray(cam, cx, cy)
    d_cam = np.linalg.inv(cam.pose[:3, :3]) @ d
    return origin + d * (z_mm / d_cam[2])


def closest_point(rays: list[tuple[NDArray[np.float64], NDArray[np.float64]]]) -> NDArray[np.float64]:
    """The point nearest (least squares) to every ray (origin, unit direction)."""
    a, b = np.zeros((3, 3)), np.zeros(3)
    for origin, d in rays:
        proj = np.eye(3) - np.outer(d, d)
        a += proj
        b += proj @ origin
    return np.asarray(np.linalg.solve(a, b), dtype=float)


def _pair_points(fixed: list[str], boxes: dict[str, Box], cameras: dict[str, CameraModel]) -> list[NDArray[np.float64]]:
    points = []
    for a, b in itertools.combinations(sorted(fixed), 2):
        p = triangulate_pair(cameras[a], boxes[a], cameras[b], boxes[b])
        if np.all(np.isfinite(p)):
            points.append(p)
    return points


def _off_mm(cam: CameraModel, point: NDArray[np.float64], box: Box) -> float:
    """How far (mm, at the point's range) the box centre's ray passes from `point`."""
    return reprojection_error_px(cam, point, box) * float(np.linalg.norm(cam.pose[:3, 3] - point)) / cam.fx


OCCLUSION_OFF_MM = 15.0
"""A fixed view whose box centre misses the others' point by more than this (mm) is set aside."""
AGREE_MM = 6.0
"""...provided the other views agree with each other within this..."""
CUT_FRACTION = 0.6
"""...and its box looks cut: its longer side, in mm at the point's range, under this fraction of
the smallest such extent among the others. Two views of a large flat thing (a plate seen from
the front and from above) can agree with each other on a point 50 mm above it while the third,
whole view is right; only a box an occluder has cut to a sliver is set aside."""


def _extent_mm(cam: CameraModel, point: NDArray[np.float64], box: Box) -> float:
    """A box's longer side in millimetres at the point's range."""
    px = max(box[2] - box[0], box[3] - box[1])
    return float(px) * float(np.linalg.norm(cam.pose[:3, 3] - point)) / cam.fx


def _occluded_view(fixed: list[str], boxes: dict[str, Box], cameras: dict[str, CameraModel]) -> str | None:
    """With three or more fixed views: the one view whose box centre misses the point the others
    triangulate by more than `OCCLUSION_OFF_MM` while those others agree within `AGREE_MM`
    and whose box looks cut (`CUT_FRACTION`; the worst such view). A box cut by an occluder
    (the bowl behind a bottle, seen as a 13 x 5 px sliver from the side: 38 mm against the
    others' 108) has its centre off the object's middle; averaged in, it pulled the estimate
    17 mm sideways and 33 mm up, more than a rim grasp tolerates. A whole view is never set
    aside (a plate seen whole from the side, 121 mm against the others' 83 and 148: dropping
    it put the plate 50 mm off and 49 mm up). None when no single view stands out."""
    if len(fixed) < 3:
        return None
    best: tuple[float, str] | None = None
    for n in fixed:
        rest = [m for m in fixed if m != n]
        points = _pair_points(rest, boxes, cameras)
        if not points:
            continue
        tri = np.mean(points, axis=0)
        agree = max(_off_mm(cameras[m], tri, boxes[m]) for m in rest)
        off = _off_mm(cameras[n], tri, boxes[n])
        cut = _extent_mm(cameras[n], tri, boxes[n]) < CUT_FRACTION * min(_extent_mm(cameras[m], tri, boxes[m])
                                                                          for m in rest)
        if agree <= AGREE_MM and off > OCCLUSION_OFF_MM and cut and (best is None or off > best[0]):
            best = (off, n)
    return None if best is None else best[1]


def locate(label: str, boxes: dict[str, Box], cameras: dict[str, CameraModel],
           frames: dict[str, CameraFrame] | None = None, pixel_sigma: float = 2.0) -> TargetEstimate | None:
    """Combine every fixed-camera pair that saw `label`; refine with a wrist view and check
    against depth where available. `boxes` are the target's boxes only (see `label_matches`).

    Returns None when fewer than two fixed views saw the target and no depth is available.
    """
    fixed = [n for n in boxes if n in cameras and cameras[n].mounted == "fixed"]
    dropped = _occluded_view(fixed, boxes, cameras)
    if dropped is not None:
        fixed = [n for n in fixed if n != dropped]
    points = _pair_points(fixed, boxes, cameras)
    depth_points = []
    for name, box in boxes.items():
        frame = (frames or {}).get(name)
        if frame is not None:
            dp = depth_point(frame, box)
            if dp is not None:
                depth_points.append(dp)
    if not points and not depth_points:
        return None
    views = tuple(sorted(n for n in boxes if n != dropped))
    if points:
        tri = np.mean(points, axis=0)
        # Two rays that do not meet: the point between them reprojects off each box centre.
        # In millimetres at each camera's range, that is how far apart the views are.
        reproj_mm = [_off_mm(cameras[n], tri, boxes[n]) for n in fixed]
        spread = float(max(np.linalg.norm(p - tri) for p in points)) if len(points) > 1 else 0.0
        disagreement = max(spread, 2.0 * max(reproj_mm))
        rng = float(np.mean([np.linalg.norm(cameras[n].pose[:3, 3] - tri) for n in fixed]))
        focal = float(np.mean([cameras[n].fx for n in fixed]))
        uncertainty = rng * pixel_sigma / focal + disagreement
        method = "triangulated" if dropped is None else f"triangulated-{dropped}"
        position = tri
        if depth_points:
            # The box centre sits on the visible surface for depth; pull the estimate only
            # where the views disagree with it by more than the triangulation's own spread.
            depth_mean = np.mean(depth_points, axis=0)
            disagreement = max(disagreement, float(np.linalg.norm(depth_mean - tri)))
            method = "triangulated+depth"
    else:
        position = np.mean(depth_points, axis=0)
        disagreement = float(max(np.linalg.norm(p - position) for p in depth_points))
        uncertainty = 10.0 + disagreement
        method = "depth"
    wrist = [n for n in boxes if n in cameras and cameras[n].mounted != "fixed"]
    if points and wrist:
        # A wrist view that sees the target joins the fixed views: the point nearest every ray.
        # Measured on sim renders (tests/harness/test_grounding.py): median error 4.2 -> 3.4 mm,
        # worst 19.8 -> 11 mm, where cutting the wrist ray at the triangulated height was worse.
        refined = closest_point([pixel_ray(cameras[n], *box_center(boxes[n])) for n in [*fixed, *wrist]])
        if np.all(np.isfinite(refined)) and float(np.linalg.norm(refined - position)) < max(30.0, 3.0 * uncertainty):
            position = refined
            method += "+wrist"
    rays = []
    for n in [*fixed, *wrist]:
        origin, d = pixel_ray(cameras[n], *box_center(boxes[n]))
        rays.append((n, _vec(origin), _vec(d)))
    return TargetEstimate(label, _vec(position), round(uncertainty, 1), round(disagreement, 1), views, method, tuple(rays))


def _vec(a: NDArray[np.float64]) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))
