"""The in-process event bus: fan-out of episode messages to WebSocket subscribers.

Publishing never blocks and costs O(1) per subscriber: a subscriber keeps a bounded queue of
non-frame messages and only the latest frame per camera (frames coalesce). A subscriber whose
queue overflows is marked closed with a reason; the others are unaffected.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections import deque
from typing import Any

Message = dict[str, Any]


class Overflow(Exception):
    """The subscriber fell too far behind and was dropped."""


class Subscriber:
    def __init__(self, episode_id: str, max_pending: int) -> None:
        self.episode_id = episode_id
        self.max_pending = max_pending
        self.messages: deque[Message] = deque()
        self.frames: dict[str, Message] = {}
        self.closed_reason: str | None = None
        self.coalesced = 0
        self._ready = asyncio.Event()
        self.overflowed = asyncio.Event()

    def offer(self, msg: Message) -> None:
        if self.closed_reason is not None:
            return
        if msg.get("type") == "frame":
            if msg["camera"] in self.frames:
                self.coalesced += 1
            self.frames[msg["camera"]] = msg
        elif len(self.messages) >= self.max_pending:
            self.closed_reason = f"client fell too far behind ({len(self.messages)} undelivered events)"
            self.messages.clear()
            self.frames.clear()
            self.overflowed.set()
        else:
            self.messages.append(msg)
        self._ready.set()

    async def take(self) -> list[Message]:
        """Wait for messages; returns pending events (in order) then the latest frame per camera."""
        while not self.messages and not self.frames and self.closed_reason is None:
            self._ready.clear()
            await self._ready.wait()
        if self.closed_reason is not None:
            raise Overflow(self.closed_reason)
        out = list(self.messages)
        self.messages.clear()
        out.extend(self.frames.values())
        self.frames.clear()
        return out


class EventBus:
    def __init__(self, max_pending: int = 2000) -> None:
        self.max_pending = max_pending
        self._subs: dict[str, set[Subscriber]] = {}
        self._loop: asyncio.AbstractEventLoop | None = None

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop

    def subscribe(self, episode_id: str) -> Subscriber:
        sub = Subscriber(episode_id, self.max_pending)
        self._subs.setdefault(episode_id, set()).add(sub)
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
