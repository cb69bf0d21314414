"""Issue 9 items 3 and 4: hostile web pages (cross-site writes, DNS rebinding) and tokens in logs."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import uvicorn
from fastapi.testclient import TestClient
from pydantic import SecretStr
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from server.app import create_app
from server.settings import Settings
from tests.server.live import TASK, free_port
from tests.server.test_security_input import client, make_client

__all__ = ["client"]
EVIL = "http://evil.example"


def _queued_job(client: TestClient) -> tuple[str, str]:
    job = client.post("/jobs", json={"tasks": [TASK], "seeds": [0]}).json()
    return job["id"], job["episode_ids"][0]


def test_unknown_host_is_refused_loopback_names_are_served(tmp_path: Path, client: TestClient) -> None:
    assert client.get("/health", headers={"Host": "evil.example"}).status_code == 421
    assert client.get("/health", headers={"Host": "evil.example:8000"}).status_code == 421
    assert client.get("/health", headers={"Host": "127.0.0.1.evil.example"}).status_code == 421
    for host in ("127.0.0.1:8000", "localhost:8000", "[::1]:8000", "LOCALHOST"):
        assert client.get("/health", headers={"Host": host}).status_code == 200, host
    with make_client(tmp_path / "named", allowed_hosts=["robots.lan"]) as named:
        assert named.get("/health", headers={"Host": "robots.lan:8000"}).status_code == 200
        assert named.get("/health", headers={"Host": "other.lan"}).status_code == 421


def test_a_rebound_page_cannot_post_even_with_a_matching_origin(client: TestClient) -> None:
    job_id, _ = _queued_job(client)
    r = client.post(f"/jobs/{job_id}/cancel", headers={"Host": "evil.example:8000", "Origin": "http://evil.example:8000"})
    assert r.status_code == 421
    assert client.get(f"/jobs/{job_id}").json()["status"] == "queued"


@pytest.mark.parametrize("path", ["/jobs/{job}/cancel", "/jobs/{job}/resume", "/episodes/{ep}/stop",
                                  "/episodes/{ep}/estop", "/episodes/{ep}/prompt", "/jobs"])
@pytest.mark.parametrize("headers", [
    {"Origin": EVIL},
    {"Origin": "null"},
    {"Sec-Fetch-Site": "cross-site"},
    {"Sec-Fetch-Site": "same-site", "Origin": "http://127.0.0.1:8000"},
    {"Content-Type": "application/x-www-form-urlencoded"},
    {"Content-Type": "text/plain"},
    {"Content-Type": "multipart/form-data; boundary=x"},
], ids=["origin", "null-origin", "fetch-cross-site", "fetch-same-site", "form", "text", "multipart"])
def test_cross_site_writes_are_refused_without_tokens(client: TestClient, path: str, headers: dict[str, str]) -> None:
    job_id, ep = _queued_job(client)
    url = path.format(job=job_id, ep=ep)
    body = "a=1" if "Content-Type" in headers else None
    r = client.post(url, headers=headers, content=body)
    assert r.status_code in (403, 415), (url, headers, r.status_code, r.text)
    assert client.get(f"/jobs/{job_id}").json()["status"] == "queued"


def test_a_form_can_not_smuggle_a_json_job(client: TestClient) -> None:
    before = len(client.get("/jobs").json())
    r = client.post("/jobs", content='{"tasks": ["' + TASK + '"]}', headers={"Content-Type": "text/plain"})
    assert r.status_code == 415
    assert len(client.get("/jobs").json()) == before


def test_same_origin_and_non_browser_clients_still_write(client: TestClient) -> None:
    job_id, _ = _queued_job(client)
    same = {"Origin": "http://127.0.0.1:8000", "Sec-Fetch-Site": "same-origin"}
    assert client.post(f"/jobs/{job_id}/cancel", headers=same).status_code == 200
    assert client.post(f"/jobs/{job_id}/resume").status_code == 200  # curl/httpx: no Origin, no body
    assert client.post("/jobs", json={"tasks": [TASK]}, headers={"Sec-Fetch-Site": "none"}).status_code == 201


def test_websocket_with_a_foreign_host_is_refused(client: TestClient) -> None:
    _, ep = _queued_job(client)
    from starlette.websockets import WebSocketDisconnect

    client.app.state.service.store.finish_episode(ep, "finished", True, None)  # type: ignore[attr-defined]
    with client.websocket_connect(f"/ws/episodes/{ep}", headers={"Host": "127.0.0.1:8000"}) as ws:
        assert ws.receive_json()["type"] == "status"  # a loopback Host is served
    with pytest.raises(WebSocketDisconnect) as refused, \
            client.websocket_connect(f"/ws/episodes/{ep}", headers={"Host": "evil.example"}) as ws:
        ws.receive_json()
    assert "Host" in refused.value.reason


# ---- item 4: tokens never reach a log -------------------------------------------------------
class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(record.getMessage())


@pytest.fixture
def logged_server(tmp_path: Path) -> Iterator[tuple[str, _Collect]]:
    port = free_port()
    settings = Settings(host="127.0.0.1", port=port, data_dir=tmp_path / "data", dashboard=False, max_concurrency=0,
                        operator_token=SecretStr("op-very-secret"), viewer_token=SecretStr("view-very-secret"))
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="info",
                                           access_log=True))
    collect = _Collect()
    loggers = [logging.getLogger(n) for n in ("uvicorn.access", "uvicorn.error", "motormind")]
    for lg in loggers:
        lg.addHandler(collect)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.02)
    try:
        yield f"127.0.0.1:{port}", collect
    finally:
        server.should_exit = True
        thread.join(10)
        for lg in loggers:
            lg.removeHandler(collect)


def test_tokens_in_urls_are_redacted_from_the_access_and_error_logs(logged_server: tuple[str, _Collect]) -> None:
    addr, collect = logged_server
    httpx.get(f"http://{addr}/dashboard/?token=view-very-secret&x=1")
    httpx.get(f"http://{addr}/jobs?token=op-very-secret")
    for token in ("op-very-secret", "view-very-secret"):
        try:
            with connect(f"ws://{addr}/ws/episodes/abc?since=0&token={token}", open_timeout=5) as ws, \
                    pytest.raises(ConnectionClosed):
                ws.recv(timeout=5)
        except InvalidStatus:
            pass
    deadline = time.monotonic() + 5
    while sum("token=" in line for line in collect.lines) < 4 and time.monotonic() < deadline:
        time.sleep(0.05)
    text = "\n".join(collect.lines)
    assert sum("token=" in line for line in collect.lines) >= 4, text  # the URLs were logged ...
    assert "very-secret" not in text, text  # ... without their tokens
    assert "token=REDACTED" in text
