"""The calibrated camera sources of a hardware config: one `CameraSource` per `[[cameras]]` entry.

A real camera is opened with its driver (`registry.open_camera`) and wrapped with its own
calibration file (`CameraConfig.calibration`, `hardware.calibration.calibrated_source`): a fixed
camera needs an eye-to-hand result (base <- camera), a wrist camera an eye-in-hand one (flange <-
camera). With `fake` (the config's test-only `[arm] fake = true`) every camera is a
`StaticImageSource` with the calibrated model when its file exists, else a plausible default.
Not exported from `hardware.cameras` (it imports `hardware.calibration`, which imports this package).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hardware.camera_source import CameraSource, StaticImageSource
from hardware.config import CameraConfig, HardwareConfig
from hardware.errors import ConfigError, HardwareError
from harness.state import CameraModel

MODES = {"fixed": "eye-to-hand", "wrist": "eye-in-hand"}


def open_sources(config: HardwareConfig, *, fake: bool | None = None) -> list[CameraSource]:
    """Open every camera of `config`, calibrated; on any failure those opened are closed again."""
    fake = config.arm.fake if fake is None else fake
    out: list[CameraSource] = []
    try:
        for cam in config.cameras:
            out.append(static_source(cam) if fake else calibrated(cam))
    except BaseException:
        for source in out:
            source.close()
        raise
    return out


def calibrated(cam: CameraConfig) -> CameraSource:
    """The camera `cam` describes, opened, with its calibration file's model."""
    from hardware.calibration import CalibrationResult, calibrated_source
    from hardware.cameras.registry import open_camera

    path = _calibration(cam)
    result = CalibrationResult.load(path)
    if result.mode != MODES[cam.mounted]:
        raise ConfigError(f"camera {cam.name!r} is mounted {cam.mounted!r} but its calibration {path} is "
                          f"{result.mode}; a {cam.mounted} camera needs a --mode {MODES[cam.mounted]} result")
    source = open_camera(cam)
    try:
        return calibrated_source(source, path)
    except BaseException:
        source.close()
        raise


def static_source(cam: CameraConfig) -> StaticImageSource:
    """A fixed grey image with the camera's calibrated model (or a default one): tests and the fake arm."""
    model = default_model(cam)
    if cam.calibration is not None and cam.calibration.is_file():
        from hardware.calibration import load_camera_model

        model = load_camera_model(cam.calibration, name=cam.name)
    return StaticImageSource(model, np.full((model.height, model.width, 3), 128, np.uint8))


def default_model(cam: CameraConfig) -> CameraModel:
    """An uncalibrated stand-in: fx = fy = 0.9 width, centred; a fixed camera in front of the arm
    looking at the table, a wrist camera 60 mm off the flange looking along the tool axis."""
    w, h = cam.width, cam.height
    if cam.mounted == "wrist":
        pose = np.eye(4)
        pose[:3, 3] = (0.0, 60.0, 80.0)
    else:
        eye, target = np.array([1000.0, 0.0, 600.0]), np.array([400.0, 0.0, 0.0])
        z = (target - eye) / np.linalg.norm(target - eye)
        x = np.cross(z, (0.0, 0.0, 1.0))
        x /= np.linalg.norm(x)
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        pose[:3, 3] = eye
    return CameraModel(cam.name, w, h, 0.9 * w, 0.9 * w, w / 2, h / 2, pose, cam.mounted)


def _calibration(cam: CameraConfig) -> Path:
    if cam.calibration is None:
        raise ConfigError(f"camera {cam.name!r} has no calibration file: add calibration = \"calibration/"
                          f"{cam.name}.json\" to its [[cameras]] entry (motormind calibrate --camera {cam.name} "
                          f"--mode {MODES[cam.mounted]} ... --out that file; docs/calibration.md)")
    if not cam.calibration.is_file():
        raise HardwareError(f"camera {cam.name!r}: calibration file {cam.calibration} does not exist")
    return cam.calibration
