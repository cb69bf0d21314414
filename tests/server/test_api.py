"""Every REST route through a real uvicorn on loopback (SQLite store, no tokens)."""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest

from harness.events import EVENT_SCHEMA_VERSION, FramePayload, parse_event, payloads
from server.cli import main as cli_main
from tests.server.live import SLOW_ORACLE, TASK, Live, live_server


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with live_server(tmp_path_factory.mktemp("api")) as srv:
        yield srv


@pytest.fixture(scope="module")
def finished(live: Live) -> dict:
    job = live.submit({"tasks": [TASK], "seeds": [0]})
    live.wait_job(job["id"], ("finished",))
    return live.episode(job["episode_ids"][0])


def test_health_tasks_backends(live: Live, capsys: pytest.CaptureFixture[str]) -> None:
    health = live.http.get("/health").json()
    assert health["status"] == "ok" and health["db"] == "sqlite" and health["auth"] is False
    assert cli_main(["tasks", "--json"]) == 0
    assert live.http.get("/tasks").json() == json.loads(capsys.readouterr().out)
    suite = live.http.get("/tasks").json()[0]["suite"]
    assert all(t["suite"] == suite for t in live.http.get("/tasks", params={"suite": suite}).json())
    bad = live.http.get("/tasks", params={"suite": "nope"})
    assert bad.status_code == 422 and "suites:" in bad.text
    backends = {b["name"]: b for b in live.http.get("/backends").json()}
    assert backends["oracle"]["is_oracle"] is True


