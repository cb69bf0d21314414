"""Batches of oracle episodes over REST, to the end, with results and events stored (SQLite, PostgreSQL):
two episodes in `make test`, ten in the `make test-all` sweep."""

from __future__ import annotations

from pathlib import Path

import pytest
from sqlalchemy import func, select

from server.store import EventRow
from tests.server.live import TASK, live_server


def _batch(db_url: str, tmp_path: Path, seeds: list[int]) -> None:
    n = 2 * len(seeds)
    with live_server(tmp_path, db=db_url, max_concurrency=2) as live:
        job = live.submit({"tasks": [TASK, "put_butter_in_basket"], "seeds": seeds,
                           "backend": {"name": "oracle"}, "clock": "paused", "ablations": []},
                          **{"Idempotency-Key": "batch-of-ten"})
        assert job["progress"]["total"] == n
        done = live.wait_job(job["id"], ("finished",), timeout=300)
        assert done["progress"]["done"] == n and done["progress"]["failed"] == 0, done["progress"]
        assert done["progress"]["success_rate"] is not None and done["progress"]["successes"] >= 0.8 * n
        episodes = live.http.get("/episodes", params={"job": job["id"]}).json()
        assert sorted((e["task"], e["seed"]) for e in episodes) == sorted(
            (t, s) for t in (TASK, "put_butter_in_basket") for s in seeds)
        store = live.service.store
        assert store.engine.dialect.name == db_url.split(":")[0].split("+")[0]
        for ep in episodes:
            assert ep["status"] == "finished" and isinstance(ep["success"], bool)
            assert ep["metrics"]["oracle"] is True and ep["metrics"]["vlm_calls"] > 0
            with store.session() as s:
                n = s.scalar(select(func.count()).where(EventRow.episode_id == ep["id"]))
            assert n == ep["events"] > 10
            tail = live.http.get(f"/episodes/{ep['id']}/events", params={"since": max(0, n - 5)}).json()["events"]
            assert "episode_end" in [e["kind"] for e in tail]
        assert live.submit({"tasks": [TASK, "put_butter_in_basket"], "seeds": seeds,
                            "backend": {"name": "oracle"}, "clock": "paused", "ablations": []},
                           **{"Idempotency-Key": "batch-of-ten"})["id"] == job["id"]


@pytest.mark.slow
def test_a_batch_of_oracle_episodes_runs_to_the_end_and_is_stored(db_url: str, tmp_path: Path) -> None:
    """Two tasks on one seed each: the batch path end to end in `make test`."""
    _batch(db_url, tmp_path, [0])


@pytest.mark.sweep
def test_batch_of_ten_oracle_episodes(db_url: str, tmp_path: Path) -> None:
    _batch(db_url, tmp_path, [0, 1, 2, 3, 4])
