"""Issue 9: hostile inputs through FastAPI's in-process client (nothing runs: max_concurrency 0)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings
from tests.server.live import TASK

BASE = "http://127.0.0.1:8000"


def make_client(tmp_path: Path, **overrides: Any) -> TestClient:
    settings = Settings(**{"host": "127.0.0.1", "port": 8000, "data_dir": tmp_path / "data", "dashboard": False,
                           "max_concurrency": 0, **overrides})
    return TestClient(create_app(settings), base_url=BASE)


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    with make_client(tmp_path) as c:
        yield c


def _post_raw(client: TestClient, body: str) -> Any:
    return client.post("/jobs", content=body, headers={"content-type": "application/json"})


def test_nan_seed_is_a_422_not_a_500(client: TestClient) -> None:
    r = _post_raw(client, '{"tasks": ["' + TASK + '"], "seeds": [NaN]}')
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:2] == ["body", "seeds"]
    r = _post_raw(client, '{"tasks": ["' + TASK + '"], "budgets": {"wall_clock_s": Infinity}}')
    assert r.status_code == 422, r.text


@pytest.mark.parametrize("seed", ["3", True, 1.0, 2.5])
def test_seeds_are_json_integers_only(client: TestClient, seed: Any) -> None:
    r = client.post("/jobs", json={"tasks": [TASK], "seeds": [seed]})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:2] == ["body", "seeds"]


def test_a_plain_integer_seed_still_works(client: TestClient) -> None:
    r = client.post("/jobs", json={"tasks": [TASK], "seeds": [3]})
    assert r.status_code == 201, r.text


@pytest.mark.parametrize("since", ["\u0661\u0662", "\uff11", "+1", " 1", "1_0"])
def test_websocket_since_takes_ascii_digits_only(client: TestClient, since: str) -> None:
    from starlette.websockets import WebSocketDisconnect

    job = client.post("/jobs", json={"tasks": [TASK], "seeds": [0]}).json()
    eid = job["episode_ids"][0]
    client.app.state.service.store.finish_episode(eid, "finished", True, None)  # type: ignore[attr-defined]
    host = {"Host": "127.0.0.1:8000"}  # the test client's WebSocket says "testserver" otherwise
    with client.websocket_connect(f"/ws/episodes/{eid}?since=0", headers=host) as ws:  # well formed: it streams
        assert ws.receive_json()["type"] == "status"
    with client.websocket_connect(f"/ws/episodes/{eid}?since={since}", headers=host) as ws, \
            pytest.raises(WebSocketDisconnect) as closed:
        ws.receive_json()
    assert closed.value.code == 1008 and "since" in closed.value.reason
