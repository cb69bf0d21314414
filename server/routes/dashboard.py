"""/dashboard/: the viser dashboard through the service (HTTP and WebSocket, same tokens), the
`Control` the dashboard is handed, and POST /episodes/{id}/outcome.

viser listens on 127.0.0.1 only. `GET /dashboard/?token=T` checks the token, sets the
`motormind_token` cookie (HttpOnly, SameSite=Strict) and redirects to `/dashboard/` without it;
later requests and the page's own WebSocket (`/dashboard`, subprotocol `viser-v<version>` kept)
authorise with the cookie. The proxy tells viser the client's role in headers it signs with a
secret shared in-process. No valid token: 401 (HTTP) or close 1008 (WebSocket).
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import logging
from collections.abc import AsyncIterator, Callable
from typing import Annotated, Any
from urllib.parse import urlencode

import httpx
import websockets
import websockets.asyncio.client
from fastapi import APIRouter, Depends, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse, Response, StreamingResponse
from pydantic import BaseModel, ConfigDict, ValidationError
from sqlalchemy import select
from starlette.background import BackgroundTask
from starlette.concurrency import run_in_threadpool

from server import catalog, wire
from server.auth import COOKIE, Role, operator, role_for, websocket_role
from server.errors import Conflict, NotFound
from server.routes.deps import CONFLICT, ERRORS, NOT_FOUND, EpisodeId, service
from server.schemas import JobCreate
from server.service import BadField, Service
from server.store import EpisodeRow

log = logging.getLogger("motormind.dashboard")
router = APIRouter()
Svc = Annotated[Service, Depends(service)]
UNAUTHORISED = ("<!doctype html><title>MotorMind dashboard</title><h1>401: token needed</h1>"
                "<p>Open <code>/dashboard/?token=YOUR_TOKEN</code> with the operator or viewer token.</p>")


# ---- the control the dashboard is handed ----------------------------------------------------
class ServiceControl:
    """`web.control.Control` over the service: store reads, job submission, operator commands and
    a live subscription (stored events, then the event bus) delivered from the app's event loop."""

    def __init__(self, svc: Service, loop: asyncio.AbstractEventLoop) -> None:
        self.svc, self.loop = svc, loop

    def _error(self, err: Exception) -> Exception:
        from web.control import ControlError

        if isinstance(err, ValidationError):
            return ControlError("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors()))
        return ControlError(str(err))

    def tasks(self) -> list[dict[str, Any]]:
        return catalog.tasks(None)

    def backends(self) -> list[str]:
        return [str(b["name"]) for b in catalog.backends()]

    def episodes(self, limit: int = 50) -> list[dict[str, Any]]:
        with self.svc.store.session() as s:
            rows = list(s.scalars(select(EpisodeRow).order_by(EpisodeRow.created_at.desc(), EpisodeRow.job_id.desc(),
                                                              EpisodeRow.idx.desc()).limit(limit)))
        return [self.svc.episode_out(r).model_dump(mode="json") for r in rows]

    def episode(self, episode_id: str) -> dict[str, Any] | None:
        row = self.svc.store.get_episode(episode_id)
        return None if row is None else self.svc.episode_out(row).model_dump(mode="json")

    def events(self, episode_id: str, since: int = 0, limit: int = 1000) -> list[dict[str, Any]]:
        return [_event(r) for r in self.svc.store.events(episode_id, since, limit)]

    def frame(self, episode_id: str, seq: int, camera: str) -> bytes | None:
        row = self.svc.store.frame(episode_id, seq, camera)
        return None if row is None else bytes(row.jpeg)

    def launch(self, task: str, seed: int, backend: dict[str, Any], clock: str, ablations: list[str]) -> str:
        try:
            body = JobCreate.model_validate({"tasks": [task], "seeds": [seed], "backend": backend, "clock": clock,
                                             "ablations": ablations})
            job, _ = self.svc.submit(body, None)
        except (ValidationError, BadField, Conflict) as err:
            raise self._error(err) from None
        return job.episode_ids[0]

    def _command(self, episode_id: str, kind: str, arg: str) -> str:
        try:
            out = self.svc.command(episode_id, kind, arg)
        except (NotFound, Conflict) as err:
            raise self._error(err) from None
        if not out["delivered"]:
            raise self._error(RuntimeError(out.get("error") or "not delivered"))
        return f"delivered to {episode_id} in {out['latency_ms']} ms"

    def stop(self, episode_id: str) -> str:
        return self._command(episode_id, "stop", "operator stop (dashboard)")

    def estop(self, episode_id: str) -> str:
        return self._command(episode_id, "estop", "")

    def prompt(self, episode_id: str, text: str) -> str:
        return self._command(episode_id, "prompt", text.strip()[:2000])

    def mark_outcome(self, episode_id: str, success: bool) -> str:
        try:
            set_outcome(self.svc, episode_id, success)
        except (NotFound, Conflict) as err:
            raise self._error(err) from None
        return f"episode {episode_id} marked {'success' if success else 'failure'}"

    def subscribe(self, episode_id: str, since: int, on_message: Callable[[dict[str, Any]], None]) -> Callable[[], None]:
        future = asyncio.run_coroutine_threadsafe(self._follow(episode_id, since, on_message), self.loop)

        def unsubscribe() -> None:
            with contextlib.suppress(RuntimeError):
                self.loop.call_soon_threadsafe(future.cancel)
        return unsubscribe

    async def _follow(self, episode_id: str, since: int, deliver: Callable[[dict[str, Any]], None]) -> None:
        sub = self.svc.bus.subscribe(episode_id)  # before reading the store: nothing falls between
        try:
            next_seq = since
            while True:
                rows = await run_in_threadpool(self.svc.store.events, episode_id, next_seq, 1000)
                for r in rows:
                    deliver({"type": "event", "event": _event(r)})
                    next_seq = r.seq + 1
                if len(rows) < 1000:
                    break
            row = await run_in_threadpool(self.svc.store.get_episode, episode_id)
            if row is None or row.status in wire.TERMINAL:
                if row is not None:
                    deliver({"type": "status", "status": row.status, "success": row.success, "failure": row.failure,
                             "failure_detail": row.failure_detail})
                return
            while True:
                for msg in await sub.take():
                    if msg["type"] == "event" and msg["seq"] < next_seq:
                        continue
                    body = json.loads(msg["text"])
                    if msg["type"] == "event":
                        next_seq = msg["seq"] + 1
                    elif msg["type"] == "frame":
                        body["jpeg"] = base64.b64decode(body.pop("jpeg_b64"))
                    deliver(body)
                    if msg["type"] == "status" and msg["status"] in wire.TERMINAL:
                        return
        except asyncio.CancelledError:
            pass
        except Exception:
            log.exception("dashboard subscription to %s failed", episode_id)
        finally:
            self.svc.bus.unsubscribe(sub)


def _event(r: Any) -> dict[str, Any]:
    return {"episode_id": r.episode_id, "seq": r.seq, "t_wall": r.t_wall, "t_sim": r.t_sim, "kind": r.kind,
            "payload": r.payload}


def set_outcome(svc: Service, episode_id: str, success: bool) -> None:
    with svc.store.session() as s, s.begin():
        row = s.get(EpisodeRow, episode_id)
        if row is None:
            raise NotFound(f"no episode {episode_id!r}")
        if row.status not in wire.TERMINAL:
            raise Conflict(f"episode {episode_id} is {row.status}; mark the outcome once it has ended")
        row.success = success
        row.summary = {**(row.summary or {}), "outcome_source": "operator"}


def start_for(svc: Service, loop: asyncio.AbstractEventLoop) -> Any:
    """Start the dashboard beside the API (None when the web package is missing)."""
    try:
        from web.dashboard import start_dashboard
    except ImportError as err:
        log.warning("dashboard not started: %s", err)
        return None
    dash = start_dashboard(ServiceControl(svc, loop), port=svc.settings.dashboard_port)
    log.info("dashboard (viser) on 127.0.0.1:%d, served at /dashboard/", dash.port)
    return dash


# ---- REST: the operator's outcome ---------------------------------------------------------------
class OutcomeIn(BaseModel):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{"success": True}]})
    success: bool


