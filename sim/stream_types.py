"""The dashboard stream's types: what it is asked (`StreamSettings`), what it sends (`StreamFrame`,
`StreamPoses`: their `wire()` dicts cross the worker's pipe, docs/streaming.md) and what it did
(`StreamStats`, in the episode summary's `live_stream`). The stream itself is `sim.live_stream`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

from sim.errors import SimError


class StreamSettingsError(SimError, ValueError):
    """Settings of the live stream out of range; the message says which and what is allowed."""


@dataclass(frozen=True)
class StreamSettings:
    """What the dashboard asks of the stream. `budget`/`paused_budget`: the share of one core
    (render and encode wall seconds per second) the stream may take under each clock; `lease_s`:
    how long one `watch()` keeps it on; `cameras` None: every camera the robot observes."""

    frame_hz: float = 15.0
    pose_hz: float = 20.0
    width: int = 320
    height: int = 240
    jpeg_quality: int = 75
    antialias: bool = False
    budget: float = 0.6
    paused_budget: float = 0.05
    lease_s: float = 3.0
    cameras: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        checks = [("frame_hz", 0 < self.frame_hz <= 60, "in (0, 60]"), ("pose_hz", 0 < self.pose_hz <= 60, "in (0, 60]"),
                  ("width", 16 <= self.width <= 1920, "16 to 1920"), ("height", 16 <= self.height <= 1080, "16 to 1080"),
                  ("jpeg_quality", 10 <= self.jpeg_quality <= 100, "10 to 100"), ("budget", 0 < self.budget <= 4, "in (0, 4]"),
                  ("paused_budget", 0 < self.paused_budget <= 4, "in (0, 4]"), ("lease_s", 0 < self.lease_s <= 60, "in (0, 60]")]
        bad = [f"{name}={getattr(self, name)!r} (must be {allowed})" for name, ok, allowed in checks if not ok]
        if bad:
            raise StreamSettingsError("live stream settings out of range: " + "; ".join(bad))

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> StreamSettings:
        """Settings from `to_json`'s text; an unknown field or a bad value is a StreamSettingsError."""
        try:
            fields = json.loads(text) if text.strip() else {}
            if not isinstance(fields, dict):
                raise TypeError("not a JSON object")
            if fields.get("cameras") is not None:
                fields["cameras"] = tuple(str(c) for c in fields["cameras"])
            return cls(**fields)
        except (TypeError, ValueError) as err:
            if isinstance(err, StreamSettingsError):
                raise
            known = ", ".join(cls.__dataclass_fields__)
            raise StreamSettingsError(f"bad live stream settings {text[:200]!r}: {err} (fields: {known})") from None


@dataclass(frozen=True)
class StreamFrame:
    """One camera image of the stream. Wall clock (time.time()): `t_state` when the stepping thread
    copied the state it shows, `t_render` when its render began, `t_encoded` when its JPEG was done;
    `render_s`/`encode_s` what those two stages took; `index` numbers the frame sets of the stream."""

    camera: str
    index: int
    t_sim: float
    t_state: float
    t_render: float
    t_encoded: float
    render_s: float
    encode_s: float
    width: int
    height: int
    jpeg: bytes

    def wire(self) -> dict[str, Any]:
        return {"kind": "frame", **asdict(self)}


@dataclass(frozen=True)
class StreamPoses:
    """World poses of the moving bodies and the tool ("tcp"): `bodies` maps a name to
    (x, y, z mm, w, x, y, z), the `scene_poses` event's figures, taken at `t_state` (wall)."""

    index: int
    t_sim: float
    t_state: float
    bodies: dict[str, tuple[float, ...]]

    def wire(self) -> dict[str, Any]:
        return {"kind": "poses", **asdict(self)}


@dataclass
class StreamStats:
    """What the stream did: frame sets rendered, images, frame sets skipped (scene unmoved,
    realtime clock behind), poses sent, and the wall seconds spent rendering and encoding."""

    frame_sets: int = 0
    images: int = 0
    skipped_unmoved: int = 0
    skipped_behind: int = 0
    poses: int = 0
    render_s: float = 0.0
    encode_s: float = 0.0
    watched_s: float = 0.0
    error: str | None = None
    per_camera: dict[str, int] = field(default_factory=dict)
