"""The dashboard stream's messages, typed: `LiveFrame` (one small camera image) and `LivePoses`.

They come from the simulator's `LiveStream` (sim/live_stream.py) through the worker's pipe and
the service's bus as plain dicts (docs/streaming.md); `parse_live` turns one into its type once,
and every view shares that object (the data URI of a frame is made once, not once per viewer).
Times are wall-clock seconds (time.time()): `t_state` when the simulation's state was copied,
`t_render` when the render began, `t_encoded` when the JPEG was done, `t_service` when the
service received it; `render_s`/`encode_s` are the two stages' durations.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from harness.events import BodyPose


@dataclass(frozen=True)
class LiveFrame:
    camera: str
    index: int
    t_sim: float
    t_state: float
    t_render: float
    t_encoded: float
    t_service: float
    render_s: float
    encode_s: float
    width: int
    height: int
    jpeg: bytes

    @cached_property
    def data_uri(self) -> str:
        """The image as an inline `src`, encoded once for every panel that shows it."""
        return "data:image/jpeg;base64," + base64.b64encode(self.jpeg).decode()


@dataclass(frozen=True)
class LivePoses:
    index: int
    t_sim: float
    t_state: float
    t_service: float
    bodies: dict[str, BodyPose]


def parse_live(data: Mapping[str, Any]) -> LiveFrame | LivePoses:
    """A stream message as its type; ValueError names what is wrong with a malformed one."""
    kind = data.get("kind")
    try:
        if kind == "frame":
            return LiveFrame(camera=str(data["camera"]), index=int(data["index"]), t_sim=float(data["t_sim"]),
                             t_state=float(data["t_state"]), t_render=float(data["t_render"]),
                             t_encoded=float(data["t_encoded"]), t_service=float(data.get("t_service") or 0.0),
                             render_s=float(data["render_s"]), encode_s=float(data["encode_s"]),
                             width=int(data["width"]), height=int(data["height"]), jpeg=bytes(data["jpeg"]))
        if kind == "poses":
            bodies = {str(name): BodyPose(pos_mm=tuple(row[:3]), quat_wxyz=tuple(row[3:7]))
                      for name, row in data["bodies"].items()}
            return LivePoses(index=int(data["index"]), t_sim=float(data["t_sim"]), t_state=float(data["t_state"]),
                             t_service=float(data.get("t_service") or 0.0), bodies=bodies)
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"malformed live {kind} message: {type(err).__name__}: {err}") from None
    raise ValueError(f"a live message is a frame or poses, not {kind!r}")
