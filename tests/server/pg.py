"""A throwaway PostgreSQL database per test session (127.0.0.1:5432, trust auth)."""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

PG_HOST = os.environ.get("MOTORMIND_TEST_PG_HOST", "127.0.0.1")
PG_PORT = int(os.environ.get("MOTORMIND_TEST_PG_PORT", "5432"))


def _admin():  # type: ignore[no-untyped-def]
    import psycopg

    last: Exception | None = None
    for user in ("postgres", "root"):
        for db in ("postgres", "test"):
            try:
                return psycopg.connect(host=PG_HOST, port=PG_PORT, user=user, dbname=db, autocommit=True,
                                       connect_timeout=3), user
            except psycopg.OperationalError as err:
                last = err
    raise RuntimeError(f"PostgreSQL at {PG_HOST}:{PG_PORT} is not reachable: {last}")


@contextmanager
def temp_database() -> Iterator[str]:
    """Create a uniquely named database, yield its URL, drop it afterwards.

    Without a server: skip, except under CI (CI=true), where the PostgreSQL tests must run.
    """
    try:
        conn, user = _admin()
    except RuntimeError as err:
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(f"{err} (under CI the PostgreSQL tests must run)")
        pytest.skip(str(err))
    name = f"motormind_test_{uuid.uuid4().hex[:10]}"
    with conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://{user}@{PG_HOST}:{PG_PORT}/{name}"
    finally:
        conn2, _ = _admin()
        with conn2:
            conn2.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
