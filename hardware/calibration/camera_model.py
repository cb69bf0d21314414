"""From a calibration file and intrinsics to the harness's `CameraModel` (what the Locator triangulates with).

The harness's camera model is `harness.state.CameraModel`: pinhole intrinsics in pixels and `pose`,
base <- camera in mm with OpenCV camera axes, `mounted` "fixed" or "wrist"
(`harness.grounding.projection_matrix` / `pixel_ray` / `triangulate_pair` use exactly that). A
fixed camera's pose is its eye-to-hand transform; a wrist camera's pose is the current FLANGE pose
times its eye-in-hand transform (flange <- camera), so it must be rebuilt from each observation's
measured joints. The flange, never the TCP: the hand-eye result then stays valid when the tool
offset changes (docs/calibration.md). `calibrated_source` wraps a frame source and a calibration
file into a `CameraSource`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hardware.calibration.errors import CalibrationError
from hardware.calibration.result import CalibrationResult
from hardware.calibration.transforms import Mat, is_rigid
from hardware.cameras.calibrated import CalibratedCamera, FrameSource
from hardware.cameras.frame import Intrinsics
from harness.state import CameraModel, RobotState


def flange_of(state: RobotState) -> Mat:
    """base <- flange (mm) from a measured `RobotState`: the forward kinematics of its joints (its
    tool pose is the TCP, which a wrist camera's hand-eye transform is not relative to)."""
    from hardware.xarm.kinematics import flange_matrix

    if len(state.joints_deg) < 6:
        raise CalibrationError("the RobotState has no joint angles: pass the flange pose as a 4x4 base <- flange")
    return flange_matrix(state.joints_deg)


def camera_model(result: CalibrationResult, intrinsics: Intrinsics | None = None, *,
                 flange_pose: Mat | RobotState | None = None, name: str | None = None) -> CameraModel:
    """The harness `CameraModel` of a calibrated camera.

    `intrinsics`: the camera's own (e.g. `RealSenseCamera.intrinsics`); None uses the ones the
    calibration was solved with; a size that differs from the calibration's is refused. The
    harness model is pinhole only: images of a camera with significant distortion must be undistorted
    before the Locator sees them. `flange_pose` (a 4x4 base <- flange, or a `RobotState` whose
    joints give it by forward kinematics) places an eye-in-hand (wrist) calibration: given, `pose`
    is base <- camera at that instant (what `harness.grounding` triangulates with); None, `pose` is
    the hand-eye transform flange <- camera, which is what `hardware.camera_source.CameraSource.model()`
    promises for `mounted == "wrist"` (the adapter composes it with the measured flange pose).
    Ignored for eye-to-hand.
    """
    intr = intrinsics or result.intrinsics
    if (intr.width, intr.height) != (result.intrinsics.width, result.intrinsics.height):
        raise CalibrationError(f"camera {result.camera!r}: intrinsics for {intr.width}x{intr.height} but calibrated at "
                               f"{result.intrinsics.width}x{result.intrinsics.height}; stream at the calibrated size")
    if result.mode == "eye-to-hand":
        pose, mounted = np.array(result.transform, dtype=np.float64), "fixed"
    elif flange_pose is None:  # the CameraSource contract: a wrist model's pose is flange <- camera
        pose, mounted = np.array(result.transform, dtype=np.float64), "wrist"
    else:
        flange = flange_of(flange_pose) if isinstance(flange_pose, RobotState) else np.asarray(flange_pose, dtype=np.float64)
        if not is_rigid(flange):
            raise CalibrationError("flange_pose is not a 4x4 rigid transform")
        pose, mounted = flange @ result.transform, "wrist"
    return CameraModel(name=name or result.camera, width=intr.width, height=intr.height, fx=intr.fx, fy=intr.fy,
                       cx=intr.cx, cy=intr.cy, pose=pose, mounted=mounted)


def load_camera_model(path: str | Path, intrinsics: Intrinsics | None = None, *,
                      flange_pose: Mat | RobotState | None = None, name: str | None = None) -> CameraModel:
    """`camera_model` of the calibration file at `path`."""
    return camera_model(CalibrationResult.load(path), intrinsics, flange_pose=flange_pose, name=name)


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
