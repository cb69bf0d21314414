"""Evaluation episodes as Ray tasks (`run_ray`) against the local worker pool (`run_local`).

The done-when of `motormind eval --ray`: a Ray run and a local run of the same specification
give the same per-episode outcomes. Runs against a local Ray (two CPUs); skipped only where the
optional extra is not installed.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import pytest

from server.backend_spec import BackendSpec
from server.evaluation.local import run_local
from server.evaluation.ray_pool import RAY_MISSING, run_ray, stream, worker_env
from server.evaluation.spec import EpisodeJob, EvalSpec

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
ray = pytest.importorskip("ray", reason=RAY_MISSING)

# A short oracle task (about 7 s of episode on a CPU), two seeds: two episodes, one per worker.
SPEC = EvalSpec(targets=["put_ketchup_in_basket"], seeds=[0, 1],
                backend=BackendSpec(name="oracle"))


def outcomes(results: list[dict[str, Any]]) -> dict[str, tuple[Any, ...]]:
    return {r["record"]["key"]: (r["record"]["success"], r["record"]["failure"], r["record"]["cycles"])
            for r in results}


@pytest.mark.slow
def test_ray_and_local_runs_give_the_same_per_episode_outcomes() -> None:
    jobs, skipped = SPEC.jobs()
    assert len(jobs) == 2 and not skipped
    spec_json = SPEC.model_dump(mode="json")
    local: list[dict[str, Any]] = []
    run_local(spec_json, jobs, local.append, workers=2)
    on_ray: list[dict[str, Any]] = []
    run_ray(spec_json, jobs, on_ray.append, address="local", workers=2)

    assert not ray.is_initialized(), "a Ray started for the run is shut down at its end"
    assert sorted(outcomes(on_ray)) == sorted(j.key for j in jobs)
    assert outcomes(on_ray) == outcomes(local)
    assert all(r["record"]["success"] and not r["record"]["crashed"] for r in on_ray), outcomes(on_ray)
    # The kept events come back too (the eval writes them next to the records).
    assert all(r["events"] and {e["kind"] for e in r["events"]} >= {"episode_end"} for r in on_ray)


def _dies_or_fails(spec_json: dict[str, Any], job_fields: dict[str, Any]) -> dict[str, Any]:
    """A stand-in for run_job: seed 1's worker dies, seed 2 raises, others answer at once."""
    if job_fields["seed"] == 1:
        os._exit(1)
    if job_fields["seed"] == 2:
        raise ValueError("boom")
    return {"record": {"key": EpisodeJob(**job_fields).key, "crashed": False, "env": worker_env()}, "events": []}


def test_a_dead_worker_or_a_failed_task_becomes_a_crash_record_and_the_env_reaches_workers() -> None:
    jobs = [EpisodeJob("full", "base", "put_ketchup_in_basket", "pick_place", seed) for seed in (0, 1, 2, 3)]
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, object_store_memory=100 * 1024 * 1024)
    try:
        wanted = {"MOTORMIND_TEST_PASSED_THROUGH": "yes"}
        task = ray.remote(num_cpus=1, max_retries=0, runtime_env={"env_vars": wanted})(_dies_or_fails)
        results: list[dict[str, Any]] = []
        stream(ray, task, {}, jobs, results.append, workers=2)
    finally:
        ray.shutdown()
    records = {r["record"]["key"]: r["record"] for r in results}
    assert sorted(records) == sorted(j.key for j in jobs), "no episode is dropped"
    died, failed = records[jobs[1].key], records[jobs[2].key]
    assert died["crashed"] and died["failure"] == "worker_error" and "died" in died["failure_detail"], died
    assert failed["crashed"] and "ValueError" in failed["failure_detail"] and "boom" in failed["failure_detail"]
    assert not records[jobs[0].key]["crashed"] and not records[jobs[3].key]["crashed"]
    assert records[jobs[0].key]["env"]["MOTORMIND_TEST_PASSED_THROUGH"] == "yes"


def test_worker_env_passes_the_simulator_settings_only() -> None:
    env = {"MUJOCO_GL": "egl", "MOTORMIND_SIM_IMAGE_SIZE": "320x240", "HOME": "/root", "OPENAI_API_KEY": "k"}
    assert worker_env(env) == {"MUJOCO_GL": "egl", "MOTORMIND_SIM_IMAGE_SIZE": "320x240"}


def test_without_ray_the_error_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if not installed
    with pytest.raises(RuntimeError, match=r"pip install 'motormind\[ray\]'"):
        run_ray({}, [], lambda _: None, address="local")
