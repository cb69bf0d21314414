"""Evaluation episodes as Ray tasks: one task per episode, each with its own simulation.

The same contract as the local pool (`server.evaluation.local.run_local`): every job is run by
`run_job` (plain data in and out), `on_result` gets each result in the calling process in
completion order, and a task that fails (its worker died, an exception escaped `run_job`) is
recorded as a crashed episode with its reason, never dropped.

`address="local"` starts a Ray of its own on this machine (no dashboard, no usage stats) and
shuts it down at the end; any other address connects to a running cluster and leaves it running.
Ray is an optional extra, imported only here and only when called.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from server.evaluation.episode import run_job
from server.evaluation.local import OnResult
from server.evaluation.records import crash_record
from server.evaluation.spec import EpisodeJob

LOCAL_OBJECT_STORE_BYTES = 256 * 1024 * 1024
RAY_MISSING = "Ray is an optional extra: pip install 'motormind[ray]' (make setup installs it)"


def worker_env(environ: dict[str, str] | None = None) -> dict[str, str]:
    """The caller's environment variables a worker needs: MOTORMIND_* and MUJOCO_GL."""
    env = os.environ if environ is None else environ
    return {k: v for k, v in env.items() if k.startswith("MOTORMIND_") or k == "MUJOCO_GL"}


def _import_ray() -> Any:
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        import ray
    except ImportError as err:
        raise RuntimeError(RAY_MISSING) from err
    return ray


def start(address: str, workers: int) -> tuple[Any, bool, bool]:
    """Ray, initialised for `address`; whether this call started a Ray of its own (and so shuts it
    down), and whether it initialised the connection (so the workers' environment is the job's)."""
    ray = _import_ray()
    if ray.is_initialized():  # a caller (a test, the service) already holds a Ray: use it, leave it be
        return ray, False, False
    # The environment as the job's runtime env: the workers Ray starts ahead of the first task have it.
    runtime_env = {"env_vars": worker_env()}
    if address == "local":
        # Results are small (a record and the kept events): a small object store keeps the
        # local Ray from reserving a third of the machine's memory in /dev/shm.
        ray.init(num_cpus=workers, include_dashboard=False, logging_level=logging.WARNING, log_to_driver=False,
                 object_store_memory=LOCAL_OBJECT_STORE_BYTES, runtime_env=runtime_env)
        return ray, True, True
    ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False, runtime_env=runtime_env)
    return ray, False, True


def _failure(ray: Any, err: BaseException) -> str:
    """A short reason for a task that failed, for the crash record."""
    if isinstance(err, ray.exceptions.WorkerCrashedError | ray.exceptions.NodeDiedError):
        return f"the Ray worker died: {err}"[:1000]
    if isinstance(err, ray.exceptions.RayTaskError):
        cause = getattr(err, "cause", None)
        return f"the Ray task failed: {type(cause).__name__ if cause else 'error'}: {cause or err}"[:1000]
    return f"the Ray task failed: {type(err).__name__}: {err}"[:1000]


def run_ray(spec_json: dict[str, Any], jobs: Sequence[EpisodeJob], on_result: OnResult, address: str,
            workers: int = 2) -> None:
    """Run `jobs` as Ray tasks, at most `workers` in flight (one CPU each); `on_result` gets each
    result in completion order. `address`: "local" for a Ray of its own, else a cluster's address."""
    if workers < 1:
        raise ValueError("workers must be at least 1")
    ray, owned, connected_here = start(address, workers)
    try:
        stream(ray, episode_task(ray, env_per_task=not connected_here), spec_json, jobs, on_result, workers)
    finally:
        if owned:
            ray.shutdown()


def episode_task(ray: Any, env_per_task: bool) -> Any:
    """`run_job` as a Ray remote function: one CPU, never retried (a retried episode would run twice
    on a flaky node and hide its crash). `env_per_task`: the workers' environment comes with each
    task (for a Ray the caller initialised without it)."""
    options: dict[str, Any] = {"num_cpus": 1, "max_retries": 0}
    if env_per_task:
        options["runtime_env"] = {"env_vars": worker_env()}
    return ray.remote(**options)(run_job)


def stream(ray: Any, task: Any, spec_json: dict[str, Any], jobs: Sequence[EpisodeJob], on_result: OnResult,
           workers: int) -> None:
    """Submit `task` (a Ray remote function with run_job's signature) for each job, at most
    `workers` in flight, and hand each result to `on_result` as it finishes; a failed task
    becomes the job's crash record."""
    spec_ref = ray.put(spec_json)
    pending = list(reversed(jobs))
    in_flight: dict[Any, EpisodeJob] = {}
    try:
        while pending or in_flight:
            while pending and len(in_flight) < workers:
                job = pending.pop()
                in_flight[task.remote(spec_ref, asdict(job))] = job
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                job = in_flight.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as err:
                    result = {"record": crash_record(job, _failure(ray, err)), "events": []}
                on_result(result)
    except BaseException:
        # Interrupted (Ctrl-C, a failing on_result): on a cluster that outlives us, stop what we started.
        for ref in in_flight:
            ray.cancel(ref, force=True)
        raise
