"""One stored episode run in a worker process of its own, outside the service's scheduler
(`motormind fork`): the same worker, the same persister, the same rows as a service job, without
a server. The episode must already be marked running (no scheduler may start it too).
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import threading
from collections.abc import Callable
from typing import Any

from server.runner.persist import Persister
from server.runner.pool import exit_reason
from server.runner.worker import run_worker
from server.store import Store

OnEvent = Callable[[dict[str, Any]], None]


def run_one(store: Store, episode_id: str, job_id: str, worker_spec: dict[str, Any],
            on_event: OnEvent | None = None) -> dict[str, Any] | None:
    """Run the episode; returns the worker's summary (None when it failed: the row says why).
    `on_event` sees each event record as it arrives. Ctrl-C stops the episode at its next boundary
    and waits for its end."""
    inbox: queue.Queue[tuple[str, str, Any]] = queue.Queue()
    ended = threading.Event()
    persister = Persister(store, lambda _ep, _msgs: None, inbox, 0.5, threading.Event(), lambda _ep: ended.set())
    thread = threading.Thread(target=persister.run, name="fork-persister", daemon=True)
    thread.start()
    ctx = mp.get_context("spawn")
    out_r, out_w = ctx.Pipe(duplex=False)
    cmd_r, cmd_w = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=run_worker, args=(worker_spec, out_w, cmd_r), name=f"episode-{episode_id}", daemon=True)
    proc.start()
    out_w.close()
    cmd_r.close()
    persister.episode_started(episode_id, job_id)
    summary: dict[str, Any] | None = None
    try:
        while True:
            try:
                kind, data = out_r.recv()
            except KeyboardInterrupt:
                cmd_w.send(("stop", "interrupted (Ctrl-C)", 0.0))
                continue
            except (EOFError, OSError):
                break
            if kind == "ack" or kind == "live":
                continue
            if kind == "event" and on_event is not None:
                on_event(data)
            if kind == "done":
                summary = data
            inbox.put((episode_id, kind, data))
    finally:
        proc.join(30)
        inbox.put((episode_id, "exit", {"code": proc.exitcode, "reason": exit_reason(proc.exitcode)}))
        ended.wait(30)
        persister.stop()
        thread.join(30)
        cmd_w.close()
        out_r.close()
    store.refresh_job(job_id)
    return summary
