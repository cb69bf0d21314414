"""What a camera source hands out: `Intrinsics` (pinhole + distortion, JSON round trip) and `Frame`.

Conventions: colour is HxWx3 uint8 RGB; depth, when a camera has it, is HxW float32 metres aligned
to the colour image (same size, same intrinsics), 0 where the sensor has no reading; timestamps are
seconds on the host's `time.time()` clock (the harness's `t_wall`), and are a lower bound on when
the image was exposed, so `timestamp > t` means the image was taken after `t`.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hardware.cameras.errors import CameraError


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera in pixels. `distortion` is OpenCV's order (k1, k2, p1, p2[, k3, ...]); an
    empty tuple means none. `model` is what the device calls its distortion model (informational)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, ...] = ()
    model: str = "pinhole"

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise CameraError(f"intrinsics: image size must be positive, got {self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0) or not all(math.isfinite(v) for v in (self.fx, self.fy, self.cx, self.cy)):
            raise CameraError(f"intrinsics: focal lengths must be positive and finite, got fx={self.fx} fy={self.fy}")
        object.__setattr__(self, "distortion", tuple(float(v) for v in self.distortion))

    def matrix(self) -> NDArray[np.float64]:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def dist_coeffs(self) -> NDArray[np.float64]:
        """Distortion coefficients for OpenCV (five zeros when there are none)."""
        return np.array(self.distortion if self.distortion else (0.0,) * 5, dtype=np.float64)

    @classmethod
    def from_matrix(cls, k: NDArray[np.float64], size: tuple[int, int], distortion: tuple[float, ...] = (),
                    model: str = "pinhole") -> Intrinsics:
        """From a 3x3 K and (width, height)."""
        return cls(int(size[0]), int(size[1]), float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]),
                   tuple(float(v) for v in distortion), model)

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["distortion"] = list(self.distortion)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Intrinsics:
        """From `to_dict()`'s keys; other keys (a recording's camera name, serial) are ignored."""
        required = ("width", "height", "fx", "fy", "cx", "cy")
        missing = [k for k in required if k not in data]
        if missing:
            raise CameraError(f"intrinsics: missing {', '.join(missing)}; expected keys: "
                              f"{', '.join(required)}, optional distortion, model")
        return cls(int(data["width"]), int(data["height"]), float(data["fx"]), float(data["fy"]),
                   float(data["cx"]), float(data["cy"]), tuple(data.get("distortion", ())),
                   str(data.get("model", "pinhole")))

    @classmethod
    def load(cls, path: str | Path) -> Intrinsics:
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as err:
            raise CameraError(f"intrinsics file {path}: {err}") from err


@dataclass(frozen=True)
class Frame:
    """One capture: `color` HxWx3 uint8 RGB, `depth` HxW float32 metres aligned to colour (or None),
    `timestamp` seconds on `time.time()`'s clock, `index` the source's frame counter."""

    color: NDArray[np.uint8]
    timestamp: float
    depth: NDArray[np.float32] | None = None
    index: int = 0
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.color.ndim != 3 or self.color.shape[2] != 3 or self.color.dtype != np.uint8:
            raise CameraError(f"frame colour must be HxWx3 uint8 RGB, got {self.color.shape} {self.color.dtype}")
        if self.depth is not None and (self.depth.shape != self.color.shape[:2] or self.depth.dtype != np.float32):
            raise CameraError(f"frame depth must be {self.color.shape[:2]} float32 metres aligned to colour, "
                              f"got {self.depth.shape} {self.depth.dtype}")
