"""From a calibration file and intrinsics to the harness's `CameraModel` (what the Locator triangulates with).

The harness's camera model is `harness.state.CameraModel`: pinhole intrinsics in pixels and `pose`,
base <- camera in mm with OpenCV camera axes, `mounted` "fixed" or "wrist"
(`harness.grounding.projection_matrix` / `pixel_ray` / `triangulate_pair` use exactly that). A
fixed camera's pose is its eye-to-hand transform; a wrist camera's pose is the current tool pose
times its eye-in-hand transform, so it must be rebuilt from each observation's `RobotState`.
`calibrated_source` wraps a frame source and a calibration file into a `CameraSource`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hardware.calibration.errors import CalibrationError
from hardware.calibration.result import CalibrationResult
from hardware.calibration.transforms import Mat, is_rigid, pose_matrix
from hardware.cameras.calibrated import CalibratedCamera, FrameSource
from hardware.cameras.frame import Intrinsics
from harness.state import CameraModel, RobotState


def tool_matrix(state: RobotState) -> Mat:
    """base <- tool (mm) from a measured `RobotState` (fixed-axis X-Y-Z roll/pitch/yaw)."""
    return pose_matrix(state.tool_pos_mm, state.tool_rpy_deg)


def camera_model(result: CalibrationResult, intrinsics: Intrinsics | None = None, *,
                 tool_pose: Mat | RobotState | None = None, name: str | None = None) -> CameraModel:
    """The harness `CameraModel` of a calibrated camera.

    `intrinsics`: the camera's own (e.g. `RealSenseCamera.intrinsics`); None uses the ones the
    calibration was solved with; a size that differs from the calibration's is refused. The
    harness model is pinhole only: images of a camera with significant distortion must be undistorted
    before the Locator sees them. `tool_pose` (a 4x4 base <- tool or a `RobotState`) is required for
    an eye-in-hand (wrist) calibration: given, `pose` is base <- camera at that instant (what
    `harness.grounding` triangulates with); None, `pose` is the hand-eye transform tool <- camera,
    which is what `hardware.camera_source.CameraSource.model()` promises for `mounted == "wrist"`
    (the adapter composes it with the measured pose). Ignored for eye-to-hand.
    """
    intr = intrinsics or result.intrinsics
    if (intr.width, intr.height) != (result.intrinsics.width, result.intrinsics.height):
        raise CalibrationError(f"camera {result.camera!r}: intrinsics for {intr.width}x{intr.height} but calibrated at "
                               f"{result.intrinsics.width}x{result.intrinsics.height}; stream at the calibrated size")
    if result.mode == "eye-to-hand":
        pose, mounted = np.array(result.transform, dtype=np.float64), "fixed"
    elif tool_pose is None:  # the CameraSource contract: a wrist model's pose is tool <- camera
        pose, mounted = np.array(result.transform, dtype=np.float64), "wrist"
    else:
        tool = tool_matrix(tool_pose) if isinstance(tool_pose, RobotState) else np.asarray(tool_pose, dtype=np.float64)
        if not is_rigid(tool):
            raise CalibrationError("tool_pose is not a 4x4 rigid transform")
        pose, mounted = tool @ result.transform, "wrist"
    return CameraModel(name=name or result.camera, width=intr.width, height=intr.height, fx=intr.fx, fy=intr.fy,
                       cx=intr.cx, cy=intr.cy, pose=pose, mounted=mounted)


def load_camera_model(path: str | Path, intrinsics: Intrinsics | None = None, *,
                      tool_pose: Mat | RobotState | None = None, name: str | None = None) -> CameraModel:
    """`camera_model` of the calibration file at `path`."""
    return camera_model(CalibrationResult.load(path), intrinsics, tool_pose=tool_pose, name=name)


def calibrated_source(source: FrameSource, path: str | Path, *, use_calibration_intrinsics: bool = False) -> CalibratedCamera:
    """`source` as a `hardware.camera_source.CameraSource` whose model comes from the calibration file
    at `path` (the source's own intrinsics unless `use_calibration_intrinsics`). A calibration whose
    serial differs from the source's is refused: it belongs to another camera."""
    result = CalibrationResult.load(path)
    serial = str(getattr(source, "serial", "") or "")
    if result.serial and serial and result.serial != serial:
        raise CalibrationError(f"calibration {path} is for serial {result.serial}, camera {source.name!r} is {serial}")
    intr = None if use_calibration_intrinsics else source.intrinsics
    return CalibratedCamera(source, camera_model(result, intr, name=source.name))
