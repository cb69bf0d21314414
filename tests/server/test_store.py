"""Store: migrations, refusal of an outdated schema, the job/episode/event operations."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import text

from harness.events import EVENT_SCHEMA_VERSION, AlertPayload, Event, PlannedSubgoal, PlanPayload, parse_event
from server.errors import SchemaOutdated
from server.store import Base, Store, head_revision, make_engine, prepare, upgrade
from server.store.db import current_revision

V1_LOG = Path(__file__).parent.parent / "harness" / "data" / "events_v1.jsonl"


def test_new_database_is_created_at_the_latest_migration_matching_the_models(db_url: str) -> None:
    engine = make_engine(db_url)
    assert prepare(engine) == head_revision()
    assert current_revision(engine) == head_revision()
    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
    assert diff == []
    assert prepare(engine) == head_revision()  # idempotent
    if db_url.startswith("sqlite"):
        with engine.connect() as conn:
            assert conn.execute(text("PRAGMA journal_mode")).scalar() == "wal"
    engine.dispose()


def test_database_behind_the_latest_migration_is_refused_with_the_command(db_url: str) -> None:
    engine = make_engine(db_url)
    with engine.begin() as conn:  # an old, unversioned schema
        conn.execute(text("CREATE TABLE jobs (id VARCHAR(32) PRIMARY KEY)"))
    with pytest.raises(SchemaOutdated, match="motormind db upgrade"):
        prepare(engine)
    with engine.begin() as conn:
        conn.execute(text("DROP TABLE jobs"))
    upgrade(engine, "base")
    with engine.begin() as conn:
        conn.execute(text("DELETE FROM alembic_version"))
        conn.execute(text("INSERT INTO alembic_version (version_num) VALUES ('0000')"))
    with pytest.raises(SchemaOutdated, match="revision 0000"):
        prepare(engine)
    engine.dispose()


def test_jobs_episodes_events_frames_round_trip(db_url: str) -> None:
    engine = make_engine(db_url)
    prepare(engine)
    store = Store(engine)
    job, created = store.create_job({"tasks": ["a"]}, [("a", 0, "do a"), ("a", 1, "do a")], "key-1", "h")
    again, created2 = store.create_job({"tasks": ["a"]}, [("a", 0, "do a")], "key-1", "h")
    assert created and not created2 and again.id == job.id
    eps = store.list_episodes(job=job.id)
    assert [e.seed for e in eps] == [0, 1] and all(e.status == "queued" for e in eps)
    assert [e.id for e in store.next_queued(5)] == [e.id for e in eps]
    store.mark_running(eps[0].id, 1234)
    assert store.refresh_job(job.id) == "running"
    plans = [PlanPayload(subgoals=[PlannedSubgoal(description=f"step {i}", target="mug", success_criterion="done")],
                         replan=i > 0, instruction="do a") for i in range(5)]
    store.add_events([Event(episode_id=eps[0].id, seq=i, t_wall=0.1 * i, t_sim=0.0, kind="plan", payload=p)
                      for i, p in enumerate(plans)])
    assert [e.seq for e in store.events(eps[0].id, since=2, limit=2)] == [2, 3]
    assert store.events(eps[0].id)[1].payload == plans[1]
    assert store.get_episode(eps[0].id).last_seq == 4  # type: ignore[union-attr]
    store.add_frame(eps[0].id, 3, "front", 1.5, b"\xff\xd8jpeg")
    assert store.frame(eps[0].id, 3, "front").jpeg == b"\xff\xd8jpeg"  # type: ignore[union-attr]
    assert store.frame(eps[0].id, 3, "wrist") is None
    store.finish_episode(eps[0].id, "finished", True, None, "", {"success": True})
    assert store.recover_after_restart() == (0, 1)
    assert store.get_job(job.id).status == "interrupted"  # type: ignore[union-attr]
    assert store.resume_job(job.id, rerun_interrupted=False) == 1
    assert store.cancel_job(job.id) == []
    assert store.list_episodes(job=job.id, status="stopped")[0].failure == "job_cancelled"
    counts = store.job_counts([job.id])[job.id]
    assert counts == {"finished": 1, "stopped": 1, "success": 1}
    engine.dispose()


def test_events_stored_before_the_schema_version_column_load_upgraded(db_url: str) -> None:
    """A database written by event schema 1 (revision 0001): its rows load as today's events."""
    records = [json.loads(line) for line in V1_LOG.read_text().splitlines()]
    engine = make_engine(db_url)
    upgrade(engine, "0001")
    with engine.begin() as conn:
        conn.execute(text("INSERT INTO jobs (id, created_at, updated_at, status, spec, request_hash) "
                          "VALUES ('j', 0, 0, 'finished', '{}', 'h')"))
        conn.execute(text("INSERT INTO episodes (id, job_id, idx, attempt, task, seed, instruction, status, "
                          "failure_detail, created_at, last_seq) VALUES ('e', 'j', 0, 0, 't', 0, 'i', 'finished', "
                          "'', 0, -1)"))
        for r in records:
            conn.execute(text("INSERT INTO events (episode_id, seq, kind, t_wall, t_sim, payload) "
                              "VALUES ('e', :seq, :kind, :t_wall, :t_sim, :payload)"),
                         {**{k: r[k] for k in ("seq", "kind", "t_wall", "t_sim")}, "payload": json.dumps(r["payload"])})
    with pytest.raises(SchemaOutdated):  # an old database is refused...
        prepare(engine)
    upgrade(engine)  # ...until migrated
    events = Store(engine).events("e", limit=100)
    assert [e.seq for e in events] == [r["seq"] for r in records]
    assert all(e.schema_version == EVENT_SCHEMA_VERSION for e in events)
    assert events == [parse_event({**r, "episode_id": "e"}) for r in records]
    alerts = [e.payload for e in events if isinstance(e.payload, AlertPayload)]
    assert alerts[0].attempt_key == "0.1.0"  # v1's `attempt`, renamed on the way out
    engine.dispose()
