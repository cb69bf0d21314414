"""Operator and viewer tokens on every REST route (in process) and on the WebSocket (close 1008,
over a real socket)."""

from __future__ import annotations

import re
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from tests.server.live import TASK, Live, in_process, live_server
from tests.server.wsclient import collect, open_ws

OP, VIEW = "op-secret-token", "viewer-secret-token"
OPERATOR_ONLY = {("POST", "/jobs"), ("POST", "/evaluations"), ("POST", "/jobs/{job_id}/resume"), ("POST", "/episodes/{episode_id}/prompt"),
                 ("POST", "/episodes/{episode_id}/outcome"), ("POST", "/episodes/{episode_id}/takeover"),
                 ("POST", "/episodes/{episode_id}/jog"), ("POST", "/episodes/{episode_id}/handback"),
                 ("POST", "/episodes/{episode_id}/fork")}
PUBLIC = {("GET", "/health")}
BODIES = {"/jobs": {"tasks": [TASK], "seeds": [0]}, "/evaluations": {"targets": [TASK], "seeds": [0]}, "/episodes/{episode_id}/prompt": {"instruction": "stop"},
          "/episodes/{episode_id}/outcome": {"success": True},
          "/episodes/{episode_id}/jog": {"action": {"type": "move", "direction": "up", "distance_mm": 20}},
          "/episodes/{episode_id}/fork": {"cycle": 1}}


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    with in_process(tmp_path_factory.mktemp("auth-app"), operator_token=OP, viewer_token=VIEW) as client:
        yield client


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with live_server(tmp_path_factory.mktemp("auth"), operator_token=OP, viewer_token=VIEW, max_concurrency=0) as srv:
        yield srv


def _routes(app: TestClient) -> list[tuple[str, str]]:
    paths = app.get("/openapi.json").json()["paths"]
    out = [(m.upper(), p) for p, ops in paths.items() for m in ops]
    assert len(out) == 24
    return out


def _call(app: TestClient, method: str, path: str, token: str | None) -> int:
    url = re.sub(r"\{seq\}", "1", re.sub(r"\{\w+_id\}", "abc123", path))
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    return app.request(method, url, json=BODIES.get(path), headers=headers).status_code


def test_every_route_needs_a_token(app: TestClient) -> None:
    for method, path in _routes(app):
        for token in (None, "wrong"):
            status = _call(app, method, path, token)
            expected = 200 if (method, path) in PUBLIC else 401
            assert status == expected, (method, path, token, status)


def test_viewer_reads_and_stops_but_cannot_create_or_change_prompts(app: TestClient) -> None:
    for method, path in _routes(app):
        status = _call(app, method, path, VIEW)
        if (method, path) in OPERATOR_ONLY:
            assert status == 403, (method, path, status)
        else:
            assert status not in (401, 403), (method, path, status)


def test_operator_may_do_everything(app: TestClient) -> None:
    for method, path in _routes(app):
        assert _call(app, method, path, OP) not in (401, 403), (method, path)


def test_websocket_token_by_query_or_cookie_and_origin_checked(live: Live) -> None:
    job = live.http.post("/jobs", json={"tasks": [TASK]}, headers={"Authorization": f"Bearer {OP}"}).json()
    url = f"{live.ws_base}/ws/episodes/{job['episode_ids'][0]}"
    for suffix, headers in (("", {}), ("?token=wrong", {}), ("", {"Cookie": "motormind_token=wrong"}),
                            (f"?token={VIEW}", {"Origin": "http://evil.example"})):
        with open_ws(url + suffix, additional_headers=headers) as ws:
            _, close = collect(ws, timeout=5)
        assert close is not None and close.code == 1008, (suffix, headers)
    own = f"http://127.0.0.1:{live.settings.port}"
    for suffix, headers in ((f"?token={VIEW}", {}), ("", {"Cookie": f"motormind_token={OP}", "Origin": own})):
        with open_ws(url + suffix, additional_headers=headers) as ws, pytest.raises(TimeoutError):
            ws.recv(timeout=0.5)  # accepted: open and waiting for the (queued) episode
