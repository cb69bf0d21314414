"""Typed episode events: one record that the store, the stream, the dashboard and metrics read."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict

EventKind = Literal[
    "episode_start",
    "plan",
    "subgoal_start",
    "subgoal_end",
    "proposal",
    "proposal_rejected",
    "action_start",
    "action_end",
    "alert",
    "verdict",
    "memory_note",
    "frame",
    "prompt_change",
    "operator_command",
    "vlm_call",
    "scene_description",
    "scene_poses",
    "target_estimate",
    "intervention",
    "episode_end",
]
EVENT_KINDS: tuple[str, ...] = EventKind.__args__  # type: ignore[attr-defined]


class Event(BaseModel):
    """One thing an episode did. `seq` is dense and starts at 0 for each episode."""

    model_config = ConfigDict(frozen=True)

    episode_id: str
    seq: int
    t_wall: float
    t_sim: float
    kind: EventKind
    payload: dict[str, Any]


EventSink = Callable[[Event], None]


class EventLog:
    """Assigns sequence numbers and fans events out to sinks; safe to call from any thread."""

    def __init__(self, episode_id: str, clock: Callable[[], float], sinks: list[EventSink] | None = None) -> None:
        self.episode_id = episode_id
        self._sim_clock = clock
        self._sinks: list[EventSink] = list(sinks or [])
        self._events: list[Event] = []
        self._lock = threading.Lock()
        self._t0 = time.monotonic()
        self._closed = False

    def close(self) -> None:
        """No further events: late background answers after the episode's end are not part of it."""
        with self._lock:
            self._closed = True

    @property
    def closed(self) -> bool:
        with self._lock:
            return self._closed

    def add_sink(self, sink: EventSink) -> None:
        with self._lock:
            self._sinks.append(sink)

    def emit(self, kind: EventKind, **payload: Any) -> Event:
        with self._lock:
            event = Event(
                episode_id=self.episode_id,
                seq=len(self._events),
                t_wall=round(time.monotonic() - self._t0, 6),
                t_sim=round(self._sim_clock(), 6),
                kind=kind,
                payload=payload,
            )
            if self._closed:  # after episode_end nothing more is recorded or sent
                return event
            self._events.append(event)
            sinks = list(self._sinks)
        for sink in sinks:
            sink(event)
        return event

    @property
    def events(self) -> list[Event]:
        with self._lock:
            return list(self._events)

    def of_kind(self, kind: EventKind) -> list[Event]:
        return [e for e in self.events if e.kind == kind]
