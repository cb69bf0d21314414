"""A stored event this version cannot read is a named error, never a traceback: REST answers
with a JSON detail naming the row, the WebSocket replays what precedes it and closes 1011."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import update

from harness.event_payloads import OperatorCommandPayload
from harness.events import Event
from server.store.models import EventRow
from tests.server.live import TASK, live_server
from tests.server.wsclient import collect, open_ws


def test_an_unreadable_stored_event_is_reported_by_name(tmp_path: Path) -> None:
    with live_server(tmp_path, max_concurrency=0) as live:  # the episode stays queued; we write its log
        episode_id = live.submit({"tasks": [TASK], "seeds": [0]})["episode_ids"][0]
        store = live.service.store
        store.add_events([Event(episode_id=episode_id, seq=i, t_wall=0.1 * i, t_sim=0.0, kind="operator_command",
                                payload=OperatorCommandPayload(command="stop", text=f"note {i}")) for i in range(3)])
        with store.session() as s, s.begin():  # a row no model of this version accepts
            s.execute(update(EventRow).where(EventRow.episode_id == episode_id, EventRow.seq == 1)
                      .values(payload={"kind": "operator_command", "command": "stop", "bogus": 1}))

        r = live.http.get(f"/episodes/{episode_id}/events")
        assert r.status_code == 500 and r.headers["content-type"].startswith("application/json")
        detail = r.json()["detail"]
        assert f"stored event 1 (operator_command, schema version 2) of episode {episode_id}" in detail
        assert "limit=1" in detail
        ok = live.http.get(f"/episodes/{episode_id}/events", params={"limit": 1})
        assert ok.status_code == 200 and [e["seq"] for e in ok.json()["events"]] == [0]

        with open_ws(f"{live.ws_base}/ws/episodes/{episode_id}") as ws:
            messages, close = collect(ws, timeout=10)
        assert [m["event"]["seq"] for m in messages if m["type"] == "event"] == [0]
        assert close is not None and close.code == 1011 and "stored event 1" in close.reason
