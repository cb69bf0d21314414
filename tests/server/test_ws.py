"""WebSocket /ws/episodes/{id}: resume without gaps or duplicates; the slow-client rule."""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Iterator

import pytest

from harness.events import ActionStartPayload, Event
from server import wire
from tests.server.live import TASK, Live, live_server
from tests.server.wsclient import collect, open_ws, raw_ws, read_close, small_socket


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Live]:
    with live_server(tmp_path_factory.mktemp("ws"), ws_max_pending=200) as srv:
        yield srv


def test_resume_from_a_sequence_number_without_gaps_or_duplicates(live: Live) -> None:
    job = live.submit({"tasks": [TASK], "seeds": [0], "backend": {"name": "oracle", "oracle_latency_ms": 100}})
    eid = job["episode_ids"][0]
    live.wait_episode(eid, lambda e: e["status"] == "running")
    url = f"{live.ws_base}/ws/episodes/{eid}"
    with open_ws(f"{url}?since=0") as ws:
        first, _ = collect(ws, stop_after=15)
    seen = [m["event"]["seq"] for m in first if m["type"] == "event"]
    assert seen == list(range(15))
    with open_ws(f"{url}?since={seen[-1] + 1}") as ws:
        rest, close = collect(ws)
    assert close is not None and close.code == 1000
    seqs = seen + [m["event"]["seq"] for m in rest if m["type"] == "event"]
    final = live.episode(eid)
    assert rest[-1]["type"] == "status" and rest[-1]["status"] == final["status"] == "finished"
    assert seqs == list(range(final["events"]))  # no gap, no duplicate
    frames = [m for m in first + rest if m["type"] == "frame"]
    assert frames and all(m["jpeg_b64"] and m["camera"] for m in frames)
    stored = live.http.get(f"/episodes/{eid}/events", params={"limit": 5000}).json()["events"]
    live_events = [m["event"] for m in first + rest if m["type"] == "event"]
    assert live_events == stored
    with open_ws(f"{url}?since=0") as ws:  # after the end: the whole record from the store
        replay, close = collect(ws)
    assert [m["event"] for m in replay if m["type"] == "event"] == stored and close.code == 1000


def test_unknown_episode_or_bad_since_is_refused(live: Live) -> None:
    for path in ("/ws/episodes/nope", "/ws/episodes/nope?since=-1"):
        with open_ws(live.ws_base + path) as ws:
            _, close = collect(ws)
        assert close.code == 1008


def _event(eid: str, seq: int) -> dict:
    return wire.event_message(Event(episode_id=eid, seq=seq, t_wall=seq * 0.01, t_sim=0.0, kind="action_start",
                                    payload=ActionStartPayload(cycle=seq, index=0, action=f"move left {seq} mm")))


_NOISE = os.urandom(31_000)


def _frame(eid: str, seq: int, camera: str) -> dict:
    return wire.frame_message(eid, {"seq": seq, "camera": camera, "t_sim": 0.0, "t_wall": 0.0,
                                    "jpeg": _NOISE[seq % 1000: seq % 1000 + 30_000]})  # incompressible


class _Reader(threading.Thread):
    """Reads until the status message; optionally stalls once after `stall_after` messages."""

    def __init__(self, ws: object, stall_after: int = 0, stall_s: float = 0.0) -> None:
        super().__init__(daemon=True)
        self.ws, self.stall_after, self.stall_s = ws, stall_after, stall_s
        self.msgs: list[dict] = []
        self.close_code: int | None = None

    def run(self) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            while True:
                self.msgs.append(json.loads(self.ws.recv(timeout=60)))  # type: ignore[attr-defined]
                if self.msgs[-1]["type"] == "status":
                    return
                if len(self.msgs) == self.stall_after:
                    time.sleep(self.stall_s)
        except ConnectionClosed as closed:
            self.close_code = closed.rcvd.code if closed.rcvd else None

    def seqs(self, kind: str) -> list[int]:
        return [m["event"]["seq"] if kind == "event" else m["seq"] for m in self.msgs if m["type"] == kind]


@pytest.fixture()
def quiet_episode(live: Live) -> Iterator[str]:
    """A queued episode on a runner that starts nothing: only the messages a test publishes flow."""
    live.service.runner.max_concurrency = 0
    try:
        yield live.submit({"tasks": [TASK], "seeds": [9]})["episode_ids"][0]
    finally:
        live.service.runner.max_concurrency = 2
        live.service.bus.max_pending = live.settings.ws_max_pending


def _wait_for_subscribers(live: Live, eid: str, n: int, timeout: float = 30.0) -> None:
    """Wait until `n` WebSocket clients are subscribed to the episode's messages."""
    deadline = time.monotonic() + timeout
    while live.service.bus.subscribers(eid) < n:
        assert time.monotonic() < deadline, f"{live.service.bus.subscribers(eid)} of {n} clients subscribed"
        time.sleep(0.01)


def _publish(live: Live, eid: str, pairs: int, pace_s: float = 0.005) -> float:
    msgs = [[_event(eid, 2 * i), _frame(eid, 2 * i + 1, "front")] for i in range(pairs)]
    t0 = time.perf_counter()
    for pair in msgs:
        live.service.bus.publish_threadsafe(eid, pair)
        time.sleep(pace_s)
    return time.perf_counter() - t0


def test_a_slow_client_gets_coalesced_frames_but_every_event(live: Live, quiet_episode: str) -> None:
    eid = quiet_episode
    live.service.bus.max_pending = 10_000
    url = f"{live.ws_base}/ws/episodes/{eid}?since=0"
    fast = _Reader(open_ws(url))
    slow = _Reader(open_ws(url, max_queue=1, sock=small_socket(live.settings.port)), stall_after=40, stall_s=2.0)
    fast.start()
    slow.start()
    _wait_for_subscribers(live, eid, 2)
    _publish(live, eid, 400)
    live.service.bus.publish_threadsafe(eid, [wire.status_message(eid, "finished", True)])
    fast.join(60)
    slow.join(60)
    events = list(range(0, 800, 2))
    assert fast.seqs("event") == events
    assert slow.seqs("event") == events  # a slow client never loses a non-frame event
    assert len(slow.seqs("frame")) < len(fast.seqs("frame")) - 20, (len(slow.seqs("frame")), len(fast.seqs("frame")))
    assert slow.seqs("frame") == sorted(slow.seqs("frame"))  # coalesced to the latest, never reordered


def test_a_stuck_client_is_closed_with_a_reason_and_others_are_unaffected(live: Live, quiet_episode: str) -> None:
    eid = quiet_episode
    live.service.bus.max_pending = 50
    fast = _Reader(open_ws(f"{live.ws_base}/ws/episodes/{eid}?since=0"))
    stuck = raw_ws(live.settings.port, f"/ws/episodes/{eid}?since=0")
    fast.start()
    _wait_for_subscribers(live, eid, 2)
    _publish(live, eid, 300)
    live.service.bus.publish_threadsafe(eid, [wire.status_message(eid, "finished", True)])
    fast.join(60)
    close = read_close(stuck)
    stuck.close()
    assert close is not None and close[0] == 1013 and "too far behind" in close[1] and "since=" in close[1], close
    # Publishing never waited for the stuck client (it never reads: a wait would never end), and
    # the fast client got every event.
    assert fast.seqs("event") == list(range(0, 600, 2))
