"""Settings from MOTORMIND_* variables; the bus's per-subscriber rules in isolation."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from server.bus import EventBus, Overflow
from server.settings import Settings


def test_settings_read_motormind_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("MOTORMIND_PORT", "9123")
    monkeypatch.setenv("MOTORMIND_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("MOTORMIND_OPERATOR_TOKEN", "secret")
    monkeypatch.setenv("MOTORMIND_VIEWER_TOKEN", "")
    s = Settings()
    assert s.port == 9123 and s.host == "127.0.0.1" and s.loopback
    assert s.db_url == f"sqlite:///{(tmp_path / 'motormind.db').resolve()}"
    assert s.auth_enabled and s.viewer_token is None
    assert Settings(db="postgresql://u@h/db").db_url == "postgresql://u@h/db"
    monkeypatch.setenv("MOTORMIND_MAX_CONCURRENCY", "-1")
    with pytest.raises(ValueError, match="max_concurrency"):
        Settings()


def test_bus_coalesces_frames_keeps_events_and_drops_an_overflowing_subscriber() -> None:
    async def scenario() -> None:
        bus = EventBus(max_pending=3)
        a, b = bus.subscribe("ep"), bus.subscribe("ep")
        for i in range(3):
            bus.publish("ep", [{"type": "event", "seq": i, "text": ""},
                               {"type": "frame", "seq": 100 + i, "camera": "front", "text": ""}])
        got = await a.take()
        assert [m["seq"] for m in got] == [0, 1, 2, 102]  # events in order, then the latest frame
        bus.publish("ep", [{"type": "event", "seq": 3, "text": ""}])  # b now holds 4 > 3 events
        assert b.closed_reason and "too far behind" in b.closed_reason and b.overflowed.is_set()
        with pytest.raises(Overflow):
            await b.take()
        assert [m["seq"] for m in await a.take()] == [3]  # the other subscriber is unaffected
        bus.unsubscribe(a)
        bus.unsubscribe(b)
        assert bus.subscribers("ep") == 0

    asyncio.run(scenario())
