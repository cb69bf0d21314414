"""One view's camera panels: per camera the newest image, from the dashboard's live stream or
from the episode's frame events, and the frustum images in the 3D mirror.

Two sources, one rule: a camera shows whichever image shows the later simulation time. While the
stream runs, its frames (small, 10-15 a second) are the newer ones; when it stops (nobody renews
it, a real robot has none, a replay) the frame events' images (the model's own, full size, at
each observation) take over by themselves. A panel is redrawn only when its image changed, and
only the latest image is drawn (latest wins: frames that arrived between two redraws are skipped).
"""

from __future__ import annotations

import base64
import time
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import viser

from web import panels
from web.live import LiveFrame
from web.scene import SceneMirror
from web.stream_stats import StreamStats

FRUSTUM_IMAGE_PERIOD_S = 0.25


def decode_jpeg(jpeg: bytes) -> np.ndarray | None:
    img = cv2.imdecode(np.frombuffer(jpeg, dtype=np.uint8), cv2.IMREAD_COLOR)
    return None if img is None else cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


@dataclass(frozen=True)
class EventImage:
    """A frame event's image: its seq, JPEG, the sim time it shows and its encoding's wall time."""

    seq: int
    jpeg: bytes
    t_sim: float
    t_wall: float


class CameraPanels:
    def __init__(self, client: viser.ClientHandle, folder: Any, mirror: SceneMirror, stats: StreamStats) -> None:
        self.client, self.folder, self.mirror, self.stats = client, folder, mirror, stats
        self.events: dict[str, EventImage] = {}
        self.live: dict[str, LiveFrame] = {}
        self._handles: dict[str, Any] = {}
        self._drawn: dict[str, tuple[str, int]] = {}
        self._frustum_at: dict[str, tuple[tuple[str, int], float]] = {}

    def clear(self) -> None:
        """A new episode (or a replay): forget the images; the panels stay and show the next ones."""
        self.events.clear()
        self.live.clear()
        self._drawn.clear()
        self._frustum_at.clear()

    def event_frame(self, camera: str, image: EventImage) -> None:
        self.events[camera] = image

    def live_frame(self, frame: LiveFrame) -> None:
        self.live[frame.camera] = frame
        self.stats.got_frame(frame, time.time())

    def content(self, camera: str) -> str | None:
        """The HTML the panel of `camera` shows now (None: no panel yet)."""
        handle = self._handles.get(camera)
        return None if handle is None else str(handle.content)

    def _current(self, camera: str) -> tuple[tuple[str, int], LiveFrame | EventImage] | None:
        live, event = self.live.get(camera), self.events.get(camera)
        if live is not None and (event is None or live.t_sim >= event.t_sim):
            return ("live", live.index), live
        if event is not None:
            return ("event", event.seq), event
        return None

    def draw(self, names: list[str]) -> bool:
        """Redraw the panels whose image changed (`names`: the scene's cameras, in order); True when
        a frustum image is still owed (its period is not up yet): draw again soon."""
        owed = False
        for name in names + [n for n in (*self.events, *self.live) if n not in names]:
            handle = self._handles.get(name)
            if handle is None:
                with self.folder:
                    handle = self._handles[name] = self.client.gui.add_html(panels.camera_panel(name, None))
            current = self._current(name)
            if current is None:
                continue
            key, image = current
            if self._drawn.get(name) != key:
                self._drawn[name] = key
                handle.content = self._html(name, key, image)
                if isinstance(image, LiveFrame):
                    self.stats.drew_frame(image, time.time())
            owed |= self._frustum(name, key, image)
        return owed

    @staticmethod
    def _html(name: str, key: tuple[str, int], image: LiveFrame | EventImage) -> str:
        now = time.time()
        if isinstance(image, LiveFrame):
            return panels.camera_panel(name, image.data_uri, source="live", key=key[1], t_shown=image.t_state,
                                       t_render=image.t_render, t_drawn=now)
        uri = "data:image/jpeg;base64," + base64.b64encode(image.jpeg).decode()
        return panels.camera_panel(name, uri, source="event", key=key[1], t_shown=image.t_wall, t_render=image.t_wall,
                                   t_drawn=now)

    def _frustum(self, name: str, key: tuple[str, int], image: LiveFrame | EventImage) -> bool:
        """The camera's image on its frustum in the 3D view, at most every FRUSTUM_IMAGE_PERIOD_S."""
        last = self._frustum_at.get(name, (("", -2), 0.0))
        if key == last[0]:
            return False
        now = time.monotonic()
        if now - last[1] < FRUSTUM_IMAGE_PERIOD_S:
            return True
        rgb = decode_jpeg(image.jpeg)
        if rgb is not None:  # an undecodable image is skipped, not retried
            self.mirror.set_camera_image(name, rgb)
        self._frustum_at[name] = (key, now)
        return False
