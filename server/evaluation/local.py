"""The local worker pool: evaluation episodes in spawned processes, results as they finish.

A worker process that dies (a crash in MuJoCo or a driver) breaks the pool for every episode in
flight; those are run again one by one in a pool of their own, and the one that breaks its own
pool again is recorded as a crashed episode (a failure with its reason), never dropped.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict
from typing import Any

from server.evaluation.episode import run_job
from server.evaluation.records import crash_record
from server.evaluation.spec import EpisodeJob

OnResult = Callable[[dict[str, Any]], None]
"""Called in the calling process with each finished episode's {"record", "events"}."""


WORKER_THREADS = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""One math-library thread per episode worker (as Ray sets for its workers): with a thread per
core in every worker, two workers on two cores oversubscribe them (measured: 8 episodes in one
worker took 51-83 s with the default threads, 32 s with one). A value the user set is kept."""


@contextlib.contextmanager
def worker_environment() -> Iterator[None]:
    """The environment spawned workers inherit: `WORKER_THREADS` unless already set."""
    added = {k: v for k, v in WORKER_THREADS.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def _pool(workers: int) -> ProcessPoolExecutor:
    # spawn, not fork: forking a process that runs simulator, monitor and server threads can copy
    # a held lock into the child and deadlock it.
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


def run_local(spec_json: dict[str, Any], jobs: Sequence[EpisodeJob], on_result: OnResult, workers: int = 2,
              fn: Callable[[dict[str, Any], dict[str, Any]], dict[str, Any]] = run_job) -> None:
    """Run `jobs` in `workers` processes; `on_result` gets each result in completion order.
    `fn` is the episode function (`run_job`; a test may pass another module-level function)."""
    if workers < 1:
        raise ValueError("workers must be at least 1")
    with worker_environment():
        _run(spec_json, jobs, on_result, workers, fn)


def _run(spec_json: dict[str, Any], jobs: Sequence[EpisodeJob], on_result: OnResult, workers: int,
         fn: Callable[[dict[str, Any], dict[str, Any]], dict[str, Any]]) -> None:
    broken: list[EpisodeJob] = []
    with _pool(workers) as pool:
        futures: dict[Future[dict[str, Any]], EpisodeJob] = {
            pool.submit(fn, spec_json, asdict(job)): job for job in jobs}
        try:
            for fut in as_completed(futures):
                try:
                    result = fut.result()
                except BrokenProcessPool:
                    broken.append(futures[fut])
                    continue
                on_result(result)
        except BaseException:  # Ctrl-C or a failing on_result: drop what has not started, then re-raise
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    for job in broken:
        with _pool(1) as solo:
            try:
                result = solo.submit(fn, spec_json, asdict(job)).result()
            except BrokenProcessPool as err:
                result = {"record": crash_record(job, f"the worker process died: {err}"), "events": []}
        on_result(result)
