"""`RecordedCamera`: replays a recording folder (see `recording.py`) as a camera source."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from hardware.cameras.errors import CameraError, FrameTimeout
from hardware.cameras.frame import Frame, Intrinsics
from hardware.cameras.recording import load_frame, read_camera_info, read_frames_index


class RecordedCamera:
    """A camera source over recorded frames.

    Two ways to replay:
    - stepping (`realtime=False`, the default): each `latest()` returns the next recorded frame with
      its recorded timestamp; `min_time` skips frames stamped at or before it. Past the last frame it
      starts over when `loop`, otherwise raises `CameraError`. Deterministic: for tests.
    - `realtime=True`: the recording plays on the host clock from the moment the camera is opened,
      frames re-stamped `t_open + (t_k - t_0)`; `latest()` returns the newest frame already "taken"
      and `latest(min_time=t)` waits (up to `timeout_s`) like a live camera, raising `FrameTimeout`.
    Frames are read from disk when handed out, so a long recording costs no memory.
    """

    def __init__(self, folder: str | Path, *, realtime: bool = False, loop: bool = False, name: str | None = None,
                 clock: Callable[[], float] = time.time, sleep: Callable[[float], None] = time.sleep) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise CameraError(f"recording {self.folder} is not a folder")
        info = read_camera_info(self.folder)
        self.name = name or info.name
        self.serial = info.serial
        self._intrinsics = info.intrinsics
        self._entries = read_frames_index(self.folder)
        self.has_depth = any(e.get("depth") for e in self._entries)
        self._realtime, self._loop, self._clock, self._sleep = realtime, loop, clock, sleep
        self._cursor = 0
        self._t0 = float(self._entries[0]["timestamp"])
        self._span = float(self._entries[-1]["timestamp"]) - self._t0
        self._period = self._span + (self._span / max(1, len(self._entries) - 1) if len(self._entries) > 1 else 0.1)
        self._opened = clock()
        self._closed = False

    @property
    def intrinsics(self) -> Intrinsics:
        return self._intrinsics

    def __len__(self) -> int:
        return len(self._entries)

    def latest(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame:
        if self._closed:
            raise CameraError(f"camera {self.name!r} is closed")
        return self._realtime_latest(min_time, timeout_s) if self._realtime else self._step(min_time)

    def frame_after(self, t: float, timeout_s: float = 1.0) -> Frame:
        return self.latest(min_time=t, timeout_s=timeout_s)

    def close(self) -> None:
        self._closed = True

    def _step(self, min_time: float | None) -> Frame:
        for _ in range(2):
            while self._cursor < len(self._entries):
                entry = self._entries[self._cursor]
                self._cursor += 1
                if min_time is None or float(entry["timestamp"]) > min_time:
                    return load_frame(self.folder, entry)
            if not self._loop:
                break
            self._cursor = 0
        after = "" if min_time is None else f" stamped after t={min_time:.3f}"
        raise CameraError(f"recording {self.folder} ({len(self._entries)} frames) has no further frame{after}; "
                          "pass loop=True to replay it again")

    def _available(self, now: float) -> tuple[int, float] | None:
        """The index and re-stamped time of the newest frame taken by `now`."""
        elapsed = now - self._opened
        if elapsed < 0:
            return None
        lap = 0
        if self._loop:
            lap = int(elapsed // self._period)
            elapsed -= lap * self._period
        best = None
        for i, entry in enumerate(self._entries):
            if float(entry["timestamp"]) - self._t0 <= elapsed:
                best = i
        if best is None:
            return None
        return best, self._opened + lap * self._period + float(self._entries[best]["timestamp"]) - self._t0

    def _realtime_latest(self, min_time: float | None, timeout_s: float) -> Frame:
        deadline = self._clock() + timeout_s
        while True:
            found = self._available(self._clock())
            if found is not None and (min_time is None or found[1] > min_time):
                index, stamp = found
                return replace(load_frame(self.folder, self._entries[index]), timestamp=stamp)
            now = self._clock()
            if now >= deadline:
                raise FrameTimeout(self.name, min_time, timeout_s, None if found is None else found[1])
            self._sleep(min(0.005, deadline - now))
