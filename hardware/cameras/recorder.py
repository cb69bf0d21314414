"""`record()`: write frames from any camera source in the format `RecordedCamera` replays."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from hardware.cameras.errors import CameraError
from hardware.cameras.frame import Frame, Intrinsics
from hardware.cameras.recording import CameraInfo, write_camera_info, write_color, write_depth, write_frames_index


class _Source(Protocol):
    name: str

    @property
    def intrinsics(self) -> Intrinsics: ...

    def latest(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame: ...


def record(source: _Source, folder: str | Path, count: int, *, timeout_s: float = 2.0) -> Path:
    """Write `count` successive distinct frames of `source` (each stamped after the previous one)
    into `folder`, with the source's intrinsics and serial; returns the folder. Refuses a folder
    that already holds a recording."""
    if count < 1:
        raise CameraError(f"record: count must be >= 1, got {count}")
    out = Path(folder)
    if (out / "frames.json").exists():
        raise CameraError(f"{out} already holds a recording; choose an empty folder")
    serial = str(getattr(source, "serial", "") or "")
    write_camera_info(out, CameraInfo(source.name, serial, source.intrinsics))
    entries: list[dict[str, Any]] = []
    last: float | None = None
    for i in range(count):
        frame = source.latest(min_time=last, timeout_s=timeout_s)
        last = frame.timestamp
        color, depth = f"{i:06d}_color.png", f"{i:06d}_depth.png" if frame.depth is not None else None
        write_color(out / color, frame.color)
        if frame.depth is not None and depth is not None:
            write_depth(out / depth, frame.depth)
        entries.append({"index": frame.index, "timestamp": frame.timestamp, "color": color, "depth": depth})
    write_frames_index(out, entries)
    return out
