"""The reverse proxy to viser (which listens on 127.0.0.1 only): HTTP pages streamed through, and
the page's WebSocket bridged both ways with viser's subprotocol kept. The proxy tells viser the
client's role in headers it signs with a secret shared in-process. Authorisation is the caller's
job (`server/routes/dashboard.py`).

A slow browser must get fewer camera frames, not a backlog: the bridge reads from viser only as
fast as the browser takes (it awaits each send), and holds at most `UPSTREAM_QUEUE` messages
from viser meanwhile (websockets' default is 16, each a window of viser updates that may carry
several images), so the backpressure reaches viser soon, whose per-client buffer then keeps
only the newest update of each panel. `STATS` counts what went to browsers and how long the
sends took (bench/stream.py prints it)."""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass, field

import httpx
import websockets
import websockets.asyncio.client
from fastapi import WebSocket, WebSocketDisconnect
from fastapi.responses import StreamingResponse
from starlette.background import BackgroundTask

PASSED_HEADERS = ("content-type", "content-encoding", "content-length")
UPSTREAM_QUEUE = 2


@dataclass
class ProxyStats:
    """Messages and bytes the bridges passed to browsers, and the seconds spent sending them (a
    send that waits for a slow browser counts its wait)."""

    messages: int = 0
    bytes: int = 0
    send_s: float = 0.0
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def add(self, size: int, seconds: float) -> None:
        with self._lock:
            self.messages += 1
            self.bytes += size
            self.send_s += seconds

    def snapshot(self) -> dict[str, float]:
        with self._lock:
            return {"messages": self.messages, "bytes": self.bytes, "send_s": self.send_s}


STATS = ProxyStats()  # this process's bridges, all of them


async def forward_page(port: int, path: str, accept_encoding: str, secret: str) -> StreamingResponse:
    """GET `path` from viser on `port` and stream it back (never cached); `secret` is the proxy's
    header that viser's port requires of every request."""
    from web.dashboard import SECRET_HEADER

    client = httpx.AsyncClient(timeout=30)
    upstream = await client.send(client.build_request(
        "GET", f"http://127.0.0.1:{port}/{path}", headers={"Accept-Encoding": accept_encoding, SECRET_HEADER: secret}),
        stream=True)

    async def body() -> AsyncIterator[bytes]:
        async for chunk in upstream.aiter_raw():
            yield chunk

    async def close() -> None:
        await upstream.aclose()
        await client.aclose()

    headers = {k: v for k, v in upstream.headers.items() if k.lower() in PASSED_HEADERS}
    headers["Cache-Control"] = "no-store"
    return StreamingResponse(body(), upstream.status_code, headers, background=BackgroundTask(close))


async def bridge_socket(ws: WebSocket, port: int, role: str, secret: str) -> None:
    """Connect to viser's WebSocket as `role`, accept `ws` with the subprotocol viser chose, and
    pass messages both ways until either side closes; the close code is passed on."""
    from web.dashboard import ROLE_HEADER, SECRET_HEADER

    offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]
    try:
        upstream = await websockets.asyncio.client.connect(
            f"ws://127.0.0.1:{port}/", subprotocols=offered or None,  # type: ignore[arg-type]
            additional_headers={ROLE_HEADER: role, SECRET_HEADER: secret}, max_size=None, compression=None,
            open_timeout=10, max_queue=UPSTREAM_QUEUE)
    except Exception as err:
        await ws.accept()
        await ws.close(1011, f"dashboard unreachable: {type(err).__name__}")
        return
    await ws.accept(subprotocol=upstream.subprotocol)

    async def to_viser() -> None:
        with contextlib.suppress(WebSocketDisconnect, websockets.ConnectionClosed):
            while True:
                msg = await ws.receive()
                if msg["type"] == "websocket.disconnect":
                    return
                data = msg.get("bytes")
                await upstream.send(data if data is not None else msg.get("text") or "")

    async def to_browser() -> None:
        with contextlib.suppress(websockets.ConnectionClosed):
            async for data in upstream:
                t0 = time.perf_counter()
                if isinstance(data, bytes):
                    await ws.send_bytes(data)
                else:
                    await ws.send_text(data)
                STATS.add(len(data), time.perf_counter() - t0)

    tasks = [asyncio.create_task(to_viser()), asyncio.create_task(to_browser())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        code, reason = upstream.close_code or 1000, upstream.close_reason or ""
        await upstream.close()
        with contextlib.suppress(Exception):
            await ws.close(code if code not in (1005, 1006) else 1000, reason[:120])
