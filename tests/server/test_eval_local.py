"""The local pool never drops an episode: a worker process that dies is that episode's failure."""

from __future__ import annotations

import os
from dataclasses import asdict
from typing import Any

from server.evaluation.local import run_local
from server.evaluation.records import crash_record
from server.evaluation.spec import EpisodeJob, EvalSpec


def dies_on_seed_1(spec_json: dict[str, Any], job_fields: dict[str, Any]) -> dict[str, Any]:
    """A stand-in episode: seed 1 kills its worker process the way a crash in native code does."""
    job = EpisodeJob(**job_fields)
    if job.seed == 1:
        os._exit(3)
    record = crash_record(job, "not run")  # a record with every field, success set below
    record.update(success=True, failure=None, status="finished", taxonomy=None, outcome="success", crashed=False)
    return {"record": record, "events": []}


def test_a_dying_worker_becomes_a_crashed_failure_and_the_others_complete() -> None:
    spec = EvalSpec(targets=["turn_on_the_stove"], seeds=[0, 1, 2, 3])
    jobs, _ = spec.jobs()
    results: list[dict[str, Any]] = []
    run_local(spec.model_dump(mode="json"), jobs, results.append, workers=2, fn=dies_on_seed_1)
    by_seed = {r["record"]["seed"]: r["record"] for r in results}
    assert sorted(by_seed) == [0, 1, 2, 3], "every episode has a record"
    assert len(results) == 4, "each once"
    assert by_seed[1]["success"] is False and by_seed[1]["crashed"] and by_seed[1]["taxonomy"] == "crash"
    assert "worker process died" in by_seed[1]["failure_detail"]
    assert all(by_seed[s]["success"] for s in (0, 2, 3))
    assert {r["record"]["key"] for r in results} == {j.key for j in jobs}
    assert asdict(jobs[0])["config"] == "full"
