"""The cameras' errors: a branch `CameraError` of `HardwareError`, each message naming what would be valid."""

from __future__ import annotations

from hardware.errors import HardwareError


class CameraError(HardwareError):
    """A camera could not be opened, read or configured."""


class CameraNotFound(CameraError):
    """The requested device is not there; the message lists the devices that are."""


class FrameTimeout(CameraError):
    """No frame newer than the requested time arrived within the timeout."""

    def __init__(self, camera: str, min_time: float | None, timeout_s: float, newest: float | None) -> None:
        self.camera, self.min_time, self.timeout_s, self.newest = camera, min_time, timeout_s, newest
        wanted = "any frame" if min_time is None else f"a frame stamped after t={min_time:.3f}"
        have = "no frame at all" if newest is None else f"the newest is stamped t={newest:.3f}"
        if newest is not None and min_time is not None:
            have += f" ({min_time - newest:.3f} s too old)"
        super().__init__(f"camera {camera!r}: {wanted} did not arrive within {timeout_s:.2f} s; {have}. "
                         "Is the camera streaming, and is its clock the host's time.time()?")
