"""Issue 9 item 5: an operator's outcome never overrides the simulator's predicate; on an episode
without a predicate (a real robot) it is recorded with its source, who and when."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.server.live import TASK
from tests.server.test_security_input import client

__all__ = ["client"]


def _ended(client: TestClient, success: bool | None, summary: dict) -> tuple[str, str]:
    job = client.post("/jobs", json={"tasks": [TASK], "seeds": [0]}).json()
    eid = job["episode_ids"][0]
    store = client.app.state.service.store  # type: ignore[attr-defined]
    store.mark_running(eid, 1)
    store.finish_episode(eid, "finished", success, None if success else "predicate_failed", summary=summary)
    store.refresh_job(job["id"])
    return job["id"], eid


def test_a_predicate_verdict_is_not_overridden(client: TestClient) -> None:
    job_id, eid = _ended(client, True, {"success": True, "predicate": "ketchup in basket: yes", "oracle": True})
    r = client.post(f"/episodes/{eid}/outcome", json={"success": False})
    assert r.status_code == 409 and "predicate" in r.json()["detail"], r.text
    ep = client.get(f"/episodes/{eid}").json()
    assert ep["success"] is True and ep["outcome_source"] == "predicate" and ep["operator_outcome"] is None
    assert client.get(f"/jobs/{job_id}").json()["progress"]["success_rate"] == 1.0


def test_without_a_predicate_the_operator_outcome_is_recorded_with_its_source(client: TestClient) -> None:
    job_id, eid = _ended(client, None, {"success": None, "oracle": False})
    assert client.get(f"/episodes/{eid}").json()["outcome_source"] is None
    r = client.post(f"/episodes/{eid}/outcome", json={"success": True})
    assert r.status_code == 200, r.text
    ep = client.get(f"/episodes/{eid}").json()
    assert ep["success"] is True and ep["outcome_source"] == "operator"
    assert ep["operator_outcome"]["success"] is True and ep["operator_outcome"]["by"] == "operator"
    assert ep["operator_outcome"]["at"] > 0
    assert client.get(f"/jobs/{job_id}").json()["progress"]["successes"] == 1
