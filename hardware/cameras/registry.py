"""The camera drivers by name (`CameraConfig.driver`): an explicit dict and `register()`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

from hardware.cameras.errors import CameraError
from hardware.cameras.frame import Intrinsics


class CameraSpec(Protocol):
    """What opening a camera needs (hardware.config.CameraConfig has these fields)."""

    name: str
    driver: str
    device: str
    width: int
    height: int
    fps: int

    @property
    def options(self) -> Mapping[str, str | int | float | bool]: ...


Opener = Callable[[CameraSpec], Any]
DRIVERS: dict[str, Opener] = {}


def register(driver: str, opener: Opener) -> None:
    """Add a driver; a name already taken is refused."""
    if driver in DRIVERS:
        raise CameraError(f"camera driver {driver!r} is already registered")
    DRIVERS[driver] = opener


def open_camera(spec: CameraSpec) -> Any:
    """Open the camera `spec` describes with its driver; an unknown driver lists the known ones."""
    try:
        opener = DRIVERS[spec.driver]
    except KeyError:
        raise CameraError(f"camera {spec.name!r}: unknown driver {spec.driver!r}; "
                          f"available: {', '.join(sorted(DRIVERS))}") from None
    return opener(spec)


def _intrinsics_option(spec: CameraSpec) -> Intrinsics | None:
    path = spec.options.get("intrinsics")
    return Intrinsics.load(Path(str(path))) if path else None


def _realsense(spec: CameraSpec) -> Any:
    from hardware.cameras.realsense import RealSenseCamera

    return RealSenseCamera(spec.name, spec.device or None, width=spec.width, height=spec.height, fps=spec.fps,
                           depth=bool(spec.options.get("depth", True)))


def _opencv(spec: CameraSpec) -> Any:
    from hardware.cameras.opencv import DEFAULT_LATENCY_S, OpenCVCamera

    device: int | str = int(spec.device) if spec.device.isdigit() else (spec.device or 0)
    return OpenCVCamera(spec.name, device, intrinsics=_intrinsics_option(spec), width=spec.width,
                        height=spec.height, fps=spec.fps,
                        latency_s=float(spec.options.get("latency_s", DEFAULT_LATENCY_S)))


def _recorded(spec: CameraSpec) -> Any:
    from hardware.cameras.recorded import RecordedCamera

    return RecordedCamera(spec.device, realtime=bool(spec.options.get("realtime", True)),
                          loop=bool(spec.options.get("loop", True)), name=spec.name)


register("realsense", _realsense)
register("opencv", _opencv)
register("recorded", _recorded)
