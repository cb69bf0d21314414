"""Replay of a stored episode: its whole record, a cursor in time, the keyframes under it, and
"fork from here" (a new episode from the episode's cycle snapshot at the cursor).

Seeking forward folds the next events into the state; seeking back rebuilds it from the start
(thousands of typed events, parsed once on loading, fold in milliseconds). Camera images are the stored keyframes: the newest
kept frame at or before the cursor (not every frame event has one).
"""

from __future__ import annotations

import bisect
from typing import Any

from pydantic import ValidationError

from harness.events import Event, EventSchemaError, FramePayload, ProposalPayload, parse_event
from web.control_protocol import Control, ControlError
from web.state import EpisodeState

PAGE = 2000
MAX_EVENTS = 500_000
FRAME_TRIES = 25


class Timeline:
    def __init__(self, control: Control, episode_id: str) -> None:
        self.control, self.episode_id = control, episode_id
        self.events: list[Event] = []
        self.unreadable = 0  # stored records this dashboard cannot read (e.g. a newer event schema)
        since = 0
        while len(self.events) < MAX_EVENTS:
            page = control.events(episode_id, since, PAGE)
            for record in page:
                try:
                    self.events.append(parse_event(record))
                except (ValidationError, EventSchemaError):
                    self.unreadable += 1
            if len(page) < PAGE:
                break
            since = int(page[-1]["seq"]) + 1
        self.times = [e.t_wall for e in self.events]
        self.duration = self.times[-1] if self.times else 0.0
        self.frames: dict[str, list[int]] = {}
        for e in self.events:
            if isinstance(e.payload, FramePayload):
                self.frames.setdefault(e.payload.camera, []).append(e.seq)
        self._jpegs: dict[tuple[str, int], bytes | None] = {}
        self.state = EpisodeState()
        self.cursor = 0
        self.t = -1.0

    def seek(self, t: float) -> EpisodeState:
        """The state with every event at or before `t` (seconds from the episode's start)."""
        t = max(0.0, min(t, self.duration))
        end = bisect.bisect_right(self.times, t)
        if end < self.cursor:
            self.state, self.cursor = EpisodeState(), 0
        for e in self.events[self.cursor:end]:
            self.state.apply(e)
        self.cursor, self.t = end, t
        if not self.state.episode_id:
            self.state.episode_id = self.episode_id
        return self.state

    def fork_cycle(self) -> int | None:
        """The executor cycle "fork from here" starts at: the first cycle proposed after the cursor
        (the fork starts from the state the episode was in as that cycle began, and decides it
        anew), else the last one; None for an episode without executor cycles."""
        cycles = [(i, e.payload.cycle) for i, e in enumerate(self.events) if isinstance(e.payload, ProposalPayload)]
        if not cycles:
            return None
        upcoming = [c for i, c in cycles if i >= self.cursor]  # events[:cursor] are at or before the cursor
        return upcoming[0] if upcoming else cycles[-1][1]

    def frame(self, camera: str) -> tuple[int, bytes] | None:
        """The newest stored keyframe of `camera` at or before the cursor."""
        seqs = self.frames.get(camera, [])
        latest = self.state.frames.get(camera)
        if latest is None:
            return None
        i = bisect.bisect_right(seqs, latest) - 1
        tries = 0
        while i >= 0 and tries < FRAME_TRIES:
            key = (camera, seqs[i])
            if key not in self._jpegs:
                tries += 1
                self._jpegs[key] = self.control.frame(self.episode_id, seqs[i], camera)
            jpeg = self._jpegs[key]
            if jpeg is not None:
                return seqs[i], jpeg
            i -= 1
        return None


def fork_from_cursor(timeline: Timeline, backend: dict[str, Any] | None,
                     ablations: list[str] | None) -> tuple[str, int]:
    """"Fork from here": a new episode from the replayed episode's snapshot at the cursor's cycle
    (`Timeline.fork_cycle`); returns its id and the cycle."""
    cycle = timeline.fork_cycle()
    if cycle is None:
        raise ControlError("this episode has no executor cycle to fork from")
    return timeline.control.fork(timeline.episode_id, cycle, backend, ablations), cycle

