"""`RealSenseCamera`: an Intel RealSense (D400 series) through pyrealsense2, colour + depth aligned to colour.

pyrealsense2 is an optional extra (`pip install 'motormind[realsense]'`, x86_64 wheels) and needs
Debian's `libusb-1.0-0`. It is imported when a camera is opened, never at import time, and a module
object can be passed as `rs` (the tests pass a fake that mirrors the real API).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np

from hardware.cameras.errors import CameraError, CameraNotFound
from hardware.cameras.frame import Frame, Intrinsics
from hardware.cameras.threaded import ThreadedCamera

INSTALL_HINT = "pip install 'motormind[realsense]' (x86_64) and apt-get install libusb-1.0-0"
ARRIVAL_LATENCY_S = 0.05
"""Subtracted from a host-arrival stamp (system_time / hardware_clock domains), see `_timestamp`."""


def import_pyrealsense2() -> ModuleType:
    """The real pyrealsense2 module, or a `CameraError` that says how to install it."""
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found]
    except ImportError as err:
        raise CameraError(f"pyrealsense2 is not importable ({err}): {INSTALL_HINT}") from err
    return rs


def connected_serials(rs: Any) -> list[str]:
    """Serial numbers of the RealSense devices on this host."""
    return [d.get_info(rs.camera_info.serial_number) for d in rs.context().query_devices()]


class RealSenseCamera(ThreadedCamera):
    """A RealSense's colour stream (RGB8) and, with `depth=True`, its depth aligned to colour.

    - Intrinsics come from the device (the colour stream's, which aligned depth shares).
    - Depth is float32 metres (the device's z16 units times its depth scale), 0 = no reading.
    - Only the newest frame set is kept: a grab thread calls `wait_for_frames` continuously.
    - Timestamps: in the device's `global_time` domain (hardware clock mapped to host time, the
      default on D400) the frame's own timestamp is used; otherwise (`system_time`,
      `hardware_clock`) the host arrival time minus `ARRIVAL_LATENCY_S`. Seconds, `time.time()` clock.
    - `serial` picks a device (None: the only one); an unknown serial lists the connected ones.
    """

    has_depth = True

    def __init__(self, name: str, serial: str | None = None, *, width: int = 640, height: int = 480, fps: int = 30,
                 depth: bool = True, timeout_ms: int = 1000, rs: Any = None,
                 clock: Callable[[], float] = time.time) -> None:
        self.rs = rs if rs is not None else import_pyrealsense2()
        rs = self.rs
        self.has_depth = depth
        self._timeout_ms, self._clock = int(timeout_ms), clock
        pipeline = rs.pipeline()
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        if depth:
            config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        try:
            profile = pipeline.start(config)
        except RuntimeError as err:
            try:
                found = ", ".join(connected_serials(rs)) or "none"
            except RuntimeError:
                found = "unknown"
            raise CameraNotFound(f"RealSense {name!r} (serial {serial or 'any'}, {width}x{height}@{fps}): {err}; "
                                 f"connected serials: {found}") from err
        device = profile.get_device()
        self._pipeline = pipeline
        self._depth_scale = float(device.first_depth_sensor().get_depth_scale()) if depth else 0.0
        self._align = rs.align(rs.stream.color) if depth else None
        raw = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        intrinsics = Intrinsics(int(raw.width), int(raw.height), float(raw.fx), float(raw.fy), float(raw.ppx),
                                float(raw.ppy), tuple(float(c) for c in raw.coeffs), str(raw.model))
        super().__init__(name, intrinsics, str(device.get_info(rs.camera_info.serial_number)))
        self._start()

    @property
    def depth_scale_m(self) -> float:
        """Metres per depth unit as the device reports it (0 without depth)."""
        return self._depth_scale

    def _grab(self) -> Frame | None:
        frames = self._pipeline.wait_for_frames(self._timeout_ms)
        if self._align is not None:
            frames = self._align.process(frames)
        color = frames.get_color_frame()
        if not color:
            return None
        rgb = np.array(np.asanyarray(color.get_data()), dtype=np.uint8, copy=True)
        depth = None
        if self._align is not None:
            raw = frames.get_depth_frame()
            if not raw:
                return None
            depth = np.asanyarray(raw.get_data()).astype(np.float32) * np.float32(self._depth_scale)
        return Frame(rgb, self._timestamp(color), depth, int(color.get_frame_number()),
                     {"domain": str(color.get_frame_timestamp_domain())})

    def _timestamp(self, frame: Any) -> float:
        if frame.get_frame_timestamp_domain() == self.rs.timestamp_domain.global_time:
            return float(frame.get_timestamp()) / 1000.0
        return self._clock() - ARRIVAL_LATENCY_S

    def _release(self) -> None:
        with contextlib.suppress(RuntimeError):
            self._pipeline.stop()
