"""`calibrate()`: images + robot poses -> board poses -> every hand-eye method -> figures -> a result
that is accepted or refused against `Thresholds`."""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hardware.calibration.board import BoardSpec
from hardware.calibration.detect import BoardDetector, BoardView, board_pose, residuals_px, solve_intrinsics
from hardware.calibration.errors import CalibrationError
from hardware.calibration.handeye import METHODS, check_mode, partner_estimates, predicted_board, solve, solve_all
from hardware.calibration.quality import (
    Figures,
    Thresholds,
    check,
    method_spread,
    partner_scatter,
    rotation_diversity,
)
from hardware.calibration.result import CalibrationResult
from hardware.calibration.transforms import Mat, difference, mean_transform
from hardware.cameras.frame import Intrinsics


@dataclass(frozen=True)
class ViewReport:
    image: str
    corners: int
    rms_px: float | None  # None: the board was not found (the pose is skipped)


@dataclass(frozen=True)
class CalibrationReport:
    """The result (accepted or not), why it was refused, per-image detection, and per-method figures."""

    result: CalibrationResult
    failures: list[str]
    views: list[ViewReport]
    per_method: dict[str, dict[str, float]] = field(default_factory=dict)
    intrinsics_rms_px: float | None = None

    @property
    def accepted(self) -> bool:
        return not self.failures


def _chain_rms(x: Mat, fixed: Mat, robot: Sequence[Mat], views: Sequence[BoardView], mode: str,
               intr: Intrinsics) -> float:
    res = np.concatenate([residuals_px(v, predicted_board(x, fixed, r, mode), intr)
                          for r, v in zip(robot, views, strict=True)])
    return float(np.sqrt(np.mean(res**2)))


def _leave_one_out(robot: Sequence[Mat], board: Sequence[Mat], mode: str, method: str, full: Mat) -> tuple[float, float]:
    worst = (0.0, 0.0)
    for i in range(len(robot)):
        x = solve([r for j, r in enumerate(robot) if j != i], [b for j, b in enumerate(board) if j != i], mode, method)
        d = difference(x, full)
        worst = (max(worst[0], d[0]), max(worst[1], d[1]))
    return worst


def calibrate(images: Sequence[tuple[str, NDArray[np.uint8]]], robot_poses: Sequence[Mat], spec: BoardSpec, mode: str,
              intrinsics: Intrinsics | None = None, *, thresholds: Thresholds | None = None, camera: str = "camera",
              serial: str = "", method: str | None = None) -> CalibrationReport:
    """Solve a hand-eye calibration. `images[i]` was taken at `robot_poses[i]` (base <- flange, mm).
    `intrinsics` None: solved from the same images first. `method` None: the method with the lowest
    chain reprojection RMS. Never raises for bad figures: the report's `failures` says why it is refused."""
    check_mode(mode)
    th = thresholds or Thresholds()
    if len(images) != len(robot_poses):
        raise CalibrationError(f"{len(images)} images but {len(robot_poses)} robot poses")
    if method is not None and method not in METHODS:
        raise CalibrationError(f"unknown hand-eye method {method!r}; available: {', '.join(METHODS)}")
    detector = BoardDetector(spec)
    found: list[tuple[BoardView, Mat]] = []
    for (name, img), pose in zip(images, robot_poses, strict=True):
        view = detector.detect(img, name)
        if view is not None:
            found.append((view, pose))
    if len(found) < 3:
        raise CalibrationError(f"the board ({spec}) was found in {len(found)} of {len(images)} images; need at least 3. "
                               "Check the board spec (squares, dictionary, legacy) against the printed board")
    intr_rms = None
    if intrinsics is None:
        h, w = images[0][1].shape[:2]
        intrinsics, intr_rms = solve_intrinsics([v for v, _ in found], (w, h))
    views, robot = [v for v, _ in found], [p for _, p in found]
    poses = [board_pose(v, intrinsics) for v in views]
    board = [p for p, _ in poses]
    rms_by_name = {v.image: r for v, (_, r) in zip(views, poses, strict=True)}
    all_res = np.concatenate([residuals_px(v, b, intrinsics) for v, b in zip(views, board, strict=True)])
    solutions = solve_all(robot, board, mode)
    per_method: dict[str, dict[str, float]] = {}
    partners: dict[str, Mat] = {}
    for m, x in solutions.items():
        est = partner_estimates(x, robot, board, mode)
        partners[m] = mean_transform(est)
        per_method[m] = {"chain_rms_px": _chain_rms(x, partners[m], robot, views, mode, intrinsics)}
    chosen = method or min(per_method, key=lambda m: per_method[m]["chain_rms_px"])
    x, fixed = solutions[chosen], partners[chosen]
    spread = method_spread(solutions)
    loo = _leave_one_out(robot, board, mode, chosen, x)
    rot, axes = rotation_diversity(robot, th.min_rotation_deg)
    scatter = partner_scatter(partner_estimates(x, robot, board, mode), fixed)
    figures = Figures(len(views), float(np.sqrt(np.mean(all_res**2))), per_method[chosen]["chain_rms_px"],
                      spread[0], spread[1], loo[0], loo[1], rot, axes, scatter[0], scatter[1])
    failures = check(figures, th)
    result = CalibrationResult(camera, serial, mode, chosen, x, fixed, intrinsics, figures.to_dict(), th.to_dict(),
                               solutions, str(spec), dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
                               not failures, tuple(v.image for v in views))
    view_reports = [ViewReport(name, 0, None) if name not in rms_by_name else
                    ViewReport(name, len(next(v for v in views if v.image == name)), rms_by_name[name])
                    for name, _ in images]
    return CalibrationReport(result, failures, view_reports, per_method, intr_rms)
