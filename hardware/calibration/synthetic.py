"""Synthetic hand-eye data sets with known answers: the board rendered into a virtual pinhole camera
at known poses (a homography from the pose, supersampled, blurred and noised), with the robot poses
that the known hand-eye transform implies. `motormind calibrate --synthetic` and the tests use it."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from hardware.calibration.board import DEFAULT_BOARD, BoardSpec
from hardware.calibration.dataset import write_poses
from hardware.calibration.handeye import PARTNER, SOLVED, check_mode
from hardware.calibration.transforms import Mat, invert, make_transform
from hardware.cameras.frame import Intrinsics
from hardware.cameras.recording import CameraInfo, write_camera_info, write_color
from harness.geometry import axis_angle_matrix, rpy_to_matrix

BOARD_PX_PER_MM, BOARD_MARGIN_MM = 4.0, 10.0


@dataclass(frozen=True)
class SyntheticSet:
    """Images of the board, the robot poses (base <- tool) they were taken at, and the truth."""

    mode: str
    spec: BoardSpec
    intrinsics: Intrinsics
    images: list[tuple[str, NDArray[np.uint8]]]
    robot: list[Mat]
    truth: Mat
    truth_partner: Mat


def look_at(eye: tuple[float, float, float], target: tuple[float, float, float]) -> Mat:
    """base <- camera (OpenCV axes: x right, y down, z forward) for a camera at `eye` looking at `target`."""
    z = np.subtract(target, eye).astype(np.float64)
    z /= np.linalg.norm(z)
    x = np.cross(z, (0.0, 0.0, 1.0))
    x /= np.linalg.norm(x)
    return make_transform(np.column_stack([x, np.cross(z, x), z]), eye)


def board_views(spec: BoardSpec, n: int, rng: np.random.Generator) -> list[Mat]:
    """camera <- board poses 380-520 mm away, tilted 15-35 degrees about axes that vary pose to pose."""
    w, h = spec.size_mm
    center = np.array([w / 2, h / 2, 0.0])
    views = []
    for i in range(n):
        heading = np.radians(i * 360.0 / n + rng.uniform(-10, 10))
        tilt_axis = (np.cos(heading), np.sin(heading), 0.0)
        rot = axis_angle_matrix(tilt_axis, rng.uniform(15.0, 35.0)) @ axis_angle_matrix((0, 0, 1), rng.uniform(-40, 40))
        at = np.array([rng.uniform(-40, 40), rng.uniform(-30, 30), rng.uniform(380, 520)])
        views.append(make_transform(rot, at - rot @ center))
    return views


def render(spec: BoardSpec, cam_from_board: Mat, intr: Intrinsics, rng: np.random.Generator,
           noise: float = 2.0, supersample: int = 2) -> NDArray[np.uint8]:
    """The board as the camera sees it (RGB): homography K [r1 r2 t] from board mm, drawn at
    `supersample` x resolution and area-averaged down, then blurred and noised."""
    f = supersample
    up = np.array([[f, 0.0, (f - 1) / 2], [0.0, f, (f - 1) / 2], [0.0, 0.0, 1.0]])
    plane = cam_from_board[:3, [0, 1, 3]]
    homography = up @ intr.matrix() @ plane @ np.linalg.inv(spec.image_to_board(BOARD_PX_PER_MM, BOARD_MARGIN_MM))
    board = spec.image(BOARD_PX_PER_MM, BOARD_MARGIN_MM)
    big = cv2.warpPerspective(board, homography, (intr.width * f, intr.height * f), flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=(90,))
    small = cv2.resize(big, (intr.width, intr.height), interpolation=cv2.INTER_AREA).astype(np.float64)
    noisy = cv2.GaussianBlur(small, (0, 0), 0.6) + rng.normal(0.0, noise, small.shape)
    gray = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(np.repeat(gray[:, :, None], 3, axis=2))


def make_synthetic(mode: str, *, spec: BoardSpec | None = None, n_poses: int = 14, seed: int = 0,
                   size: tuple[int, int] = (640, 480), noise: float = 2.0) -> SyntheticSet:
    """A data set for `mode`: eye-to-hand (fixed camera, board on the gripper at an offset the solver
    does not know) or eye-in-hand (camera on the gripper, board fixed on the table)."""
    check_mode(mode)
    spec = spec or BoardSpec.parse(DEFAULT_BOARD)
    rng = np.random.default_rng(seed)
    w, h = size
    intr = Intrinsics(w, h, 0.95 * w, 0.95 * w, w / 2 - 3.5, h / 2 + 2.5)
    if mode == "eye-to-hand":
        truth = look_at((950.0, 350.0, 650.0), (420.0, 0.0, 200.0))  # base <- camera
        fixed = make_transform(rpy_to_matrix((180.0, 0.0, 90.0)), (-90.0, 120.0, 35.0))  # tool <- board
    else:
        truth = make_transform(rpy_to_matrix((3.0, -2.0, -90.0)), (65.0, -5.0, 40.0))  # tool <- camera
        fixed = make_transform(rpy_to_matrix((180.0, 0.0, 30.0)), (380.0, -120.0, 2.0))  # base <- board
    views = board_views(spec, n_poses, rng)
    if mode == "eye-to-hand":
        robot = [truth @ v @ invert(fixed) for v in views]
    else:
        robot = [fixed @ invert(v) @ invert(truth) for v in views]
    images = [(f"pose_{i:03d}.png", render(spec, v, intr, rng, noise)) for i, v in enumerate(views)]
    return SyntheticSet(mode, spec, intr, images, robot, truth, fixed)


def write_synthetic(data: SyntheticSet, folder: Path, camera: str = "synthetic") -> tuple[Path, Path]:
    """Write images + intrinsics.json into `folder/images`, the robot poses into `folder/poses.json`
    and the truth into `folder/truth.json`; returns (poses file, images folder)."""
    images = folder / "images"
    images.mkdir(parents=True, exist_ok=True)
    write_camera_info(images, CameraInfo(camera, f"synthetic-{data.mode}", data.intrinsics))
    for name, img in data.images:
        write_color(images / name, img)
    poses = write_poses(folder / "poses.json", [name for name, _ in data.images], data.robot)
    (folder / "truth.json").write_text(json.dumps({
        "mode": data.mode, "board": str(data.spec), SOLVED[data.mode]: data.truth.tolist(),
        PARTNER[data.mode]: data.truth_partner.tolist()}, indent=2) + "\n")
    return poses, images
