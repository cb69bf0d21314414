"""A real uvicorn on loopback, in a thread, around `create_app(settings)`; small HTTP/WS helpers."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import uvicorn
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import Settings


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Live:
    def __init__(self, base: str, settings: Settings, app: Any) -> None:
        self.base, self.settings, self.app = base, settings, app
        self.ws_base = base.replace("http://", "ws://")
        self.http = httpx.Client(base_url=base, timeout=30)

    @property
    def service(self) -> Any:
        return self.app.state.service

    def submit(self, body: dict[str, Any], **headers: str) -> dict[str, Any]:
        r = self.http.post("/jobs", json=body, headers=headers)
        assert r.status_code in (200, 201), r.text
        return r.json()  # type: ignore[no-any-return]

    def episode(self, episode_id: str) -> dict[str, Any]:
        r = self.http.get(f"/episodes/{episode_id}")
        assert r.status_code == 200, r.text
        return r.json()  # type: ignore[no-any-return]

    def wait_episode(self, episode_id: str, pred: Callable[[dict[str, Any]], bool], timeout: float = 60) -> dict[str, Any]:
        return wait_for(lambda: self.episode(episode_id), pred, timeout, f"episode {episode_id}")

    def wait_job(self, job_id: str, statuses: tuple[str, ...], timeout: float = 120) -> dict[str, Any]:
        return wait_for(lambda: self.http.get(f"/jobs/{job_id}").json(), lambda j: j["status"] in statuses,
                        timeout, f"job {job_id} to be {statuses}")


def wait_for(get: Callable[[], Any], pred: Callable[[Any], bool], timeout: float, what: str) -> Any:
    deadline = time.monotonic() + timeout
    value = get()
    while not pred(value):
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}; last: {value}")
        time.sleep(0.05)
        value = get()
    return value


@contextmanager
def live_server(data_dir: Path, **overrides: Any) -> Iterator[Live]:
    port = free_port()
    settings = Settings(**{"host": "127.0.0.1", "port": port, "data_dir": data_dir, "dashboard": False,
                           "max_concurrency": 2, **overrides})
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                                           timeout_graceful_shutdown=5, ws_per_message_deflate=settings.ws_compression))
    thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the test server did not start")
        time.sleep(0.02)
    live = Live(f"http://127.0.0.1:{port}", settings, app)
    try:
        yield live
    finally:
        live.http.close()
        server.should_exit = True
        thread.join(30)


@contextmanager
def in_process(data_dir: Path, **overrides: Any) -> Iterator[TestClient]:
    """The app in this process through FastAPI's TestClient (lifespan included, no socket): for
    validation and auth tests. Use `live_server` for what needs a real socket (WebSocket
    streaming, proxies, worker processes talking back)."""
    settings = Settings(**{"host": "127.0.0.1", "port": 8000, "data_dir": data_dir, "dashboard": False,
                           "max_concurrency": 0, **overrides})
    with TestClient(create_app(settings), base_url="http://127.0.0.1:8000") as client:
        yield client


SLOW_ORACLE = {"name": "oracle", "oracle_latency_ms": 250}
TASK = "put_ketchup_in_basket"
