"""A real service (uvicorn on loopback, in a thread) with the dashboard on, for browser tests."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import uvicorn

from server.app import create_app
from server.settings import Settings
from tests.server.live import Live, free_port


@contextmanager
def dashboard_server(data_dir: Path, **overrides: Any) -> Iterator[Live]:
    port = free_port()
    settings = Settings(**{"host": "127.0.0.1", "port": port, "data_dir": data_dir, "dashboard": True,
                           "dashboard_port": 0, "max_concurrency": 2, **overrides})
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                                           timeout_graceful_shutdown=5))
    thread = threading.Thread(target=server.run, name="uvicorn", daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the test server did not start")
        time.sleep(0.02)
    token = settings.operator_token.get_secret_value() if settings.operator_token else None
    live = Live(f"http://127.0.0.1:{port}", settings, app)
    if token:
        live.http.headers["Authorization"] = f"Bearer {token}"
    try:
        yield live
    finally:
        live.http.close()
        server.should_exit = True
        thread.join(30)
