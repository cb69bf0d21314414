"""StreamStats: where a live frame's time went on its way to a viewer, stage by stage.

The stream stamps every frame (web/live.py): the simulation's state copied (`t_state`), its render
began (`t_render`), took `render_s`, its JPEG took `encode_s` (`t_encoded`), the service received it
(`t_service`); the dashboard adds when a view got it and when the view drew it into viser. From
those, per drawn frame: `wait` (state copied -> render began: the stream thread's schedule),
`render`, `encode`, `pipe` (encoded -> service: the worker's queue, its pipe, the pump), `bus`
(service -> view: the event loop, the bus, the dashboard's queue), `draw` (view got it -> drawn:
the redraw period and building the panel). What lies after (viser's serialisation, the proxy,
the browser) only the browser can time: the panel's `data-td` is the draw time (bench/stream.py).

Counts per camera: frames a view received and frames it drew (a view draws at most one per
camera per redraw, so received minus drawn is what latest-wins dropped there). All methods are
called from the dashboard's worker thread; `snapshot` from any thread.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Any

from web.live import LiveFrame, LivePoses

STAGES = ("wait", "render", "encode", "pipe", "bus", "draw")


class StreamStats:
    def __init__(self, keep: int = 5000) -> None:
        self._lock = threading.Lock()
        self._keep = keep
        self._stages: dict[str, deque[float]] = {s: deque(maxlen=keep) for s in STAGES}
        self._got: dict[str, float] = {}  # camera:index -> when a view received it
        self.received: dict[str, int] = {}
        self.received_t_state: dict[str, deque[float]] = {}  # camera -> t_state of each frame received
        self.drawn: dict[str, int] = {}
        self.poses_received = 0
        self.poses_drawn = 0

    def got_frame(self, frame: LiveFrame, at: float) -> None:
        with self._lock:
            self.received[frame.camera] = self.received.get(frame.camera, 0) + 1
            self.received_t_state.setdefault(frame.camera, deque(maxlen=self._keep)).append(frame.t_state)
            self._got[f"{frame.camera}:{frame.index}"] = at
            if len(self._got) > 1000:  # frames received but never drawn (dropped): forget the oldest
                for key in list(self._got)[:500]:
                    del self._got[key]

    def drew_frame(self, frame: LiveFrame, at: float) -> None:
        with self._lock:
            self.drawn[frame.camera] = self.drawn.get(frame.camera, 0) + 1
            got = self._got.pop(f"{frame.camera}:{frame.index}", at)
            for stage, value in (("wait", frame.t_render - frame.t_state), ("render", frame.render_s),
                                 ("encode", frame.encode_s), ("pipe", frame.t_service - frame.t_encoded),
                                 ("bus", got - frame.t_service), ("draw", at - got)):
                self._stages[stage].append(value)

    def got_poses(self, poses: LivePoses) -> None:
        with self._lock:
            self.poses_received += 1

    def drew_poses(self, poses: LivePoses) -> None:
        with self._lock:
            self.poses_drawn += 1

    def snapshot(self) -> dict[str, Any]:
        """Counts, and per stage the drawn frames' durations in seconds (oldest first)."""
        with self._lock:
            return {"received": dict(self.received), "drawn": dict(self.drawn),
                    "received_t_state": {c: list(v) for c, v in self.received_t_state.items()},
                    "poses_received": self.poses_received,
                    "poses_drawn": self.poses_drawn, "stages": {s: list(v) for s, v in self._stages.items()}}
