"""Issue 9: request limits and recorded-file names (in-process client, nothing runs)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from tests.server.live import TASK
from tests.server.test_security_input import client, make_client

__all__ = ["client"]


def _post_raw(client: TestClient, body: str) -> Any:
    return client.post("/jobs", content=body, headers={"content-type": "application/json"})


def test_missing_replay_file_names_the_request_path_and_creates_nothing(tmp_path: Path, client: TestClient) -> None:
    r = client.post("/jobs", json={"tasks": [TASK], "backend": {"name": "replay", "replay_from": "a/b/none.jsonl"}})
    assert r.status_code == 422, r.text
    text = r.text
    assert "a/b/none.jsonl" in text and str(tmp_path) not in text
    assert not (tmp_path / "data" / "recordings" / "a").exists()


def test_episodes_per_job_and_queued_in_all_are_limited(tmp_path: Path) -> None:
    with make_client(tmp_path, max_episodes_per_job=20, max_queued_episodes=30) as c:
        r = c.post("/jobs", json={"tasks": [TASK], "seeds": list(range(21))})
        assert r.status_code == 422 and "at most 20 episodes" in r.text, r.text
        assert c.post("/jobs", json={"tasks": [TASK], "seeds": list(range(20))}).status_code == 201
        r = c.post("/jobs", json={"tasks": [TASK], "seeds": list(range(11))})
        assert r.status_code == 422 and "30 queued" in r.text, r.text
        assert c.post("/jobs", json={"tasks": [TASK], "seeds": list(range(10))}).status_code == 201


def test_default_limits_refuse_ten_thousand_episodes_from_one_small_request(client: TestClient) -> None:
    body = '{"tasks": ["' + TASK + '"], "seeds": [' + ",".join(str(i) for i in range(1000)) + "]}"
    assert len(body) < 5000
    r = _post_raw(client, body)
    assert r.status_code == 422, r.text


def test_the_worker_names_a_vanished_recording_as_given_and_creates_nothing(tmp_path: Path) -> None:
    import pytest

    from server.runner.worker import make_backend

    with pytest.raises(FileNotFoundError) as err:
        make_backend({"name": "replay", "replay_from": "x/y/gone.jsonl"}, None, str(tmp_path))
    assert "x/y/gone.jsonl" in str(err.value) and str(tmp_path) not in str(err.value)
    assert list(tmp_path.iterdir()) == []
