"""The camera contract of the real arm: what `XArmRobot.observe()` reads frames from.

Implementations live in `hardware/cameras/` (RealSense, OpenCV); tests use `StaticImageSource`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from harness.state import CameraModel


@dataclass(frozen=True)
class CapturedImage:
    """One captured image: `rgb` HxWx3 uint8 upright, `depth` HxW float32 metres (or None),
    `t_wall` the capture time (time.time(), seconds)."""

    rgb: NDArray[np.uint8]
    t_wall: float
    depth: NDArray[np.float32] | None = None


@runtime_checkable
class CameraSource(Protocol):
    """A calibrated camera the hardware adapter captures from.

    Contract:
    - `name` is unique among one robot's sources; it keys `Observation.frames`.
    - `model()` returns the `CameraModel` (harness.state): intrinsics in pixels at the size that
      `capture()` delivers, and `pose` from calibration, 4x4, mm, OpenCV optical frame. For
      `mounted == "fixed"` the pose is base <- camera; for `mounted == "wrist"` it is
      flange <- camera (the hand-eye result), and the adapter composes it with the measured
      flange pose at capture time. It is cheap and never touches the device.
    - `capture()` returns the newest frame, blocking at most about one frame period; it raises a
      `hardware.errors.HardwareError` when the device fails. It may be called from any thread,
      one call at a time.
    - `capture_after(t_wall, timeout_s)` returns the first frame stamped after `t_wall`
      (`time.time()` seconds), waiting up to `timeout_s` and raising a `HardwareError` (the
      cameras' `FrameTimeout`) when none comes: frames a decision is made on are taken after the
      robot settled, so the adapter's `observe()` after a motion asks for one exposed after the
      motion ended.
    - `close()` releases the device; idempotent.
    """

    name: str

    def model(self) -> CameraModel: ...

    def capture(self) -> CapturedImage: ...

    def capture_after(self, t_wall: float, timeout_s: float = 1.0) -> CapturedImage: ...

    def close(self) -> None: ...


class StaticImageSource:
    """A `CameraSource` that returns one fixed image (tests and the `--fake` path)."""

    def __init__(self, model: CameraModel, rgb: NDArray[np.uint8] | None = None) -> None:
        self.name = model.name
        self._model = model
        self._rgb = rgb if rgb is not None else np.zeros((model.height, model.width, 3), np.uint8)
        if self._rgb.shape != (model.height, model.width, 3):
            raise ValueError(f"image shape {self._rgb.shape} does not match the model's "
                             f"{model.height}x{model.width}x3")

    def model(self) -> CameraModel:
        return self._model

    def capture(self) -> CapturedImage:
        return CapturedImage(self._rgb, time.time())

    def capture_after(self, t_wall: float, timeout_s: float = 1.0) -> CapturedImage:
        """The image, stamped now (always after `t_wall` unless `t_wall` is in the future, when the
        stamp is just after it: a static camera has a frame for every instant)."""
        return CapturedImage(self._rgb, max(time.time(), math.nextafter(t_wall, math.inf)))

    def close(self) -> None:
        pass
