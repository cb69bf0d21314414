"""A real service (uvicorn on loopback, in a thread) with the dashboard on, for browser tests."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from tests.server.live import Live, live_server


@contextmanager
def dashboard_server(data_dir: Path, **overrides: Any) -> Iterator[Live]:
    """`live_server` with the dashboard on (viser on a free loopback port) and, when an operator
    token is configured, the client authorised with it."""
    with live_server(data_dir, **{"dashboard": True, "dashboard_port": 0, **overrides}) as live:
        token = live.settings.operator_token
        if token:
            live.http.headers["Authorization"] = f"Bearer {token.get_secret_value()}"
        yield live
