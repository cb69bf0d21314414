"""Run one evaluation episode in the current process: the unit a local worker or a Ray task runs.

Input and output are plain data (they cross a spawn or a Ray boundary): the specification as
JSON, the job's fields, and back the record and the kept events as JSON. A crash of the
episode is returned as a failure record with its reason, never raised.
"""

from __future__ import annotations

import time
import traceback
from typing import Any

from harness.events import Event
from server.evaluation.records import KEPT_OUT_KINDS, crash_record, make_record
from server.evaluation.spec import EpisodeJob, EvalSpec


def episode_config(spec: EvalSpec, job: EpisodeJob) -> Any:
    from harness.config import EpisodeConfig

    config = spec.config(job.config)
    fields: dict[str, Any] = {"ablations": frozenset(config.ablations), "schedule": config.schedule}
    if spec.budgets is not None:
        fields["budgets"] = spec.budgets.model_dump(exclude_unset=True)
    return EpisodeConfig.model_validate(fields)


def run_job(spec_json: dict[str, Any], job_fields: dict[str, Any], snapshots: bool = False) -> dict[str, Any]:
    """{"record": ..., "events": [event JSON...]} for one episode of the evaluation; with
    `snapshots` also "snapshots": [[cycle, encoded snapshot], ...], one per executor cycle."""
    job = EpisodeJob(**job_fields)
    started = time.time()
    events: list[Event] = []
    blobs: list[tuple[int, bytes]] = []
    try:
        from sim.env import TaskEnv
        from sim.tasks import get_task
        from sim.tasks.perturbed import perturbed_task

        spec = EvalSpec.model_validate(spec_json)
        task = get_task(job.task)
        if task.libero is not None:
            task = perturbed_task(task, job.condition)
        with TaskEnv(task, seed=job.seed, clock=spec.clock or task.clock) as env:
            sink = None
            if snapshots:
                from sim.episode_snapshot import EpisodeSnapshot, encode

                def sink(snap: EpisodeSnapshot) -> None:
                    blobs.append((snap.cycle, encode(snap)))
            summary = env.run_episode(episode_config(spec, job), backend=spec.backend.build(env),
                                      sinks=[events.append], snapshots=sink)
        record = make_record(job, summary, events)
    except Exception as err:
        detail = "".join(traceback.format_exception_only(type(err), err)).strip()
        record = crash_record(job, detail[:1000])
    record["started_at"], record["ended_at"] = started, time.time()
    kept = [e.model_dump(mode="json") for e in events if e.kind not in KEPT_OUT_KINDS]
    return {"record": record, "events": kept, **({"snapshots": blobs} if snapshots else {})}


def run_job_with_snapshots(spec_json: dict[str, Any], job_fields: dict[str, Any]) -> dict[str, Any]:
    """`run_job` with a snapshot per executor cycle (a paired evaluation's baseline)."""
    return run_job(spec_json, job_fields, snapshots=True)
