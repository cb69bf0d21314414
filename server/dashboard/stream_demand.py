"""StreamDemand: keeps an episode's dashboard stream on while at least one dashboard view follows
it live, and off otherwise.

The worker's `LiveStream` renders only under a lease (`StreamSettings.lease_s`, 3 s): while an
episode has watchers, this renews it every `RENEW_S` with a `stream` command down the worker's
command pipe; when the last watcher leaves it sends "off". A lease rather than an on/off switch
so that nothing is left rendering for nobody: a lost "off", a crashed dashboard or a view that
vanished without unsubscribing costs at most one lease. The renewal also starts the stream of an
episode that was still queued when its viewer arrived (no worker yet: the command finds none and
the next renewal tries again). One stream per episode however many views watch it: the frames are
shared, never rendered per viewer.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging

from starlette.concurrency import run_in_threadpool

from server.service import Service

log = logging.getLogger("motormind.dashboard")
RENEW_S = 1.0
STREAM_OFF = "off"  # server.runner.live_link.STREAM_OFF


class StreamDemand:
    """Watcher counts per episode and their lease renewals; every method runs on the app's loop."""

    def __init__(self, svc: Service, settings_json: str = "") -> None:
        self.svc = svc
        self.settings_json = settings_json  # sim.live_stream.StreamSettings as JSON ("": its defaults)
        self._watchers: dict[str, int] = {}
        self._renewals: dict[str, asyncio.Task[None]] = {}
        self._offs: set[asyncio.Task[None]] = set()  # "off" commands in flight (held so they are not collected)
        self.sent = 0  # stream commands the workers acknowledged

    def watchers(self, episode_id: str) -> int:
        return self._watchers.get(episode_id, 0)

    def watch(self, episode_id: str) -> None:
        self._watchers[episode_id] = self._watchers.get(episode_id, 0) + 1
        if episode_id not in self._renewals:
            self._renewals[episode_id] = asyncio.get_running_loop().create_task(self._renew(episode_id))

    def unwatch(self, episode_id: str) -> None:
        left = self._watchers.get(episode_id, 0) - 1
        if left > 0:
            self._watchers[episode_id] = left
            return
        self._watchers.pop(episode_id, None)
        task = self._renewals.pop(episode_id, None)
        if task is not None:
            task.cancel()
            off = asyncio.get_running_loop().create_task(self._send(episode_id, STREAM_OFF))
            self._offs.add(off)
            off.add_done_callback(self._offs.discard)

    async def _renew(self, episode_id: str) -> None:
        with contextlib.suppress(asyncio.CancelledError):
            while True:
                await self._send(episode_id, self.settings_json)
                await asyncio.sleep(RENEW_S)

    async def _send(self, episode_id: str, arg: str) -> None:
        try:
            ack = await run_in_threadpool(self.svc.runner.command, episode_id, "stream", arg)
        except Exception:  # a renewal must never take the subscription down
            log.exception("stream command to %s failed", episode_id)
            return
        if ack is not None and ack.get("ok"):
            self.sent += 1
        elif ack is not None:
            log.debug("stream command to %s not applied: %s", episode_id, ack.get("error"))
