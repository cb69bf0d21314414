"""`OpenCVCamera`: any `cv2.VideoCapture` device (USB webcam, V4L2, a stream URL), colour only."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from hardware.cameras.errors import CameraError, CameraNotFound
from hardware.cameras.frame import Frame, Intrinsics
from hardware.cameras.threaded import ThreadedCamera

DEFAULT_LATENCY_S = 0.1
"""Subtracted from the arrival time: OpenCV reports no exposure time, and a frame stamped at arrival
could have been taken before the robot settled. 0.1 s covers a USB webcam at 30 fps with one frame
in flight; measure a camera's own latency and pass it."""


class OpenCVCamera(ThreadedCamera):
    """A colour camera through `cv2.VideoCapture(device)`; no depth.

    `intrinsics` must come from a calibration (a webcam reports none); `latest()` works without them,
    the `intrinsics` property raises. Width, height and fps are requested from the driver and the
    size actually delivered is checked against the intrinsics. `capture` replaces `cv2.VideoCapture`
    (tests); `clock` replaces `time.time`.
    """

    has_depth = False

    def __init__(self, name: str, device: int | str = 0, *, intrinsics: Intrinsics | None = None,
                 width: int | None = None, height: int | None = None, fps: float | None = None,
                 latency_s: float = DEFAULT_LATENCY_S, serial: str = "",
                 capture: Callable[..., Any] = cv2.VideoCapture, clock: Callable[[], float] = time.time) -> None:
        super().__init__(name, intrinsics, serial or str(device))
        if latency_s < 0:
            raise CameraError(f"camera {name!r}: latency_s must be >= 0, got {latency_s}")
        self._latency_s, self._clock, self._index = latency_s, clock, 0
        self._cap = capture(device)
        if not self._cap.isOpened():
            raise CameraNotFound(f"camera {name!r}: cv2.VideoCapture({device!r}) did not open; "
                                 "give a device index (0, 1, ...), a /dev/videoN path or a stream URL")
        for prop, value in ((cv2.CAP_PROP_FRAME_WIDTH, width), (cv2.CAP_PROP_FRAME_HEIGHT, height),
                            (cv2.CAP_PROP_FPS, fps), (cv2.CAP_PROP_BUFFERSIZE, 1)):
            if value is not None:
                self._cap.set(prop, float(value))
        first = self._read()
        if first is None:
            self._cap.release()
            raise CameraError(f"camera {name!r}: opened {device!r} but read no frame")
        h, w = first.color.shape[:2]
        if intrinsics is not None and (intrinsics.width, intrinsics.height) != (w, h):
            self._cap.release()
            raise CameraError(f"camera {name!r} delivers {w}x{h} but its intrinsics are for "
                              f"{intrinsics.width}x{intrinsics.height}: request that size or recalibrate")
        self._slot.put(first)
        self._start()

    def _read(self) -> Frame | None:
        ok, bgr = self._cap.read()
        if not ok or bgr is None:
            return None
        stamp = self._clock() - self._latency_s
        rgb = cv2.cvtColor(bgr, cv2.COLOR_GRAY2RGB) if bgr.ndim == 2 else cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        self._index += 1
        return Frame(np.ascontiguousarray(rgb, dtype=np.uint8), stamp, None, self._index)

    def _grab(self) -> Frame | None:
        frame = self._read()
        if frame is None:
            raise CameraError("VideoCapture.read() returned no frame")
        return frame

    def _release(self) -> None:
        self._cap.release()