def test_finished_episode_results_events_and_frames(live: Live, finished: dict) -> None:
    assert finished["status"] == "finished" and finished["success"] is True and finished["failure"] is None
    assert finished["metrics"]["oracle"] is True and finished["metrics"]["cycles"] > 0
    eid, n = finished["id"], finished["events"]
    page = live.http.get(f"/episodes/{eid}/events", params={"since": 0, "limit": 10}).json()
    assert [e["seq"] for e in page["events"]] == list(range(10)) and page["more"] and page["next_since"] == 10
    rest = live.http.get(f"/episodes/{eid}/events", params={"since": 10, "limit": 5000}).json()
    assert [e["seq"] for e in rest["events"]] == list(range(10, n)) and not rest["more"]
    assert rest["events"][-1]["kind"] == "episode_end"
    events = [parse_event(e) for e in page["events"] + rest["events"]]  # the served records are typed events
    assert all(e.schema_version == EVENT_SCHEMA_VERSION for e in events)
    first = next(e for e in events if isinstance(e.payload, FramePayload))
    assert isinstance(first.payload, FramePayload)
    r = live.http.get(f"/episodes/{eid}/frames/{first.seq}", params={"camera": first.payload.camera})
    assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
    img = cv2.imdecode(np.frombuffer(r.content, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None and img.shape == (240, 320, 3)
    assert live.http.get(f"/episodes/{eid}/frames/0").status_code == 404  # seq 0 is not a frame event
    stored = live.service.store
    with stored.session() as s:
        from sqlalchemy import func, select

        from server.store import FrameRow

        kept = s.scalar(select(func.count()).where(FrameRow.episode_id == eid))
    assert 0 < kept <= len(payloads(events, FramePayload))  # keyframes, not necessarily every frame


def test_list_and_filter_jobs_and_episodes(live: Live, finished: dict) -> None:
    jobs = live.http.get("/jobs").json()
    assert finished["job_id"] in [j["id"] for j in jobs]
    job = live.http.get(f"/jobs/{finished['job_id']}").json()
    assert job["status"] == "finished" and job["progress"]["successes"] == 1 and job["progress"]["success_rate"] == 1.0
    assert [j["id"] for j in live.http.get("/jobs", params={"status": "finished"}).json()]
    eps = live.http.get("/episodes", params={"job": finished["job_id"], "task": TASK, "status": "finished"}).json()
    assert [e["id"] for e in eps] == [finished["id"]]
    assert live.http.get("/episodes", params={"status": "running", "job": finished["job_id"]}).json() == []
    for path in ("/jobs/abc123", "/episodes/abc123", "/episodes/abc123/events", "/episodes/abc123/frames/1"):
        assert live.http.get(path).status_code == 404, path
    for path in ("/jobs/abc123/cancel", "/jobs/abc123/resume", "/episodes/abc123/stop"):
        assert live.http.post(path).status_code == 404, path
    assert live.http.get("/episodes", params={"status": "bogus"}).status_code == 422
    assert live.http.get("/jobs/bad%20id").status_code == 422


@pytest.mark.parametrize(("body", "loc"), [
    ({"tasks": ["no_such_task"]}, ["body", "tasks"]),
    ({"tasks": [TASK], "seeds": [-1]}, ["body", "seeds"]),
    ({"tasks": [TASK], "ablations": ["no-brain"]}, ["body", "ablations", 0]),
    ({"tasks": [TASK], "clock": "fast"}, ["body", "clock"]),
    ({"tasks": [TASK], "colour": "red"}, ["body", "colour"]),
    ({"tasks": []}, ["body", "tasks"]),
    ({"tasks": [TASK], "backend": {"name": "gpt-magic"}}, ["body", "backend", "name"]),
    ({"tasks": [TASK], "backend": {"name": "oracle", "record_to": "/etc/passwd"}}, ["body", "backend", "record_to"]),
    ({"tasks": [TASK], "backend": {"name": "replay"}}, ["body", "backend", "replay_from"]),
])
def test_bad_job_requests_get_field_errors(live: Live, body: dict, loc: list) -> None:
    r = live.http.post("/jobs", json=body)
    assert r.status_code == 422, r.text
    assert any(d["loc"] == loc for d in r.json()["detail"]), r.text


def test_malformed_and_oversized_bodies(live: Live) -> None:
    r = live.http.post("/jobs", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 422
    big = {"tasks": [TASK], "seeds": [0], "backend": {"name": "oracle", "pad": "x" * 100_000}}
    assert live.http.post("/jobs", json=big).status_code == 413


def test_suite_stands_for_its_tasks_and_idempotent_submission(live: Live) -> None:
    tasks = live.http.get("/tasks").json()
    suite = tasks[0]["suite"]
    body = {"tasks": [suite], "seeds": [3], "backend": {"name": "oracle"}}
    live.service.runner.max_concurrency = 0  # hold the queue: nothing starts while we look
    try:
        first = live.http.post("/jobs", json=body, headers={"Idempotency-Key": "batch-42"})
        again = live.http.post("/jobs", json=body, headers={"Idempotency-Key": "batch-42"})
        other = live.http.post("/jobs", json={**body, "seeds": [4]}, headers={"Idempotency-Key": "batch-42"})
        assert first.status_code == 201 and again.status_code == 200 and other.status_code == 409
        assert again.json()["id"] == first.json()["id"]
        assert first.json()["tasks"] == [t["id"] for t in tasks if t["suite"] == suite]
        assert len(first.json()["episode_ids"]) == len(first.json()["tasks"])
        cancelled = live.http.post(f"/jobs/{first.json()['id']}/cancel").json()
        assert cancelled["status"] == "cancelled" and cancelled["progress"]["stopped"] == cancelled["progress"]["total"]
        assert live.http.post(f"/jobs/{first.json()['id']}/cancel").status_code == 409
    finally:
        live.service.runner.max_concurrency = 2


def test_operator_commands_reach_the_episode_fast(live: Live) -> None:
    job = live.submit({"tasks": [TASK], "seeds": [0, 1], "backend": SLOW_ORACLE})
    a, b = job["episode_ids"]
    live.wait_episode(a, lambda e: e["status"] == "running" and e["events"] > 3)
    r = live.http.post(f"/episodes/{a}/prompt", json={"instruction": "put the butter in the basket"})
    assert r.status_code == 202 and r.json()["delivered"] is True, r.text
    assert r.json()["latency_ms"] < 100
    assert live.http.post(f"/episodes/{a}/prompt", json={"instruction": "   "}).status_code == 422
    stop = live.http.post(f"/episodes/{a}/stop").json()
    assert stop["delivered"] and stop["latency_ms"] < 100
    ended = live.wait_episode(a, lambda e: e["status"] != "running", 30)
    assert ended["status"] == "stopped" and ended["failure"] == "operator_stop", ended
    assert isinstance(ended["success"], bool)
    assert live.http.post(f"/episodes/{a}/stop").status_code == 409
    live.wait_episode(b, lambda e: e["status"] == "running" and e["events"] > 3)
    estop = live.http.post(f"/episodes/{b}/estop").json()
    assert estop["delivered"] and estop["latency_ms"] < 100
    ended = live.wait_episode(b, lambda e: e["status"] != "running", 30)
    assert ended["status"] == "stopped" and ended["failure"] == "emergency_stop", ended
    live.wait_job(job["id"], ("finished",))


def test_cancel_then_resume_a_batch(live: Live) -> None:
    job = live.submit({"tasks": [TASK], "seeds": [0, 1, 2], "backend": SLOW_ORACLE})
    live.wait_episode(job["episode_ids"][0], lambda e: e["status"] == "running")
    cancelled = live.http.post(f"/jobs/{job['id']}/cancel").json()
    assert cancelled["status"] == "cancelled"
    live.wait_episode(job["episode_ids"][0], lambda e: e["status"] == "stopped", 30)
    assert live.episode(job["episode_ids"][2])["failure"] == "job_cancelled"
    resumed = live.http.post(f"/jobs/{job['id']}/resume").json()
    assert resumed["status"] in ("queued", "running") and resumed["progress"]["queued"] >= 1
    done = live.wait_job(job["id"], ("finished",), 120)
    assert done["progress"]["done"] == 3 and done["progress"]["finished"] >= 1


def test_worker_killed_marks_episode_failed_and_server_keeps_serving(live: Live) -> None:
    job = live.submit({"tasks": [TASK], "seeds": [5], "backend": SLOW_ORACLE})
    eid = job["episode_ids"][0]
    running = live.wait_episode(eid, lambda e: e["status"] == "running" and e["worker_pid"] and e["events"] > 2)
    os.kill(running["worker_pid"], signal.SIGKILL)
    failed = live.wait_episode(eid, lambda e: e["status"] != "running", 30)
    assert failed["status"] == "failed" and failed["failure"] == "worker_crashed"
    assert "signal 9" in failed["failure_detail"] and "SIGKILL" in failed["failure_detail"]
    assert failed["events"] > 2  # what it did before it died is kept
    assert live.http.get("/health").json()["status"] == "ok"
    assert live.wait_job(job["id"], ("finished",))["progress"]["failed"] == 1
    after = live.submit({"tasks": [TASK], "seeds": [0]})
    assert live.wait_job(after["id"], ("finished",))["progress"]["successes"] == 1


def test_serve_refuses_an_outdated_database(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from sqlalchemy import text

    from server.store import make_engine

    db = tmp_path / "old.db"
    engine = make_engine(f"sqlite:///{db}")
    with engine.begin() as conn:
        conn.execute(text("CREATE TABLE jobs (id VARCHAR(32) PRIMARY KEY)"))
    engine.dispose()
    assert cli_main(["serve", "--db", f"sqlite:///{db}", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "motormind db upgrade --db" in err and len(err.strip().splitlines()) == 1
    assert cli_main(["serve", "--port", "99999"]) == 2
