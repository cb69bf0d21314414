"""Typed episode events: one record that the store, the stream, the dashboard and metrics read.

An `Event` is the envelope (`episode_id`, dense `seq`, `t_wall`, `t_sim`, `kind`, and the
`schema_version` it was written with) around a typed payload, one pydantic model per kind
(harness.event_payloads). Emit with a payload model: ``log.emit(PlanPayload(...))``. Read by
narrowing the payload: ``isinstance(event.payload, PlanPayload)`` or ``match event.payload``,
or ``payloads(events, PlanPayload)``. The JSON shape is ``{"schema_version", "episode_id",
"seq", "t_wall", "t_sim", "kind", "payload": {...}}``; `parse_event` (= `Event.model_validate`)
loads it, upgrading records of an older schema (no `schema_version`: version 1).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, model_validator

from harness.event_legacy import UPGRADES
from harness.event_payloads import (
    PAYLOAD_MODELS,
    ActionEndPayload,
    ActionStartPayload,
    AlertPayload,
    BodyPose,
    EpisodeEndPayload,
    EpisodeStartPayload,
    EventPayload,
    FramePayload,
    GeomType,
    InterventionPayload,
    ManifestPayload,
    MemoryNotePayload,
    OperatorCommandPayload,
    PixelBox,
    PlannedSubgoal,
    PlanPayload,
    PromptChangePayload,
    ProposalPayload,
    ProposalRejectedPayload,
    Ray,
    SceneBody,
    SceneCamera,
    SceneDescriptionPayload,
    SceneGeom,
    ScenePosesPayload,
    SubgoalEndPayload,
    SubgoalStartPayload,
    TakeoverPayload,
    TargetEstimatePayload,
    VerdictPayload,
    VerdictSource,
    VLMCallPayload,
)

EVENT_SCHEMA_VERSION = 2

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
    "manifest",
    "takeover",
]
EVENT_KINDS: tuple[str, ...] = EventKind.__args__  # type: ignore[attr-defined]

P = TypeVar("P", bound=BaseModel)


class EventSchemaError(ValueError):
    """An event record this code cannot read (a newer schema, or an unknown kind)."""


def _upgrade(data: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(data)
    version = out.get("schema_version", 1)
    if not isinstance(version, int) or version < 1 or version > EVENT_SCHEMA_VERSION:
        raise EventSchemaError(f"event schema version {version!r} is not one of 1..{EVENT_SCHEMA_VERSION}")
    payload = out.get("payload")
    kind = out.get("kind")
    if isinstance(payload, Mapping) and isinstance(kind, str):
        if kind not in EVENT_KINDS:
            raise EventSchemaError(f"unknown event kind {kind!r}; valid: {', '.join(EVENT_KINDS)}")
        p: Mapping[str, Any] = payload
        for v in range(version, EVENT_SCHEMA_VERSION):
            p = UPGRADES[v](kind, p)
        out["payload"] = {"kind": kind, **p}  # a version-1 payload has no tag: the envelope's kind
    out["schema_version"] = EVENT_SCHEMA_VERSION
    return out


class Event(BaseModel):
    """One thing an episode did. `seq` is dense and starts at 0 for each episode."""

    model_config = ConfigDict(frozen=True)

    schema_version: int = EVENT_SCHEMA_VERSION
    episode_id: str
    seq: int
    t_wall: float
    t_sim: float
    kind: EventKind
    payload: EventPayload

    @model_validator(mode="before")
    @classmethod
    def _from_record(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            data = dict(data)
            if "kind" not in data and isinstance(data.get("payload"), BaseModel):
                data["kind"] = data["payload"].kind
            return _upgrade(data)
        return data

    @model_validator(mode="after")
    def _kinds_agree(self) -> Event:
        if self.payload.kind != self.kind:
            raise ValueError(f"event kind {self.kind!r} carries a {self.payload.kind!r} payload")
        return self

    def record(self) -> dict[str, Any]:
        """The JSON-ready record (what the wire and the store carry)."""
        return self.model_dump(mode="json")


def parse_event(record: Mapping[str, Any]) -> Event:
    """An event from its JSON record, of this or an older schema version. A record of a newer
    schema or an unknown kind raises `EventSchemaError`; an invalid payload, `ValidationError`."""
    return Event.model_validate(_upgrade(record))


def payloads(events: Iterable[Event], model: type[P]) -> list[P]:
    """The payloads of one kind, typed, in order."""
    return [e.payload for e in events if isinstance(e.payload, model)]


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

    def emit(self, payload: EventPayload) -> Event:
        with self._lock:
            event = Event(
                episode_id=self.episode_id,
                seq=len(self._events),
                t_wall=round(time.monotonic() - self._t0, 6),
                t_sim=round(self._sim_clock(), 6),
                kind=payload.kind,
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

    def payloads(self, model: type[P]) -> list[P]:
        return payloads(self.events, model)


__all__ = [
    "EVENT_KINDS", "EVENT_SCHEMA_VERSION", "PAYLOAD_MODELS", "ActionEndPayload", "ActionStartPayload",
    "AlertPayload", "BodyPose", "EpisodeEndPayload", "EpisodeStartPayload", "Event", "EventKind", "EventLog",
    "EventPayload", "EventSchemaError", "EventSink", "FramePayload", "GeomType", "InterventionPayload",
    "ManifestPayload", "MemoryNotePayload", "OperatorCommandPayload", "PixelBox", "PlanPayload", "PlannedSubgoal",
    "PromptChangePayload", "ProposalPayload", "ProposalRejectedPayload", "Ray", "SceneBody", "SceneCamera",
    "SceneDescriptionPayload", "SceneGeom", "ScenePosesPayload", "SubgoalEndPayload", "SubgoalStartPayload",
    "TakeoverPayload", "TargetEstimatePayload", "VLMCallPayload", "VerdictPayload", "VerdictSource", "parse_event", "payloads",
]
