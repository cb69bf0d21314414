"""A fake `pyrealsense2` module: the names `RealSenseCamera` uses, with the real API's shapes
(test_realsense checks each name exists on the real module when it is importable)."""

from __future__ import annotations

import enum
import time
from types import SimpleNamespace
from typing import Any

import numpy as np

USED_NAMES = ["pipeline", "config", "align", "context", "stream", "format", "camera_info", "timestamp_domain",
              "intrinsics", "pipeline_profile", "composite_frame", "video_frame", "depth_frame", "device",
              "depth_sensor", "video_stream_profile"]
USED_MEMBERS = {
    "pipeline": ["start", "stop", "wait_for_frames"], "config": ["enable_device", "enable_stream"],
    "align": ["process"], "context": ["query_devices"], "pipeline_profile": ["get_device", "get_stream"],
    "device": ["get_info", "first_depth_sensor"], "depth_sensor": ["get_depth_scale"],
    "composite_frame": ["get_color_frame", "get_depth_frame"],
    "video_frame": ["get_data", "get_timestamp", "get_frame_timestamp_domain", "get_frame_number"],
    "video_stream_profile": ["get_intrinsics"], "stream_profile": ["as_video_stream_profile"],
    "intrinsics": ["width", "height", "fx", "fy", "ppx", "ppy", "coeffs", "model"],
}
USED_ENUMS = {"stream": ["color", "depth"], "format": ["rgb8", "bgr8", "z16"], "camera_info": ["serial_number"],
              "timestamp_domain": ["global_time", "system_time", "hardware_clock"]}


class stream(enum.Enum):  # noqa: N801 - the real module's spelling
    color = 2
    depth = 1


class format(enum.Enum):  # noqa: N801, A001
    z16 = 1
    rgb8 = 5
    bgr8 = 6


class camera_info(enum.Enum):  # noqa: N801
    serial_number = 1


class timestamp_domain(enum.Enum):  # noqa: N801
    hardware_clock = 0
    system_time = 1
    global_time = 2


class _Frame:
    def __init__(self, data: np.ndarray, stamp_ms: float, number: int, domain: timestamp_domain) -> None:
        self._data, self._stamp, self._number, self._domain = data, stamp_ms, number, domain

    def __bool__(self) -> bool:
        return True

    def get_data(self) -> np.ndarray:
        return self._data

    def get_timestamp(self) -> float:
        return self._stamp

    def get_frame_timestamp_domain(self) -> timestamp_domain:
        return self._domain

    def get_frame_number(self) -> int:
        return self._number


class composite_frame:  # noqa: N801
    def __init__(self, color: _Frame, depth: _Frame | None, aligned: bool = False) -> None:
        self.color, self.depth, self.aligned = color, depth, aligned

    def get_color_frame(self) -> _Frame:
        return self.color

    def get_depth_frame(self) -> _Frame | None:
        return self.depth


class align:  # noqa: N801
    def __init__(self, to: stream) -> None:
        assert to is stream.color
        self.calls = 0

    def process(self, frames: composite_frame) -> composite_frame:
        self.calls += 1
        return composite_frame(frames.color, frames.depth, aligned=True)


class config:  # noqa: N801
    def __init__(self) -> None:
        self.device: str | None = None
        self.streams: list[tuple[Any, ...]] = []

    def enable_device(self, serial: str) -> None:
        self.device = serial

    def enable_stream(self, kind: stream, width: int, height: int, fmt: format, fps: int) -> None:
        self.streams.append((kind, width, height, fmt, fps))


class _Device:
    def __init__(self, serial: str) -> None:
        self.serial = serial

    def get_info(self, info: camera_info) -> str:
        return self.serial

    def first_depth_sensor(self) -> Any:
        return SimpleNamespace(get_depth_scale=lambda: 0.001)


class _Profile:
    def __init__(self, cfg: config, serial: str) -> None:
        self.cfg, self.serial = cfg, serial

    def get_device(self) -> _Device:
        return _Device(self.serial)

    def get_stream(self, kind: stream) -> Any:
        _, w, h, _, _ = next(s for s in self.cfg.streams if s[0] is kind)
        intr = SimpleNamespace(width=w, height=h, fx=600.0, fy=601.0, ppx=w / 2 + 1, ppy=h / 2 - 1,
                               coeffs=[0.0] * 5, model="distortion.inverse_brown_conrady")
        return SimpleNamespace(as_video_stream_profile=lambda: SimpleNamespace(get_intrinsics=lambda: intr))


class FakeDevices:
    """The devices the fake module 'has': serials, and what their frames look like."""

    serials = ["123456789012"]
    domain = timestamp_domain.global_time
    period_s = 0.01


class pipeline:  # noqa: N801
    def __init__(self) -> None:
        self.started = self.stopped = False
        self.cfg: config | None = None
        self.n = 0

    def start(self, cfg: config) -> _Profile:
        serial = cfg.device or FakeDevices.serials[0]
        if serial not in FakeDevices.serials:
            raise RuntimeError("No device connected")
        self.cfg, self.started = cfg, True
        return _Profile(cfg, serial)

    def wait_for_frames(self, timeout_ms: int = 5000) -> composite_frame:
        if self.stopped:
            raise RuntimeError("wait_for_frames cannot be called before start()")
        time.sleep(FakeDevices.period_s)
        assert self.cfg is not None
        self.n += 1
        _, w, h, _, _ = self.cfg.streams[0]
        rgb = np.full((h, w, 3), self.n % 256, np.uint8)
        rgb[..., 0] = 200  # red channel: RGB order, not BGR
        depth = np.full((h, w), 750, np.uint16)
        stamp = time.time() * 1000.0
        return composite_frame(_Frame(rgb, stamp, self.n, FakeDevices.domain), _Frame(depth, stamp, self.n, FakeDevices.domain))

    def stop(self) -> None:
        self.stopped = True


class context:  # noqa: N801
    def query_devices(self) -> list[_Device]:
        return [_Device(s) for s in FakeDevices.serials]


def module() -> SimpleNamespace:
    return SimpleNamespace(pipeline=pipeline, config=config, align=align, context=context, stream=stream,
                           format=format, camera_info=camera_info, timestamp_domain=timestamp_domain)
