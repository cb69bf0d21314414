"""One fork of a paired evaluation, run in the current process (the unit a local worker runs).

A `ForkJob` is an evaluation episode of another configuration that starts from a baseline
episode's snapshot at `cycle` instead of the beginning: the same task, condition and seed, the
backend of the specification (its memory, the oracle's included, restored from the snapshot).
Its record is the ordinary one (`make_record`) with `baseline` (the baseline's key), `cycle` and
`origin` (the baseline's episode id) added; a crash is a failure record, never raised.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from typing import Any

from harness.events import Event
from server.evaluation.episode import episode_config
from server.evaluation.paired_files import PairedFiles
from server.evaluation.records import KEPT_OUT_KINDS, crash_record, make_record
from server.evaluation.spec import EpisodeJob, EvalSpec


@dataclass(frozen=True)
class ForkJob(EpisodeJob):
    cycle: int = 1
    baseline: str = ""
    """The baseline episode's key (config/condition/task/seed)."""
    origin: str = ""
    """The baseline episode's id."""

    @property
    def key(self) -> str:
        return f"{self.config}/{self.condition}/{self.task}/{self.seed}@{self.cycle}"


def run_fork_job(payload: dict[str, Any], job_fields: dict[str, Any]) -> dict[str, Any]:
    """{"record", "events"} for one fork. `payload`: {"spec": the EvalSpec as JSON, "folder": the
    evaluation's folder, where the baseline's snapshots are}."""
    job = ForkJob(**job_fields)
    started = time.time()
    events: list[Event] = []
    try:
        from sim.env import TaskEnv
        from sim.fork import ForkStart
        from sim.tasks import get_task
        from sim.tasks.perturbed import perturbed_task

        spec = EvalSpec.model_validate(payload["spec"])
        blobs = PairedFiles(payload["folder"]).snapshots(job.baseline)
        if job.cycle not in blobs:
            raise ValueError(f"baseline {job.baseline} has no snapshot of cycle {job.cycle}")
        fork = ForkStart.from_blobs(job.origin, job.cycle, blobs)
        task = get_task(job.task)
        if task.libero is not None:
            task = perturbed_task(task, job.condition)
        with TaskEnv(task, seed=job.seed, clock=spec.clock or task.clock) as env:
            summary = env.run_episode(episode_config(spec, job), backend=spec.backend.build(env),
                                      sinks=[events.append], fork=fork)
        record = make_record(job, summary, events)
    except Exception as err:
        detail = "".join(traceback.format_exception_only(type(err), err)).strip()
        record = crash_record(job, detail[:1000])
    record.update(baseline=job.baseline, cycle=job.cycle, origin=job.origin)
    record["started_at"], record["ended_at"] = started, time.time()
    kept = [e.model_dump(mode="json") for e in events if e.kind not in KEPT_OUT_KINDS]
    return {"record": record, "events": kept}
