"""Hand-eye solves with `cv2.calibrateHandEye`, every method, for both set-ups.

- eye-in-hand (a wrist camera, board fixed in the world): solves flange <- camera; the fixed partner
  is base <- board.
- eye-to-hand (a fixed camera, board held by the gripper): solves base <- camera by giving OpenCV
  the inverted robot poses (flange <- base); the fixed partner is flange <- board.
Robot poses are base <- flange (docs/calibration.md: the flange, never the TCP), board poses camera <- board, all in millimetres.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from hardware.calibration.errors import CalibrationError
from hardware.calibration.transforms import Mat, invert, make_transform, mean_transform, orthonormalize

METHODS: dict[str, int] = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}
MODES = ("eye-to-hand", "eye-in-hand")
SOLVED = {"eye-to-hand": "base<-camera", "eye-in-hand": "flange<-camera"}
PARTNER = {"eye-to-hand": "flange<-board", "eye-in-hand": "base<-board"}


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise CalibrationError(f"unknown hand-eye mode {mode!r}; available: {', '.join(MODES)}")
    return mode


def solve(robot: Sequence[Mat], board: Sequence[Mat], mode: str, method: str) -> Mat:
    """The camera's transform (`SOLVED[mode]`) by one method."""
    check_mode(mode)
    if method not in METHODS:
        raise CalibrationError(f"unknown hand-eye method {method!r}; available: {', '.join(METHODS)}")
    if len(robot) != len(board) or len(robot) < 3:
        raise CalibrationError(f"hand-eye needs at least 3 robot/board pose pairs, got {len(robot)}/{len(board)}")
    hand = [invert(t) for t in robot] if mode == "eye-to-hand" else list(robot)
    rot, trans = cv2.calibrateHandEye([t[:3, :3] for t in hand], [t[:3, 3].reshape(3, 1) for t in hand],
                                      [t[:3, :3] for t in board], [t[:3, 3].reshape(3, 1) for t in board],
                                      method=METHODS[method])
    out = make_transform(orthonormalize(np.asarray(rot, dtype=np.float64)), np.asarray(trans, dtype=np.float64))
    if not np.all(np.isfinite(out)):
        raise CalibrationError(f"hand-eye method {method} returned no finite solution (degenerate poses?)")
    return out


def solve_all(robot: Sequence[Mat], board: Sequence[Mat], mode: str,
              methods: Sequence[str] = tuple(METHODS)) -> dict[str, Mat]:
    return {m: solve(robot, board, mode, m) for m in methods}


def partner_estimates(x: Mat, robot: Sequence[Mat], board: Sequence[Mat], mode: str) -> list[Mat]:
    """The fixed partner (`PARTNER[mode]`) as each pose pair implies it, given the solved `x`."""
    if mode == "eye-in-hand":
        return [r @ x @ b for r, b in zip(robot, board, strict=True)]
    return [invert(r) @ x @ b for r, b in zip(robot, board, strict=True)]


def partner(x: Mat, robot: Sequence[Mat], board: Sequence[Mat], mode: str) -> Mat:
    return mean_transform(partner_estimates(x, robot, board, mode))


def predicted_board(x: Mat, fixed: Mat, robot_pose: Mat, mode: str) -> Mat:
    """camera <- board predicted by the calibrated chain at one robot pose."""
    if mode == "eye-in-hand":
        return invert(robot_pose @ x) @ fixed
    return invert(x) @ robot_pose @ fixed
