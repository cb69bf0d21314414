"""A REST evaluation: its episodes' variants, and its records and summary rebuilt from the store.

The service runs an evaluation as one job whose episodes each carry their variant (which
configuration, condition and suite of the specification they are). Its records are made from
the stored rows and event logs with the CLI's own `make_record`, and its summary with the CLI's
`summarize`, so the object `GET /evaluations/{id}` returns is the one `motormind eval` writes to
summary.json for the same episodes.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from harness.events import Event
from harness.status import FAILURE_REASONS, TERMINAL_STATUSES
from server.evaluation.records import KEPT_OUT_KINDS, make_record
from server.evaluation.spec import Configuration, EpisodeJob, EvalSpec
from server.evaluation.summary import summarize
from server.store import EpisodeRow, JobRow, Store

EVALUATION_KEY = "evaluation"
"""The key of a job's stored spec that makes it an evaluation (its value: the EvalSpec as JSON)."""


def is_evaluation(job: JobRow) -> bool:
    return isinstance(job.spec, dict) and isinstance(job.spec.get(EVALUATION_KEY), dict)


def variant(job: EpisodeJob, config: Configuration) -> dict[str, Any]:
    """What an episode row stores of its place in the evaluation (`EpisodeRow.variant`)."""
    return {"config": job.config, "condition": job.condition, "suite": job.suite, "key": job.key,
            "ablations": sorted(config.ablations), "schedule": config.schedule}


def episode_job(row: EpisodeRow) -> EpisodeJob:
    v = row.variant or {}
    return EpisodeJob(str(v["config"]), str(v["condition"]), row.task, str(v["suite"]), int(row.seed))


def row_summary(row: EpisodeRow) -> dict[str, Any]:
    """The episode summary `make_record` reads: the worker's summary where there is one, with the
    row's end (status, failure, success) over it: an episode that ended without a summary (a
    crashed worker, a server restart, a cancelled job) is a failure with its reason, and an
    operator's outcome counts as the row holds it. A failure the harness does not name (the
    service's `worker_crashed`, `worker_start_failed`) is the CLI's crash, `worker_error`."""
    summary = dict(row.summary or {})
    failure = row.failure
    detail = row.failure_detail or ""
    if failure is not None and failure not in FAILURE_REASONS:
        detail = f"{failure}: {detail}" if detail else failure
        failure = "worker_error"
    summary.setdefault("episode_id", row.id)
    summary.setdefault("instruction", row.instruction)
    summary.update(success=bool(row.success), status=row.status, failure=failure, failure_detail=detail)
    return summary


def stored_record(row: EpisodeRow, events: Sequence[Event]) -> dict[str, Any]:
    """The record of an ended evaluation episode, as the CLI makes it, plus its start and end."""
    summary = row_summary(row)
    record = make_record(episode_job(row), summary, events, operator_outcome=bool(summary.get("operator_outcome")))
    record["started_at"], record["ended_at"] = row.started_at, row.ended_at
    return record


class RecordCache:
    """Records of ended episodes, so a summary is not rebuilt from every event log on each read.

    An ended episode changes only when an operator marks its outcome, so a record is keyed by the
    episode and what can change about it."""

    def __init__(self, max_entries: int = 50_000) -> None:
        self._max = max_entries
        self._lock = threading.Lock()
        self._records: dict[str, tuple[tuple[Any, ...], dict[str, Any]]] = {}

    @staticmethod
    def fingerprint(row: EpisodeRow) -> tuple[Any, ...]:
        outcome = (row.summary or {}).get("operator_outcome")
        return (row.status, row.success, row.failure, row.ended_at, row.last_seq, repr(outcome))

    def get(self, row: EpisodeRow, make: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        key = self.fingerprint(row)
        with self._lock:
            hit = self._records.get(row.id)
        if hit is not None and hit[0] == key:
            return dict(hit[1])
        record = make()
        with self._lock:
            if len(self._records) >= self._max:
                self._records.pop(next(iter(self._records)))
            self._records[row.id] = (key, record)
        return dict(record)


def job_fields(spec: EvalSpec) -> dict[str, Any]:
    """An evaluation job's `JobRow.spec`: the specification, and the fields the runner and the job
    listing read (backend, clock, the budgets the request set, the tasks and seeds)."""
    return {EVALUATION_KEY: spec.model_dump(mode="json"), "skipped": [], "tasks": spec.task_ids(),
            "seeds": list(spec.seeds), "backend": spec.backend.model_dump(mode="json"), "clock": spec.clock,
            # only the budgets the request set: an unset wall_clock_s leaves the task's own in force
            "budgets": spec.budgets.model_dump(mode="json", exclude_unset=True) if spec.budgets else None,
            "ablations": [], "perturb": None}


def perturb_for(task_id: str, condition: str) -> str | None:
    """The condition an episode runs under, as the CLI runs it: any condition of a LIBERO task
    (`base` included); None for another task (its `base` is the task as registered)."""
    from sim.tasks import get_task

    return condition if get_task(task_id).libero is not None else None


def eval_spec(job: JobRow) -> EvalSpec:
    return EvalSpec.model_validate(job.spec[EVALUATION_KEY])


def records(rows: Sequence[EpisodeRow], read_events: Callable[[str], Sequence[Event]],
            cache: RecordCache | None = None) -> list[dict[str, Any]]:
    """The records of the ended episodes among `rows` (the latest attempt of each); episodes not
    yet ended are not records."""
    out = []
    for row in rows:
        if row.variant is None or row.status not in TERMINAL_STATUSES:
            continue

        def make(row: EpisodeRow = row) -> dict[str, Any]:
            return stored_record(row, read_events(row.id))

        out.append(cache.get(row, make) if cache is not None else make())
    return sorted(out, key=lambda r: r["key"])


def summary(job: JobRow, rows: Sequence[EpisodeRow], read_events: Callable[[str], Sequence[Event]],
            cache: RecordCache | None = None) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(the summary, the records) of an evaluation job from its episodes' latest attempts."""
    recs = records(rows, read_events, cache)
    skipped: list[Mapping[str, str]] = list(job.spec.get("skipped") or [])
    return summarize(eval_spec(job), recs, skipped, expected=len(rows)), recs


def read_events_from(store: Store) -> Callable[[str], list[Event]]:
    """The event reader for `records`: the stored log without the 3D mirror's stream (the kinds
    an evaluation folder does not keep either)."""
    return lambda episode_id: store.all_events(episode_id, KEPT_OUT_KINDS)
