"""The persister thread: worker messages -> store (events, keyframes, cycle snapshots, results) -> event bus."""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

from pydantic import ValidationError

from harness.events import Event, EventSchemaError, parse_event
from server import wire
from server.store import Store

log = logging.getLogger("motormind.runner")
Publish = Callable[[str, list[dict[str, Any]]], None]
_QUIT = ("", "quit", None)


class Persister:
    def __init__(self, store: Store, publish: Publish, inbox: queue.Queue[tuple[str, str, Any]],
                 frame_min_interval_s: float, closing: threading.Event, on_exit: Callable[[str], None]) -> None:
        self.store, self.publish, self.inbox = store, publish, inbox
        self.frame_min_interval_s = frame_min_interval_s
        self.closing, self.on_exit = closing, on_exit
        self._last_frame: dict[tuple[str, str], float] = {}
        self._jobs: dict[str, str] = {}
        self._keep_all: set[str] = set()  # episodes recording frames (`record_frames_hz`): no throttle

    def episode_started(self, episode_id: str, job_id: str, keep_all_frames: bool = False) -> None:
        """`keep_all_frames`: store every frame of this episode (its worker already sends them at
        the job's `record_frames_hz`) instead of one per `frame_min_interval_s` and camera."""
        self._jobs[episode_id] = job_id
        if keep_all_frames:
            self._keep_all.add(episode_id)
        self.inbox.put((episode_id, "started", None))

    def stop(self) -> None:
        self.inbox.put(_QUIT)

    def run(self) -> None:
        while True:
            batch = [self.inbox.get()]
            while len(batch) < 500:
                try:
                    batch.append(self.inbox.get_nowait())
                except queue.Empty:
                    break
            quit_now = _QUIT in batch
            try:
                self._handle([m for m in batch if m != _QUIT])
            except Exception:
                log.exception("persisting worker messages failed")
            if quit_now:
                return

    def _handle(self, batch: list[tuple[str, str, Any]]) -> None:
        events: list[Event] = []
        out: dict[str, list[dict[str, Any]]] = {}

        def flush() -> None:
            if events:
                self.store.add_events(events)
                events.clear()
            for ep_id, msgs in out.items():
                if msgs:
                    self.publish(ep_id, list(msgs))
            out.clear()

        for ep_id, kind, data in batch:
            if kind == "event":
                try:
                    event = parse_event(data)
                except (ValidationError, EventSchemaError) as err:  # one bad record costs itself, not the batch
                    log.error("dropping an unreadable event from %s (seq %s): %s", ep_id, data.get("seq"), err)
                    continue
                events.append(event)
                out.setdefault(ep_id, []).append(wire.event_message(event))
            elif kind == "frame":
                self._frame(ep_id, data)
                out.setdefault(ep_id, []).append(wire.frame_message(ep_id, data))
            elif kind == "snapshot":  # a cycle snapshot (`sim.episode_snapshot`): stored, never published
                self.store.add_snapshot(ep_id, int(data["cycle"]), int(data["seq"]), float(data["t_sim"]), data["data"])
            elif kind == "started":
                out.setdefault(ep_id, []).append(wire.status_message(ep_id, "running"))
            else:
                flush()
                self._end(ep_id, kind, data)

        flush()

    def _frame(self, ep_id: str, data: dict[str, Any]) -> None:
        key = (ep_id, data["camera"])
        last = self._last_frame.get(key)
        if ep_id not in self._keep_all:
            if last is not None and data["t_wall"] - last < self.frame_min_interval_s:
                return
            self._last_frame[key] = data["t_wall"]
        self.store.add_frame(ep_id, data["seq"], data["camera"], float(data["t_sim"]), data["jpeg"])

    def _end(self, ep_id: str, kind: str, data: dict[str, Any]) -> None:
        if kind == "done":
            status, failure = data.get("status", "finished"), data.get("failure")
            detail = str(data.get("failure_detail") or "")
            if self.closing.is_set() and status != "finished":
                status, failure, detail = "interrupted", "server_shutdown", "the server shut down during the episode"
            success = data.get("success")  # None: no predicate (a real robot), the operator marks it
            job_id = self.store.finish_episode(ep_id, status, None if success is None else bool(success), failure,
                                               detail, data)
        elif kind == "error":
            job_id = self.store.finish_episode(ep_id, "failed", None, data["failure"], data["detail"])
        elif kind == "exit":
            job_id = self.store.finish_episode(ep_id, "failed", None, "worker_crashed", data["reason"])
            for key in [k for k in self._last_frame if k[0] == ep_id]:
                del self._last_frame[key]
            self._jobs.pop(ep_id, None)
            self._keep_all.discard(ep_id)
            self.on_exit(ep_id)
        else:
            log.warning("unknown worker message %r for %s", kind, ep_id)
            return
        if job_id is not None:
            self.store.refresh_job(job_id)
            ep = self.store.get_episode(ep_id)
            if ep is not None:
                self.publish(ep_id, [wire.status_message(ep_id, ep.status, ep.success, ep.failure,
                                                         ep.failure_detail)])
