"""`ServiceControl`: the `web.control_protocol.Control` the dashboard is handed, implemented over the
`Service` (store reads, job submission, operator commands, live subscriptions).

A live subscription also gets the dashboard's own stream (`live` bus messages: small frames and
poses, see docs/streaming.md) and keeps it on while it lasts (`StreamDemand`); each stream
message is parsed once (`web.live.parse_live`) and that object is shared by every view."""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import logging
from collections.abc import Callable
from typing import Any

from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from harness.actions import parse_action
from harness.errors import ActionValidationError
from server import catalog, wire
from server.dashboard.stream_demand import StreamDemand
from server.errors import Conflict, NotFound
from server.schemas import ForkIn, JobCreate
from server.service import BadField, Service

log = logging.getLogger("motormind.dashboard")


class ServiceControl:
    """`web.control_protocol.Control` over the service: store reads, job submission, operator commands and
    a live subscription (stored events, then the event bus) delivered from the app's event loop."""

    def __init__(self, svc: Service, loop: asyncio.AbstractEventLoop) -> None:
        self.svc, self.loop = svc, loop
        self.demand = StreamDemand(svc)

    def _error(self, err: Exception) -> Exception:
        from web.control_protocol import ControlError

        if isinstance(err, ValidationError):
            return ControlError("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors()))
        return ControlError(str(err))

    def tasks(self) -> list[dict[str, Any]]:
        return catalog.tasks(None)

    def backends(self) -> list[str]:
        return [str(b["name"]) for b in catalog.backends()]

    def endpoints(self) -> list[dict[str, Any]]:
        return [e.public() for e in self.svc.settings.endpoints]

    def episodes(self, limit: int = 50) -> list[dict[str, Any]]:
        return [self.svc.episode_out(r).model_dump(mode="json") for r in self.svc.store.latest_episodes(limit)]

    def episode(self, episode_id: str) -> dict[str, Any] | None:
        row = self.svc.store.get_episode(episode_id)
        return None if row is None else self.svc.episode_out(row).model_dump(mode="json")

    def events(self, episode_id: str, since: int = 0, limit: int = 1000) -> list[dict[str, Any]]:
        return [e.record() for e in self.svc.store.events(episode_id, since, limit)]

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
        if out.get("message"):
            return str(out["message"])
        return f"delivered to {episode_id} in {out['latency_ms']} ms"

    def stop(self, episode_id: str) -> str:
        return self._command(episode_id, "stop", "operator stop (dashboard)")

    def estop(self, episode_id: str) -> str:
        return self._command(episode_id, "estop", "")

    def prompt(self, episode_id: str, text: str) -> str:
        return self._command(episode_id, "prompt", text.strip()[:2000])

    def take_over(self, episode_id: str) -> str:
        self._command(episode_id, "takeover", "")
        return "the harness pauses at its next action boundary; then the arm is yours"

    def jog(self, episode_id: str, action: dict[str, Any]) -> str:
        try:
            parsed = parse_action(action)
        except ActionValidationError as err:
            raise self._error(err) from None
        return self._command(episode_id, "jog", json.dumps(parsed.model_dump(mode="json")))

    def hand_back(self, episode_id: str) -> str:
        self._command(episode_id, "handback", "")
        return "the harness has the arm again"

    def fork(self, episode_id: str, cycle: int, backend: dict[str, Any] | None, ablations: list[str] | None) -> str:
        try:
            body = ForkIn.model_validate({"cycle": cycle, "backend": backend, "ablations": ablations})
            return self.svc.fork(episode_id, body).episode_id
        except (ValidationError, BadField, Conflict, NotFound) as err:
            raise self._error(err) from None

    def mark_outcome(self, episode_id: str, success: bool) -> str:
        try:
            self.svc.set_outcome(episode_id, success)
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
        sub = self.svc.bus.subscribe(episode_id, live=True)  # before reading the store: nothing falls between
        watching = False
        try:
            next_seq = since
            while True:
                rows = await run_in_threadpool(self.svc.store.events, episode_id, next_seq, 1000)
                for r in rows:
                    deliver({"type": "event", "event": r.record()})
                    next_seq = r.seq + 1
                if len(rows) < 1000:
                    break
            row = await run_in_threadpool(self.svc.store.get_episode, episode_id)
            if row is None or row.status in wire.TERMINAL:
                if row is not None:
                    deliver({"type": "status", "status": row.status, "success": row.success, "failure": row.failure,
                             "failure_detail": row.failure_detail})
                return
            self.demand.watch(episode_id)
            watching = True
            while True:
                for msg in await sub.take():
                    if msg["type"] == "live":
                        live = _parsed(msg)
                        if live is not None:
                            deliver({"type": "live", "live": live})
                        continue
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
            if watching:
                self.demand.unwatch(episode_id)
            self.svc.bus.unsubscribe(sub)


def _parsed(msg: dict[str, Any]) -> Any:
    """The typed stream message of bus message `msg`, parsed by its first reader and kept in it
    for the others (the loop's thread is the only one that touches it); None if malformed."""
    if "parsed" not in msg:
        from web.live import parse_live

        try:
            msg["parsed"] = parse_live(msg["data"])
        except ValueError as err:
            log.warning("dropping a live message: %s", err)
            msg["parsed"] = None
    return msg["parsed"]

