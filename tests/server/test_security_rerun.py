"""Issue 9 item 6: re-run interrupted episodes count once in the job's figures, and a plain resume
does not make a later re-run impossible (store-level restart, in-process client, nothing runs)."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.server.live import TASK
from tests.server.test_security_input import client

__all__ = ["client"]


def _restart_with_running(client: TestClient, seeds: list[int], running: list[int]) -> tuple[str, list[str]]:
    job = client.post("/jobs", json={"tasks": [TASK], "seeds": seeds}).json()
    store = client.app.state.service.store  # type: ignore[attr-defined]
    ids = job["episode_ids"]
    for i in running:
        store.mark_running(ids[i], 1234)
    store.recover_after_restart()  # what the next start does: running -> interrupted, job interrupted
    return job["id"], ids


def _finish_queued(client: TestClient, job_id: str) -> None:
    store = client.app.state.service.store  # type: ignore[attr-defined]
    for ep in store.list_episodes(job=job_id, status="queued"):
        store.mark_running(ep.id, 1)
        store.finish_episode(ep.id, "finished", True, None)
    store.refresh_job(job_id)


def test_rerun_interrupted_counts_each_pair_once(client: TestClient) -> None:
    job_id, _ = _restart_with_running(client, [0, 1, 2], running=[0, 1])
    r = client.post(f"/jobs/{job_id}/resume", params={"rerun_interrupted": "true"})
    assert r.status_code == 200, r.text
    _finish_queued(client, job_id)
    job = client.get(f"/jobs/{job_id}").json()
    assert job["status"] == "finished"
    progress = job["progress"]
    assert progress["total"] == 3 and progress["done"] == 3 and progress["successes"] == 3, progress
    assert progress["success_rate"] == 1.0 and progress["interrupted"] == 0 and progress["superseded"] == 2
    attempts = client.get("/episodes", params={"job": job_id}).json()
    assert len(attempts) == 5 and sorted(e["attempt"] for e in attempts) == [0, 0, 0, 1, 1]  # still on record


def test_a_plain_resume_leaves_a_rerun_possible(client: TestClient) -> None:
    job_id, ids = _restart_with_running(client, [0, 1, 2], running=[0])
    assert client.post(f"/jobs/{job_id}/resume").status_code == 200  # runs the two unrun episodes only
    _finish_queued(client, job_id)
    job = client.get(f"/jobs/{job_id}").json()
    assert job["status"] == "finished" and job["progress"]["interrupted"] == 1
    assert job["progress"]["success_rate"] == round(2 / 3, 4)
    assert client.post(f"/jobs/{job_id}/resume").status_code == 409  # nothing left to resume
    r = client.post(f"/jobs/{job_id}/resume", params={"rerun_interrupted": "true"})
    assert r.status_code == 200, r.text
    queued = client.get("/episodes", params={"job": job_id, "status": "queued"}).json()
    assert [(e["index"], e["attempt"]) for e in queued] == [(0, 1)]
    _finish_queued(client, job_id)
    progress = client.get(f"/jobs/{job_id}").json()["progress"]
    assert progress["total"] == 3 and progress["success_rate"] == 1.0 and progress["interrupted"] == 0
    assert client.post(f"/jobs/{job_id}/resume", params={"rerun_interrupted": "true"}).status_code == 409
