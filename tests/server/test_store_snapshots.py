"""The store's cycle snapshots (migration 0004) on SQLite and PostgreSQL."""

from __future__ import annotations

import pytest
from sqlalchemy.exc import IntegrityError

from server.store import Store, make_engine, prepare


def test_snapshots_round_trip_per_episode_and_cycle(db_url: str) -> None:
    engine = make_engine(db_url)
    prepare(engine)
    store = Store(engine)
    job, _ = store.create_job({"tasks": ["a"]}, [("a", 0, "do a"), ("a", 1, "do a")], None, "h")
    one, two = (e.id for e in store.list_episodes(job=job.id))
    blob = bytes(range(256)) * 20  # binary, not text
    for cycle in (3, 1, 2):
        store.add_snapshot(one, cycle, 10 * cycle, 0.5 * cycle, blob + bytes([cycle]))
    assert store.snapshot_cycles(one) == [1, 2, 3] and store.snapshot_cycles(two) == []
    assert store.snapshot_data(one, [1, 3, 9]) == {1: blob + b"\x01", 3: blob + b"\x03"}
    assert store.snapshot_seq(one, 2) == 20 and store.snapshot_seq(one, 9) is None
    with pytest.raises(IntegrityError):
        store.add_snapshot(one, 2, 99, 0.0, b"again")
    engine.dispose()


def test_a_job_created_running_is_never_queued(db_url: str) -> None:
    engine = make_engine(db_url)
    prepare(engine)
    store = Store(engine)
    job, _ = store.create_job({"tasks": ["a"]}, [("a", 0, "do a")], None, "h", running_pid=4242)
    ep = store.list_episodes(job=job.id)[0]
    assert job.status == "running" and ep.status == "running" and ep.worker_pid == 4242 and ep.started_at
    assert store.next_queued(10) == []
    engine.dispose()


def test_migration_0004_adds_an_empty_snapshots_table_and_drops_it_again(db_url: str) -> None:
    from alembic import command
    from sqlalchemy import inspect, text

    from server.store import upgrade
    from server.store.db import alembic_config, current_revision

    engine = make_engine(db_url)
    upgrade(engine, "0003")
    with engine.begin() as conn:
        conn.execute(text("INSERT INTO jobs (id, created_at, updated_at, status, spec, request_hash) "
                          "VALUES ('j', 0, 0, 'finished', '{\"tasks\": [\"t\"]}', 'h')"))
        conn.execute(text("INSERT INTO episodes (id, job_id, idx, attempt, task, seed, instruction, status, "
                          "failure_detail, created_at, last_seq) VALUES ('e', 'j', 0, 0, 't', 0, 'i', 'finished', "
                          "'', 0, -1)"))
    upgrade(engine)
    assert current_revision(engine) == "0004" and Store(engine).snapshot_cycles("e") == []  # stored before: none
    cfg = alembic_config()
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.downgrade(cfg, "0003")
    assert "snapshots" not in inspect(engine).get_table_names()
    with engine.connect() as conn:
        assert conn.execute(text("SELECT count(*) FROM episodes")).scalar() == 1
    engine.dispose()
