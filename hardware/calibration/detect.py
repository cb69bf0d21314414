"""Finding a ChArUco board in an image, its pose in the camera, and intrinsics from many views."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from hardware.calibration.board import BoardSpec
from hardware.calibration.errors import CalibrationError
from hardware.calibration.transforms import Mat, make_transform
from hardware.cameras.frame import Intrinsics

MIN_CORNERS = 6


@dataclass(frozen=True)
class BoardView:
    """The board corners found in one image: ids, pixel positions, board-frame positions (mm)."""

    image: str
    ids: NDArray[np.int32]
    image_points: NDArray[np.float64]
    object_points: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.ids.size)


class BoardDetector:
    """ChArUco detection with OpenCV's `CharucoDetector` (the current aruco API)."""

    def __init__(self, spec: BoardSpec) -> None:
        self.spec = spec
        self.board = spec.board()
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.CharucoDetector(self.board, cv2.aruco.CharucoParameters(), params)

    def detect(self, image: NDArray[np.uint8], name: str = "") -> BoardView | None:
        """The board's corners, or None when fewer than `MIN_CORNERS` (or only collinear ones) were found."""
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _, _ = self._detector.detectBoard(gray)
        if ids is None or corners is None or len(ids) < MIN_CORNERS:
            return None
        if self.board.checkCharucoCornersCollinear(ids):
            return None
        obj, img = self.board.matchImagePoints(corners, ids)  # type: ignore[call-overload]  # ChArUco: one Mat
        return BoardView(name, ids.reshape(-1).astype(np.int32), img.reshape(-1, 2).astype(np.float64),
                         obj.reshape(-1, 3).astype(np.float64))


def project(points: NDArray[np.float64], cam_from_target: Mat, intrinsics: Intrinsics) -> NDArray[np.float64]:
    """Pixel positions of board-frame points seen through `cam_from_target` (camera <- target, mm)."""
    rvec, _ = cv2.Rodrigues(cam_from_target[:3, :3])
    px, _ = cv2.projectPoints(points.reshape(-1, 1, 3), rvec, cam_from_target[:3, 3].reshape(3, 1),
                              intrinsics.matrix(), intrinsics.dist_coeffs())
    return np.asarray(px, dtype=np.float64).reshape(-1, 2)


def residuals_px(view: BoardView, cam_from_target: Mat, intrinsics: Intrinsics) -> NDArray[np.float64]:
    """Per-corner reprojection distance in pixels."""
    return np.linalg.norm(project(view.object_points, cam_from_target, intrinsics) - view.image_points, axis=1)


def board_pose(view: BoardView, intrinsics: Intrinsics) -> tuple[Mat, float]:
    """camera <- target (mm) by PnP (IPPE for the plane, refined by Levenberg-Marquardt), and its RMS (px)."""
    k, dist = intrinsics.matrix(), intrinsics.dist_coeffs()
    obj, img = view.object_points.reshape(-1, 1, 3), view.image_points.reshape(-1, 1, 2)
    ok, rvec, tvec = cv2.solvePnP(obj, img, k, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise CalibrationError(f"{view.image}: PnP failed on {len(view)} corners")
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, k, dist, rvec, tvec)
    t = make_transform(np.asarray(cv2.Rodrigues(rvec)[0], dtype=np.float64), np.asarray(tvec, dtype=np.float64).reshape(3))
    if t[2, 3] <= 0:
        raise CalibrationError(f"{view.image}: the board's pose puts it behind the camera")
    r = residuals_px(view, t, intrinsics)
    return t, float(np.sqrt(np.mean(r**2)))


def solve_intrinsics(views: Sequence[BoardView], size: tuple[int, int]) -> tuple[Intrinsics, float]:
    """Intrinsics (k1, k2, p1, p2, k3) from board views with `cv2.calibrateCamera`, and the RMS (px);
    for a camera that reports none (an OpenCV webcam). Needs views at several tilts."""
    if len(views) < 5:
        raise CalibrationError(f"solving intrinsics needs at least 5 board views, got {len(views)}")
    obj = [v.object_points.reshape(-1, 1, 3).astype(np.float32) for v in views]
    img = [v.image_points.reshape(-1, 1, 2).astype(np.float32) for v in views]
    rms, k, dist, _, _ = cv2.calibrateCamera(obj, img, size, None, None)
    return Intrinsics.from_matrix(np.asarray(k, dtype=np.float64), size, tuple(float(d) for d in np.asarray(dist).reshape(-1)), "opencv"), float(rms)
