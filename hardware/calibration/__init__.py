"""Camera calibration for the real arm: ChArUco boards, hand-eye solves (eye-to-hand for fixed
cameras, eye-in-hand for the wrist camera) cross-checked over all of OpenCV's methods, the figures a
calibration is accepted or refused by, the result file, and its conversion into the harness's
`CameraModel`. `docs/calibration.md` is the procedure."""

from hardware.calibration.board import DEFAULT_BOARD, BoardSpec
from hardware.calibration.camera_model import calibrated_source, camera_model, flange_of, load_camera_model
from hardware.calibration.dataset import read_images, read_poses, write_poses
from hardware.calibration.detect import BoardDetector, BoardView, board_pose, solve_intrinsics
from hardware.calibration.errors import CalibrationError, CalibrationRejected
from hardware.calibration.handeye import METHODS, MODES, solve, solve_all
from hardware.calibration.quality import Figures, Thresholds
from hardware.calibration.result import CalibrationResult
from hardware.calibration.solve import CalibrationReport, calibrate
from hardware.calibration.synthetic import SyntheticSet, make_synthetic, write_synthetic

__all__ = [
    "DEFAULT_BOARD", "METHODS", "MODES", "BoardDetector", "BoardSpec", "BoardView", "CalibrationError",
    "CalibrationRejected", "CalibrationReport", "CalibrationResult", "Figures", "SyntheticSet", "Thresholds",
    "board_pose", "calibrate", "calibrated_source", "camera_model", "load_camera_model", "make_synthetic", "read_images", "read_poses",
    "solve", "solve_all", "solve_intrinsics", "flange_of", "write_poses", "write_synthetic",
]
