"""`ThreadedCamera`: a live source whose background thread keeps grabbing and keeps only the newest frame."""

from __future__ import annotations

import threading
from typing import Self

from hardware.cameras.errors import CameraError
from hardware.cameras.frame import Frame, Intrinsics
from hardware.cameras.slot import LatestFrame

MAX_FAILED_GRABS = 10


class ThreadedCamera:
    """Base of the live cameras. Subclasses implement `_grab()` (block for the next frame; None when
    there was none this time; raise on a fault) and `_release()`, and call `_start()` once open.

    A grab thread drains the device continuously, so a reader always gets the newest frame rather
    than one that waited in a driver buffer; `latest(min_time=t)` waits for a frame stamped after t.
    After `MAX_FAILED_GRABS` consecutive failures the thread stops and readers get the error.
    """

    has_depth = False

    def __init__(self, name: str, intrinsics: Intrinsics | None, serial: str = "") -> None:
        if not name:
            raise CameraError("a camera needs a non-empty name")
        self.name = name
        self._intrinsics = intrinsics
        self.serial = serial
        self._slot = LatestFrame(name)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def intrinsics(self) -> Intrinsics:
        if self._intrinsics is None:
            raise CameraError(f"camera {self.name!r} has no intrinsics: pass intrinsics=Intrinsics.load(FILE) "
                              "(from `motormind calibrate`'s intrinsics solve or the maker's data)")
        return self._intrinsics

    def latest(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame:
        """The newest frame; with `min_time`, the newest stamped after it, waiting up to `timeout_s`."""
        return self._slot.get(min_time, timeout_s)

    def frame_after(self, t: float, timeout_s: float = 1.0) -> Frame:
        """The first frame stamped after `t` (e.g. when the robot settled)."""
        return self._slot.get(t, timeout_s)

    def close(self) -> None:
        """Stop the grab thread and release the device; idempotent."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._slot.close()
        if self._thread is not None:
            self._thread = None
            self._release()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _start(self) -> None:
        self._thread = threading.Thread(target=self._run, name=f"camera-{self.name}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        failures = 0
        while not self._stop.is_set():
            try:
                frame = self._grab()
                failures = 0
            except Exception as err:  # a driver fault: retried, then reported to readers
                failures += 1
                if failures >= MAX_FAILED_GRABS:
                    self._slot.fail(f"{type(err).__name__}: {err}")
                    return
                continue
            if frame is not None:
                self._slot.put(frame)

    def _grab(self) -> Frame | None:
        raise NotImplementedError

    def _release(self) -> None:
        raise NotImplementedError
