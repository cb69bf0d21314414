"""The job runner: queued episodes -> worker processes (spawn), within a concurrency limit.

Each worker's single outgoing queue is pumped by a thread into one service-side inbox; the
persister thread writes events and keyframes to the store and only then publishes them to the
event bus, so a reader that replays from the store and then follows the bus sees no gap.
Operator commands go straight down the worker's command pipe; the worker acknowledges each.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import queue
import signal
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

from server.bus import live_message
from server.endpoints import EndpointError, ModelEndpoint
from server.runner.persist import Persister
from server.runner.worker import run_worker
from server.store import EpisodeRow, Store

log = logging.getLogger("motormind.runner")
Publish = Callable[[str, list[dict[str, Any]]], None]


@dataclass
class Worker:
    episode_id: str
    job_id: str
    process: BaseProcess
    out: Connection
    cmd: Connection
    cmd_lock: threading.Lock = field(default_factory=threading.Lock)
    acks: queue.Queue[dict[str, Any]] = field(default_factory=queue.Queue)


def exit_reason(code: int | None) -> str:
    if code is None:
        return "worker process vanished"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = "unknown signal"
        return f"worker process killed by signal {-code} ({name})"
    return f"worker process exited with code {code} before reporting a result"


def episode_worker_spec(ep: EpisodeRow, spec: dict[str, Any], data_dir: str,
                        robot: dict[str, Any] | None = None) -> dict[str, Any]:
    """What the worker runs for `ep` of the job whose stored spec is `spec`: the job's perturb and
    ablations, or for an evaluation episode its variant's (its condition on a LIBERO task, its
    configuration's ablations and schedule); backend, clock and budgets are the job's. `robot`
    (the server's `--robot xarm:CONFIG`, {"kind": "xarm", "config": path}) runs it on the real arm."""
    config: dict[str, Any] = {"ablations": list(spec.get("ablations") or []), "budgets": spec.get("budgets") or {}}
    perturb = spec.get("perturb")
    if ep.variant is not None:
        from server.evaluation.stored import perturb_for

        perturb = perturb_for(ep.task, str(ep.variant["condition"]))
        config["ablations"] = list(ep.variant.get("ablations") or [])
        config["schedule"] = ep.variant.get("schedule") or "concurrent"
    if spec.get("schedule"):  # a fork's (server.fork): its origin's schedule unless it set one
        config["schedule"] = spec["schedule"]
    out = {"episode_id": ep.id, "task": ep.task, "seed": ep.seed, "clock": spec.get("clock"), "perturb": perturb,
           "backend": spec.get("backend") or {"name": "oracle"}, "data_dir": data_dir, "config": config,
           "record_frames_hz": spec.get("record_frames_hz"), "fork": spec.get("fork")}
    if robot is not None:
        out.update(robot=dict(robot), instruction=ep.instruction)
    return out


class JobRunner:
    def __init__(self, store: Store, publish: Publish, max_concurrency: int, frame_min_interval_s: float = 0.5,
                 data_dir: str = ".motormind", endpoints: Sequence[ModelEndpoint] = (),
                 robot: dict[str, Any] | None = None) -> None:
        self.store, self.data_dir = store, data_dir
        self.robot = robot  # None: the simulator; {"kind": "xarm", "config": path}: the real arm
        self.endpoints = {e.name: e for e in endpoints}
        self.max_concurrency = max_concurrency
        self._ctx = mp.get_context("spawn")
        self._workers: dict[str, Worker] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._closing = threading.Event()
        self._inbox: queue.Queue[tuple[str, str, Any]] = queue.Queue()
        self.persister = Persister(store, publish, self._inbox, frame_min_interval_s, self._closing, self._finished)
        self._threads: list[threading.Thread] = []

    # ---- lifecycle ----------------------------------------------------------------------
    def start(self) -> None:
        for target, name in ((self._schedule_loop, "runner-scheduler"), (self.persister.run, "runner-persister")):
            t = threading.Thread(target=target, name=name, daemon=True)
            t.start()
            self._threads.append(t)

    def shutdown(self, grace_s: float = 5.0) -> None:
        """Stop running episodes (marked interrupted), wait for their last events, end the threads."""
        self._closing.set()
        self._wake.set()
        workers = self.running_workers()
        for w in workers:
            self._send(w, "stop", "the server is shutting down")
        deadline = time.monotonic() + grace_s
        for w in workers:
            w.process.join(max(0.0, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join(2)
        deadline = time.monotonic() + 5
        while self.running_workers() and time.monotonic() < deadline:
            time.sleep(0.02)
        self.persister.stop()
        for t in self._threads:
            t.join(10)
        self.store.recover_after_restart()

    def wake(self) -> None:
        self._wake.set()

    def running_workers(self) -> list[Worker]:
        with self._lock:
            return list(self._workers.values())

    def worker(self, episode_id: str) -> Worker | None:
        with self._lock:
            return self._workers.get(episode_id)

    # ---- operator commands --------------------------------------------------------------
    def command(self, episode_id: str, kind: str, arg: str = "", timeout_s: float = 1.0) -> dict[str, Any] | None:
        """Send a command to a running episode; returns the worker's ack, or None if not running here."""
        w = self.worker(episode_id)
        if w is None:
            return None
        return self._send(w, kind, arg, timeout_s)

    def _send(self, w: Worker, kind: str, arg: str, timeout_s: float = 1.0) -> dict[str, Any]:
        with w.cmd_lock:
            while not w.acks.empty():
                w.acks.get_nowait()
            try:
                w.cmd.send((kind, arg, time.time()))
            except (BrokenPipeError, OSError):
                return {"command": kind, "ok": False, "error": "the worker is gone"}
            try:
                return w.acks.get(timeout=timeout_s)
            except queue.Empty:
                return {"command": kind, "ok": False, "error": f"no acknowledgement within {timeout_s} s"}

    # ---- threads ------------------------------------------------------------------------
    def _schedule_loop(self) -> None:
        while not self._closing.is_set():
            self._wake.wait(0.5)
            self._wake.clear()
            if self._closing.is_set():
                return
            with self._lock:
                free = self.max_concurrency - len(self._workers)
            if free <= 0:
                continue
            try:
                queued = self.store.next_queued(free)
            except Exception:
                log.exception("reading the queue failed")
                continue
            for ep in queued:
                if self._closing.is_set():
                    return
                try:
                    self._launch(ep)
                except Exception as err:
                    log.exception("starting a worker for episode %s failed", ep.id)
                    with self._lock:
                        self._workers.pop(ep.id, None)
                    self.store.finish_episode(ep.id, "failed", None, "worker_start_failed", f"{type(err).__name__}: {err}")
                    self.store.refresh_job(ep.job_id)

    def _endpoint(self, backend: dict[str, Any]) -> dict[str, Any] | None:
        """The configured endpoint an openai job named, resolved now (its key read from its source)."""
        if backend.get("name") != "openai":
            return None
        endpoint = self.endpoints.get(str(backend.get("endpoint")))
        if endpoint is None:
            raise EndpointError(f"endpoint {backend.get('endpoint')!r} is not configured on this server")
        wanted = [m for m in [backend.get("model"), *(backend.get("role_models") or {}).values()] if m]
        refused = [m for m in wanted if m not in endpoint.models]
        if refused:
            raise EndpointError(f"model {refused[0]!r} is not allowed on endpoint {endpoint.name!r}")
        return endpoint.resolved()

    def _launch(self, ep: EpisodeRow) -> None:
        job = self.store.get_job(ep.job_id)
        worker_spec = episode_worker_spec(ep, dict(job.spec if job else {}), self.data_dir, self.robot)
        if worker_spec.get("fork"):  # the origin's snapshots (and answers, for a reproduction), from the store
            from server.runner.fork_data import worker_fork

            worker_spec["fork"] = worker_fork(self.store, worker_spec["fork"], worker_spec["backend"])
        endpoint = self._endpoint(worker_spec["backend"])
        if endpoint is not None:
            worker_spec["endpoint"] = endpoint  # URL and key, from the configuration; never stored
        out_r, out_w = self._ctx.Pipe(duplex=False)
        cmd_r, cmd_w = self._ctx.Pipe(duplex=False)
        proc = self._ctx.Process(target=run_worker, args=(worker_spec, out_w, cmd_r), name=f"episode-{ep.id}",
                                 daemon=True)
        self.store.mark_running(ep.id, None)
        proc.start()
        out_w.close()
        cmd_r.close()
        w = Worker(ep.id, ep.job_id, proc, out_r, cmd_w)
        with self._lock:
            self._workers[ep.id] = w
        self.store.mark_running(ep.id, proc.pid)
        self.store.refresh_job(ep.job_id)
        # a job that records frames at N Hz (sim time) keeps every frame its worker sends
        self.persister.episode_started(ep.id, ep.job_id, keep_all_frames=bool(worker_spec.get("record_frames_hz")))
        threading.Thread(target=self._pump, args=(w,), name=f"pump-{ep.id}", daemon=True).start()

    def _pump(self, w: Worker) -> None:
        while True:
            try:
                kind, data = w.out.recv()
            except (EOFError, OSError):
                break
            except Exception:  # a torn message from a killed worker
                break
            if kind == "ack":
                w.acks.put(data)
            elif kind == "live":  # the dashboard's stream: never stored, so straight to the bus (latest wins there)
                self.persister.publish(w.episode_id, [live_message(data)])
            else:
                self._inbox.put((w.episode_id, kind, data))
        w.process.join(10)
        if self.robot is not None and w.process.exitcode != 0:  # the dead-man rule: a human looks first
            from server.runner.needs_clear import NeedsClear

            NeedsClear(self.data_dir).mark(f"the episode's worker died ({exit_reason(w.process.exitcode)})",
                                           w.episode_id)
        self._inbox.put((w.episode_id, "exit", {"code": w.process.exitcode, "reason": exit_reason(w.process.exitcode)}))
        w.out.close()

    def _finished(self, episode_id: str) -> None:
        with self._lock:
            w = self._workers.pop(episode_id, None)
        if w is not None:
            with contextlib.suppress(OSError):
                w.cmd.close()
        self._wake.set()
