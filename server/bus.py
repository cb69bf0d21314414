"""The in-process event bus: fan-out of episode messages to WebSocket and dashboard subscribers.

Publishing never blocks and costs O(1) per subscriber: a subscriber keeps a bounded queue of
non-frame messages and only the latest frame per camera (frames coalesce). A subscriber whose
queue overflows is marked closed with a reason; the others are unaffected.

Live messages (`live_message`: the dashboard's own stream of small frames and poses from the
worker, never stored) go only to subscribers that asked for them (`subscribe(..., live=True)`),
one slot per key ("frame:<camera>", "poses"): the latest wins, so a subscriber that takes slowly
gets fewer frames, never a backlog, and they never count towards its overflow. The bus keeps an
episode's latest live message per key until its terminal status, so a viewer who arrives while
the scene stands still (the stream renders nothing new then) still gets its picture at once.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import deque
from typing import Any

from harness.status import TERMINAL_STATUSES

Message = dict[str, Any]


class Overflow(Exception):
    """The subscriber fell too far behind and was dropped."""


def live_message(data: dict[str, Any]) -> Message:
    """A worker's ``("live", data)`` as a bus message (stamped with the service's receipt time,
    `t_service`, so the dashboard can tell the pipe's share of a frame's latency)."""
    kind = data.get("kind")
    if kind not in ("frame", "poses"):
        raise ValueError(f"a live message is a frame or poses, not {kind!r}")
    key = f"frame:{data['camera']}" if kind == "frame" else "poses"
    return {"type": "live", "key": key, "data": {**data, "t_service": time.time()}}


class Subscriber:
    def __init__(self, episode_id: str, max_pending: int, live: bool = False) -> None:
        self.episode_id = episode_id
        self.max_pending = max_pending
        self.live = live
        self.messages: deque[Message] = deque()
        self.frames: dict[str, Message] = {}
        self.lives: dict[str, Message] = {}
        self.closed_reason: str | None = None
        self.coalesced = 0
        self._ready = asyncio.Event()
        self.overflowed = asyncio.Event()

    def offer(self, msg: Message) -> None:
        if self.closed_reason is not None:
            return
        kind = msg.get("type")
        if kind == "live":
            if not self.live:
                return
            if msg["key"] in self.lives:
                self.coalesced += 1
            self.lives[msg["key"]] = msg
        elif kind == "frame":
            if msg["camera"] in self.frames:
                self.coalesced += 1
            self.frames[msg["camera"]] = msg
        elif len(self.messages) >= self.max_pending:
            self.closed_reason = f"client fell too far behind ({len(self.messages)} undelivered events)"
            self.messages.clear()
            self.frames.clear()
            self.lives.clear()
            self.overflowed.set()
        else:
            self.messages.append(msg)
        self._ready.set()

    async def take(self) -> list[Message]:
        """Wait for messages; returns pending events (in order), then the latest frame per camera,
        then the latest live message per key."""
        while not self.messages and not self.frames and not self.lives and self.closed_reason is None:
            self._ready.clear()
            await self._ready.wait()
        if self.closed_reason is not None:
            raise Overflow(self.closed_reason)
        out = list(self.messages)
        self.messages.clear()
        out.extend(self.frames.values())
        self.frames.clear()
        out.extend(self.lives.values())
        self.lives.clear()
        return out


class EventBus:
    def __init__(self, max_pending: int = 2000) -> None:
        self.max_pending = max_pending
        self._subs: dict[str, set[Subscriber]] = {}
        self._latest_live: dict[str, dict[str, Message]] = {}
        self._loop: asyncio.AbstractEventLoop | None = None

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop

    def subscribe(self, episode_id: str, live: bool = False) -> Subscriber:
        """A subscriber of `episode_id`; `live`: also the dashboard stream, starting with the latest
        live message per key the bus holds for it (call on the loop)."""
        sub = Subscriber(episode_id, self.max_pending, live)
        self._subs.setdefault(episode_id, set()).add(sub)
        if live:
            for msg in self._latest_live.get(episode_id, {}).values():
                sub.offer(msg)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        subs = self._subs.get(sub.episode_id)
        if subs is not None:
            subs.discard(sub)
            if not subs:
                del self._subs[sub.episode_id]

    def subscribers(self, episode_id: str) -> int:
        return len(self._subs.get(episode_id, ()))

    def publish(self, episode_id: str, messages: list[Message]) -> None:
        """Deliver on the loop's thread (call from the loop)."""
        for msg in messages:
            kind = msg.get("type")
            if kind == "live":
                self._latest_live.setdefault(episode_id, {})[msg["key"]] = msg
            elif kind == "status" and msg.get("status") in TERMINAL_STATUSES:
                self._latest_live.pop(episode_id, None)
        for sub in list(self._subs.get(episode_id, ())):
            for msg in messages:
                sub.offer(msg)

    def publish_threadsafe(self, episode_id: str, messages: list[Message]) -> None:
        """Deliver from any thread; dropped if no loop is bound (nobody can be listening)."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
            loop.call_soon_threadsafe(self.publish, episode_id, messages)
