"""WebSocket /ws/episodes/{id}?since=SEQ: replay from the store, then follow the bus live.

Subscribing happens before the replay and the persister publishes an event only after storing
it, so replay + live covers every event; duplicates are dropped by `seq`. Frames coalesce per
client; a client whose event queue overflows is closed with code 1013 and a reason naming the
`since` to resume from. Missing/bad token or a foreign Origin: close 1008.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import re

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from starlette.concurrency import run_in_threadpool

from server import wire
from server.auth import websocket_role
from server.bus import Subscriber
from server.errors import UnreadableEvent
from server.schemas import ID_PATTERN, MAX_SEED
from server.service import Service

router = APIRouter()
REPLAY_PAGE = 500
SINCE = re.compile(r"[0-9]{1,10}", re.ASCII)  # ASCII digits only: str.isdigit() and int() accept "١٢"


@router.websocket("/ws/episodes/{episode_id}")
async def episode_stream(ws: WebSocket, episode_id: str) -> None:
    svc: Service = ws.app.state.service
    await ws.accept()
    role, why = websocket_role(ws, svc.settings)
    if role is None:
        await ws.close(1008, why)
        return
    raw_since = ws.query_params.get("since", "0")
    if not re.fullmatch(ID_PATTERN, episode_id) or not SINCE.fullmatch(raw_since) or int(raw_since) > MAX_SEED:
        await ws.close(1008, "bad episode id or since (a non-negative integer)")
        return
    if await run_in_threadpool(svc.store.get_episode, episode_id) is None:
        await ws.close(1008, f"no episode {episode_id}")
        return
    sub = svc.bus.subscribe(episode_id)
    stream = _Stream(ws, svc, sub, episode_id, int(raw_since))
    try:
        await stream.run()
    finally:
        svc.bus.unsubscribe(sub)


class _Stream:
    def __init__(self, ws: WebSocket, svc: Service, sub: Subscriber, episode_id: str, since: int) -> None:
        self.ws, self.svc, self.sub, self.episode_id, self.next_seq = ws, svc, sub, episode_id, since

    async def run(self) -> None:
        sender = asyncio.create_task(self._send_all())
        receiver = asyncio.create_task(self._drain_client())
        overflow = asyncio.create_task(self.sub.overflowed.wait())
        done, pending = await asyncio.wait({sender, receiver, overflow}, return_when=asyncio.FIRST_COMPLETED)
        for task in pending:
            task.cancel()
        for task in pending:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        if self.sub.closed_reason is not None:
            reason = f"{self.sub.closed_reason}; reconnect with since={self.next_seq}"
            await self._close(1013, reason)
        elif sender in done and isinstance(sender.exception(), UnreadableEvent):
            await self._close(1011, f"stored event {self.next_seq} cannot be read by this server version")
        elif sender in done and sender.exception() is None:
            await self._close(1000, "episode ended")

    async def _close(self, code: int, reason: str) -> None:
        with contextlib.suppress(Exception):
            await asyncio.wait_for(self.ws.close(code, reason[:120]), 5)

    async def _drain_client(self) -> None:
        with contextlib.suppress(WebSocketDisconnect):
            while True:
                msg = await self.ws.receive()
                if msg["type"] == "websocket.disconnect":
                    return

    async def _replay(self) -> None:
        while True:
            try:
                rows = await run_in_threadpool(self.svc.store.events, self.episode_id, self.next_seq, REPLAY_PAGE)
            except UnreadableEvent as err:  # send what precedes the unreadable row, then end with the error
                if err.seq > self.next_seq:
                    for r in await run_in_threadpool(self.svc.store.events, self.episode_id, self.next_seq,
                                                     err.seq - self.next_seq):
                        await self.ws.send_text(json.dumps({"type": "event", "event": r.record()}))
                        self.next_seq = r.seq + 1
                raise
            for r in rows:
                await self.ws.send_text(json.dumps({"type": "event", "event": r.record()}))
                self.next_seq = r.seq + 1
            if len(rows) < REPLAY_PAGE:
                return

    async def _send_all(self) -> None:
        await self._replay()
        row = await run_in_threadpool(self.svc.store.get_episode, self.episode_id)
        if row is not None and row.status in wire.TERMINAL:
            await self._replay()
            msg = wire.status_message(self.episode_id, row.status, row.success, row.failure, row.failure_detail)
            await self.ws.send_text(msg["text"])
            return
        while True:
            for msg in await self.sub.take():
                if msg["type"] == "event":
                    if msg["seq"] > self.next_seq:
                        await self._replay()  # fill a gap from the store (not expected; cheap insurance)
                    if msg["seq"] < self.next_seq:
                        continue
                    self.next_seq = msg["seq"] + 1
                await self.ws.send_text(msg["text"])
                if msg["type"] == "status" and msg["status"] in wire.TERMINAL:
                    return
