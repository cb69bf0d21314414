"""`CalibratedCamera`: a frame source plus its calibrated `CameraModel`, as `hardware.camera_source.CameraSource`."""

from __future__ import annotations

from typing import Protocol

from hardware.camera_source import CapturedImage
from hardware.cameras.errors import CameraError
from hardware.cameras.frame import Frame, Intrinsics
from harness.state import CameraModel


class FrameSource(Protocol):
    """What the sources in this package share: `latest(min_time=, timeout_s=)` returns the newest
    frame (stamped after `min_time` when given, waiting up to `timeout_s`, else `FrameTimeout`)."""

    name: str

    @property
    def intrinsics(self) -> Intrinsics: ...

    def latest(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame: ...

    def close(self) -> None: ...


class CalibratedCamera:
    """Implements `CameraSource`: `model()` is the given model (from `hardware.calibration.camera_model`;
    a wrist camera's pose is flange <- camera, which the adapter composes with the measured flange pose),
    `capture()` the newest frame, `capture_after(t)` the first frame taken after `t`."""

    def __init__(self, source: FrameSource, model: CameraModel, capture_timeout_s: float = 1.0) -> None:
        intr = source.intrinsics
        if (model.width, model.height) != (intr.width, intr.height):
            raise CameraError(f"camera {source.name!r} streams {intr.width}x{intr.height} but its model is "
                              f"{model.width}x{model.height}")
        self.name = model.name
        self.source = source
        self._model = model
        self._timeout_s = capture_timeout_s

    def model(self) -> CameraModel:
        return self._model

    def capture(self) -> CapturedImage:
        return self._image(self.source.latest(None, self._timeout_s))

    def capture_after(self, t_wall: float, timeout_s: float | None = None) -> CapturedImage:
        return self._image(self.source.latest(t_wall, self._timeout_s if timeout_s is None else timeout_s))

    def close(self) -> None:
        self.source.close()

    @staticmethod
    def _image(frame: Frame) -> CapturedImage:
        return CapturedImage(frame.color, frame.timestamp, frame.depth)
