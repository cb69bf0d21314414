"""Issue 9 item 7: a browser that connects while nothing changes still gets the episode list."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import msgspec
import pytest
import viser
from viser._messages import ViewerCameraMessage
from websockets.sync.client import connect
from websockets.sync.connection import Connection

from web.dashboard import SECRET_HEADER, Dashboard, start_dashboard
from web.operator_panel import NO_EPISODES

PROTOCOL = f"viser-v{viser.__version__}"
EPISODES = [{"id": f"ep{i}", "job_id": "j", "task": "put_ketchup_in_basket", "status": "finished", "success": True}
            for i in range(3)]


class QuietControl:
    """A service whose episode list never changes."""

    def tasks(self) -> list[dict[str, Any]]:
        return [{"id": "put_ketchup_in_basket", "instruction": "put the ketchup in the basket"}]

    def backends(self) -> list[str]:
        return ["oracle"]

    def endpoints(self) -> list[dict[str, Any]]:
        return []

    def episodes(self, limit: int = 50) -> list[dict[str, Any]]:
        return [dict(e) for e in EPISODES[:limit]]

    def episode(self, episode_id: str) -> dict[str, Any] | None:
        return next((dict(e) for e in EPISODES if e["id"] == episode_id), None)

    def events(self, episode_id: str, since: int = 0, limit: int = 1000) -> list[dict[str, Any]]:
        return []

    def frame(self, episode_id: str, seq: int, camera: str) -> bytes | None:
        return None

    def subscribe(self, episode_id: str, since: int, on_message: Callable[[dict[str, Any]], None]) -> Callable[[], None]:
        return lambda: None

    def launch(self, task: str, seed: int, backend: dict[str, Any], clock: str, ablations: list[str]) -> str:
        raise NotImplementedError

    def stop(self, episode_id: str) -> str:
        raise NotImplementedError

    def estop(self, episode_id: str) -> str:
        raise NotImplementedError

    def prompt(self, episode_id: str, text: str) -> str:
        raise NotImplementedError

    def mark_outcome(self, episode_id: str, success: bool) -> str:
        raise NotImplementedError


@pytest.fixture
def dash() -> Iterator[Dashboard]:
    d = start_dashboard(QuietControl(), port=0)  # type: ignore[arg-type]
    try:
        yield d
    finally:
        d.stop()


@contextmanager
def _client(dash: Dashboard) -> Iterator[Connection]:
    """A viser client through the proxy's door: viser counts it connected after its first camera message."""
    with connect(f"ws://127.0.0.1:{dash.port}/", subprotocols=[PROTOCOL],  # type: ignore[list-item]
                 additional_headers={SECRET_HEADER: dash.secret}, max_size=None, open_timeout=10) as ws:
        camera = ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(1.0, 1.0, 1.0), fov=1.0, near=0.01,
                                     far=100.0, image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0),
                                     up_direction=(0.0, 0.0, 1.0))
        ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        yield ws


def _replay_options(dash: Dashboard, known: set[int], timeout: float = 20) -> tuple[int, tuple[str, ...]]:
    """The replay picker of the one view not in `known`, once it lists episodes (or at the timeout)."""
    deadline = time.monotonic() + timeout
    while True:
        new = [cid for cid in list(dash.views) if cid not in known]
        if new:
            options = tuple(dash.views[new[0]].controls.replay_pick.options)
            if options != (NO_EPISODES,) or time.monotonic() > deadline:
                return new[0], options
        elif time.monotonic() > deadline:
            raise AssertionError("the client never got a view")
        time.sleep(0.05)


def test_a_client_that_connects_during_an_idle_period_gets_the_episode_list(dash: Dashboard) -> None:
    with _client(dash):
        first, options = _replay_options(dash, set())
        assert len(options) == 3 and all("ep" in o for o in options)
        time.sleep(1.5)  # at least one refresh period in which nothing changes
        with _client(dash):
            _, later = _replay_options(dash, {first}, timeout=5)
            assert later == options  # not "(no stored episodes)"