@router.post("/episodes/{episode_id}/outcome", tags=["episodes"], responses={**ERRORS, **NOT_FOUND, **CONFLICT})
def mark_outcome(svc: Svc, _: Annotated[Role, Depends(operator)], episode_id: EpisodeId,
                 body: OutcomeIn) -> dict[str, Any]:
    """Record an operator's judgement of an ended episode (a real robot has no success predicate)."""
    set_outcome(svc, episode_id, body.success)
    return {"episode_id": episode_id, "success": body.success, "source": "operator"}


# ---- the proxy --------------------------------------------------------------------------------
@router.get("/dashboard", include_in_schema=False)
def dashboard_root(request: Request) -> RedirectResponse:
    query = f"?{request.url.query}" if request.url.query else ""
    return RedirectResponse(f"/dashboard/{query}", 307)


@router.get("/dashboard/{path:path}", include_in_schema=False)
async def dashboard_page(request: Request, path: str) -> Response:
    settings = request.app.state.settings
    token = request.query_params.get("token")
    if token is not None:
        if role_for(settings, token) is None:
            return HTMLResponse(UNAUTHORISED, 401)
        rest = urlencode([(k, v) for k, v in request.query_params.multi_items() if k != "token"])
        response = RedirectResponse(f"/dashboard/{path}" + (f"?{rest}" if rest else ""), 303)
        response.set_cookie(COOKIE, token, httponly=True, samesite="strict", path="/")
        return response
    if role_for(settings, request.cookies.get(COOKIE)) is None:
        return HTMLResponse(UNAUTHORISED, 401)
    dash = getattr(request.app.state, "dashboard", None)
    if dash is None:
        return HTMLResponse("<h1>503: the dashboard is not running on this server</h1>", 503)
    client = httpx.AsyncClient(timeout=30)
    upstream = await client.send(client.build_request(
        "GET", f"http://127.0.0.1:{dash.port}/{path}",
        headers={"Accept-Encoding": request.headers.get("accept-encoding", "identity")}), stream=True)

    async def body() -> AsyncIterator[bytes]:
        async for chunk in upstream.aiter_raw():
            yield chunk

    async def close() -> None:
        await upstream.aclose()
        await client.aclose()

    headers = {k: v for k, v in upstream.headers.items() if k.lower() in ("content-type", "content-encoding",
                                                                         "content-length")}
    headers["Cache-Control"] = "no-store"
    return StreamingResponse(body(), upstream.status_code, headers, background=BackgroundTask(close))


@router.websocket("/dashboard")
@router.websocket("/dashboard/")
async def dashboard_socket(ws: WebSocket) -> None:
    svc: Service = ws.app.state.service
    dash = getattr(ws.app.state, "dashboard", None)
    role, why = websocket_role(ws, svc.settings)
    offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]
    if role is None or dash is None:
        await ws.accept()
        await ws.close(1008, why or "the dashboard is not running")
        return
    from web.dashboard import ROLE_HEADER, SECRET_HEADER

    try:
        upstream = await websockets.asyncio.client.connect(
            f"ws://127.0.0.1:{dash.port}/", subprotocols=offered or None,  # type: ignore[arg-type]
            additional_headers={ROLE_HEADER: role, SECRET_HEADER: dash.secret}, max_size=None, compression=None,
            open_timeout=10)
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
                if isinstance(data, bytes):
                    await ws.send_bytes(data)
                else:
                    await ws.send_text(data)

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
