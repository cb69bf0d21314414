"""REST evaluations: the CLI's specification run as a job, its summary the CLI's object (SQLite, PostgreSQL)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from alembic import command
from sqlalchemy import text

from server.evaluation import stored
from server.evaluation.outdir import EvalDir
from server.evaluation.records import KEPT_OUT_KINDS, make_record
from server.evaluation.spec import Configuration, EpisodeJob, EvalSpec
from server.evaluation.summary import group, summarize
from server.runner.pool import episode_worker_spec
from server.store import EpisodeRow, Store, make_engine, prepare, upgrade
from server.store.db import alembic_config, current_revision
from tests.server.live import in_process, live_server

STOVE = "turn_on_the_stove"  # libero_goal: base and LIBERO-PRO's lan
SPEC = {"targets": [STOVE], "conditions": ["base", "lan"], "seeds": [0], "backend": {"name": "oracle"}}


def _cli_summary(tmp_path: Path, spec: EvalSpec, store: Store, rows: list[EpisodeRow]) -> dict[str, Any]:
    """What `motormind eval` writes to summary.json for these episodes: each record made as its
    worker makes it (the whole event log), through the evaluation folder, summarized as `build` does."""
    jobs, skipped = spec.jobs()
    by_key = {j.key: j for j in jobs}
    out = EvalDir(tmp_path / "cli")
    out.start(spec, skipped, resume=False)
    for row in rows:
        assert row.variant is not None and row.summary is not None
        job = by_key[row.variant["key"]]
        events = store.events(row.id, limit=1_000_000)
        record = make_record(job, row.summary, events)
        out.append({"record": record, "events": [e.model_dump(mode="json") for e in events
                                                 if e.kind not in KEPT_OUT_KINDS]}, job)
    return summarize(out.load_spec(), out.records(), out.skipped(), expected=len(jobs))


@pytest.mark.slow
def test_an_evaluation_runs_and_its_summary_is_the_clis(db_url: str, tmp_path: Path) -> None:
    with live_server(tmp_path / "data", db=db_url, max_concurrency=2) as live:
        r = live.http.post("/evaluations", json=SPEC, headers={"Idempotency-Key": "eval-1"})
        assert r.status_code == 201, r.text
        created = r.json()
        job_id = created["job"]["id"]
        assert created["episodes"] == 2 and created["job"]["kind"] == "evaluation" and created["skipped"] == []
        again = live.http.post("/evaluations", json=SPEC, headers={"Idempotency-Key": "eval-1"})
        assert again.status_code == 200 and again.json()["job"]["id"] == job_id

        done = live.wait_job(job_id, ("finished",), timeout=300)
        assert done["progress"]["done"] == 2 and done["progress"]["failed"] == 0, done["progress"]
        r = live.http.get(f"/evaluations/{job_id}")
        assert r.status_code == 200, r.text
        summary = r.json()["summary"]

        rows = live.service.store.latest_attempts(job_id)
        assert summary["complete"] and summary["episodes"] == summary["expected_episodes"] == len(rows) == 2
        overall = group(summary, "overall", config="full")
        assert overall is not None and overall["episodes"] == 2
        assert overall["successes"] == sum(1 for row in rows if row.success)
        assert {g["condition"] for g in summary["groups"] if g["level"] == "condition"} == {"base", "lan"}
        for row in rows:
            assert row.variant is not None
            g = group(summary, "condition", config="full", condition=row.variant["condition"])
            assert g is not None and g["episodes"] == 1 and g["successes"] == int(bool(row.success))

        # each episode ran its variant: LIBERO-PRO's condition on the LIBERO task, base included
        eps = {e["id"]: e for e in live.http.get("/episodes", params={"job": job_id}).json()}
        assert all(eps[row.id]["variant"] == row.variant for row in rows)
        perturb = {row.variant["condition"]: eps[row.id]["metrics"]["perturbation"]["perturb"]  # type: ignore[index]
                   for row in rows}
        assert perturb == {"base": "base", "lan": "lan:0"}
        instructions = {row.variant["condition"]: row.instruction for row in rows}  # type: ignore[index]
        assert instructions["base"] != instructions["lan"]

        records = live.http.get(f"/evaluations/{job_id}/episodes").json()
        assert [r["key"] for r in records] == ["full/base/turn_on_the_stove/0", "full/lan/turn_on_the_stove/0"]
        assert {r["episode_id"] for r in records} == {row.id for row in rows}
        assert [r["success"] for r in records] == [eps[r["episode_id"]]["success"] for r in records]

        report = live.http.get(f"/evaluations/{job_id}/report.md")
        assert report.status_code == 200 and report.headers["content-type"].startswith("text/markdown")
        assert "Semantic" in report.text and "2 of 2 episodes" in report.text

        assert summary == _cli_summary(tmp_path, EvalSpec.model_validate(SPEC), live.service.store, rows)


def test_bad_evaluations_are_refused_and_a_plain_job_is_not_one(tmp_path: Path) -> None:
    with in_process(tmp_path) as client:  # nothing runs (max_concurrency 0)
        for body, status, words in (
            ({"targets": ["no_such_suite"]}, 422, ["unknown task or suite 'no_such_suite'", "libero_goal"]),
            ({**SPEC, "conditions": ["colour"]}, 422, ["unknown condition", "lan", "environment"]),
            ({**SPEC, "seeds": list(range(300))}, 422, ["at most 500 episodes", "this one has 600"]),
            ({**SPEC, "targets": ["put_ketchup_in_basket"], "conditions": ["lan"]}, 422, ["no episode to run"]),
            ({**SPEC, "backend": {"name": "openai", "base_url": "http://x/v1", "model": "m"}}, 422, ["never a URL"]),
            ({**SPEC, "configs": [{"name": "a"}, {"name": "a"}]}, 422, ["must differ"]),
            ({**SPEC, "unknown": 1}, 422, ["extra"]),
        ):
            r = client.post("/evaluations", json=body)
            assert r.status_code == status, (body, r.text)
            for w in words:
                assert w in r.text, (w, r.text)

        plain = client.post("/jobs", json={"tasks": [STOVE]}).json()
        for path in ("", "/report.md", "/episodes"):
            r = client.get(f"/evaluations/{plain['id']}{path}")
            assert r.status_code == 404 and "plain job" in r.text, r.text
            assert client.get(f"/evaluations/0123456789abcdef{path}").status_code == 404
        assert client.get(f"/jobs/{plain['id']}").json()["kind"] == "batch"

        r = client.post("/evaluations", json=SPEC, headers={"Idempotency-Key": "k"})
        assert r.status_code == 201
        assert client.post("/evaluations", json={**SPEC, "seeds": [1]}, headers={"Idempotency-Key": "k"}).status_code \
            == 409
        assert client.post("/jobs", json={"tasks": [STOVE]}, headers={"Idempotency-Key": "k"}).status_code == 409


def test_a_cancelled_evaluation_counts_its_unrun_episodes_once_ended_and_resumes(tmp_path: Path) -> None:
    with in_process(tmp_path) as client:
        job = client.post("/evaluations", json={**SPEC, "conditions": ["base", "lan", "swap:9"]}).json()
        assert job["episodes"] == 2 and [s["condition"] for s in job["skipped"]] == ["swap:9"]
        job_id = job["job"]["id"]
        before = client.get(f"/evaluations/{job_id}").json()["summary"]
        assert before["episodes"] == 0 and before["expected_episodes"] == 2 and not before["complete"]
        assert before["skipped"] == job["skipped"]
        assert client.post(f"/jobs/{job_id}/cancel").json()["status"] == "cancelled"
        summary = client.get(f"/evaluations/{job_id}").json()["summary"]
        overall = group(summary, "overall", config="full")
        assert overall is not None and overall["episodes"] == 2 and overall["successes"] == 0
        assert overall["failures"] == {"crash": 2}
        records = client.get(f"/evaluations/{job_id}/episodes").json()
        assert {r["failure"] for r in records} == {"job_cancelled"}
        assert client.post(f"/jobs/{job_id}/resume").json()["status"] == "queued"
        assert client.get(f"/evaluations/{job_id}").json()["summary"]["episodes"] == 0


def test_records_from_the_store_latest_attempts_and_crashes(db_url: str) -> None:
    engine = make_engine(db_url)
    prepare(engine)
    store = Store(engine)
    spec = EvalSpec.model_validate({**SPEC, "configs": [{"name": "full"}, {"ablations": ["no-monitor"]}]})
    jobs, skipped = spec.jobs()
    variants = [stored.variant(j, spec.config(j.config)) for j in jobs]
    row, _ = store.create_job({**stored.job_fields(spec), "skipped": skipped},
                              [(j.task, j.seed, "i") for j in jobs], None, "h", variants)
    eps = store.latest_attempts(row.id)
    assert [e.variant for e in eps] == variants and len(eps) == 4
    store.mark_running(eps[0].id, 1)
    store.finish_episode(eps[0].id, "failed", None, "worker_crashed", "worker process killed by signal 9 (SIGKILL)")
    store.mark_running(eps[1].id, 1)
    store.recover_after_restart()  # eps[1]: interrupted; the job waits for a resume
    read = stored.read_events_from(store)
    summary, records = stored.summary(store.get_job(row.id), store.latest_attempts(row.id), read)  # type: ignore[arg-type]
    assert summary["episodes"] == 2 and summary["expected_episodes"] == 4 and not summary["complete"]
    crashed = next(r for r in records if r["episode_id"] == eps[0].id)
    assert crashed["failure"] == "worker_error" and crashed["crashed"] and "SIGKILL" in crashed["failure_detail"]
    assert crashed["taxonomy"] == "crash" and not crashed["success"]
    interrupted = next(r for r in records if r["episode_id"] == eps[1].id)
    assert interrupted["failure"] == "server_restart" and interrupted["status"] == "interrupted"

    store.resume_job(row.id, rerun_interrupted=True)  # a fresh attempt keeps its variant and supersedes the old
    latest = store.latest_attempts(row.id)
    assert len(latest) == 4 and latest[1].attempt == 1 and latest[1].variant == eps[1].variant
    summary, records = stored.summary(store.get_job(row.id), latest, read)  # type: ignore[arg-type]
    assert summary["episodes"] == 1 and [r["episode_id"] for r in records] == [eps[0].id]

    cache = stored.RecordCache()
    first = stored.records(latest, read, cache)
    assert stored.records(latest, lambda _id: pytest.fail("read again"), cache) == first
    engine.dispose()


def test_the_worker_runs_an_episodes_variant() -> None:
    spec = {"perturb": "object", "ablations": ["no-replan"], "budgets": {"replans": 1}, "clock": "paused",
            "backend": {"name": "oracle"}}
    plain = EpisodeRow(id="e", job_id="j", idx=0, attempt=0, task=STOVE, seed=3, variant=None)
    w = episode_worker_spec(plain, spec, "/data")
    assert w["perturb"] == "object" and w["config"] == {"ablations": ["no-replan"], "budgets": {"replans": 1}}
    job = EpisodeJob("no-verifier+sync", "lan:1", STOVE, "libero_goal", 3)
    config = Configuration(ablations=["no-verifier"], schedule="sync")
    ep = EpisodeRow(id="e", job_id="j", idx=0, attempt=0, task=STOVE, seed=3, variant=stored.variant(job, config))
    w = episode_worker_spec(ep, spec, "/data")
    assert w["perturb"] == "lan:1" and w["seed"] == 3 and w["clock"] == "paused"
    assert w["config"] == {"ablations": ["no-verifier"], "schedule": "sync", "budgets": {"replans": 1}}
    other = EpisodeRow(id="e", job_id="j", idx=0, attempt=0, task="put_ketchup_in_basket", seed=0,
                       variant=stored.variant(EpisodeJob("full", "base", "put_ketchup_in_basket", "pick_place", 0),
                                              Configuration()))
    assert episode_worker_spec(other, spec, "/data")["perturb"] is None  # a non-LIBERO task runs as registered


def test_migration_0003_adds_a_null_variant_to_existing_episodes(db_url: str) -> None:
    engine = make_engine(db_url)
    upgrade(engine, "0002")
    with engine.begin() as conn:
        conn.execute(text("INSERT INTO jobs (id, created_at, updated_at, status, spec, request_hash) "
                          "VALUES ('j', 0, 0, 'finished', '{\"tasks\": [\"t\"]}', 'h')"))
        conn.execute(text("INSERT INTO episodes (id, job_id, idx, attempt, task, seed, instruction, status, "
                          "failure_detail, created_at, last_seq) VALUES ('e', 'j', 0, 0, 't', 0, 'i', 'finished', "
                          "'', 0, -1)"))
    upgrade(engine, "0003")
    assert current_revision(engine) == "0003"
    store = Store(engine)
    ep = store.get_episode("e")
    assert ep is not None and ep.variant is None and ep.status == "finished"
    assert not stored.is_evaluation(store.get_job("j"))  # type: ignore[arg-type]
    cfg = alembic_config()
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.downgrade(cfg, "0002")
    assert current_revision(engine) == "0002"
    with engine.connect() as conn:
        assert conn.execute(text("SELECT count(*) FROM episodes")).scalar() == 1
    engine.dispose()
