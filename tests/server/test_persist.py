"""The persister: worker event records -> typed events in the store and on the bus, in order."""

from __future__ import annotations

import json
import queue
import threading
from pathlib import Path
from typing import Any

from harness.events import ActionStartPayload, Event, parse_event
from server.runner.persist import Persister
from server.store import Store, make_engine, prepare


def _record(eid: str, seq: int) -> dict[str, Any]:
    return Event(episode_id=eid, seq=seq, t_wall=0.1 * seq, t_sim=0.0, kind="action_start",
                 payload=ActionStartPayload(cycle=1, index=seq, action=f"move left {seq} mm")).record()


def test_worker_records_are_stored_typed_and_published_and_a_bad_one_costs_only_itself(tmp_path: Path) -> None:
    engine = make_engine(f"sqlite:///{tmp_path / 'store.db'}")
    prepare(engine)
    store = Store(engine)
    job, _ = store.create_job({"tasks": ["a"]}, [("a", 0, "do a")], None, "h")
    eid = store.list_episodes(job=job.id)[0].id
    published: list[tuple[str, list[dict[str, Any]]]] = []
    persister = Persister(store, lambda ep, msgs: published.append((ep, msgs)), queue.Queue(), 0.0,
                          threading.Event(), lambda _ep: None)
    bad = {**_record(eid, 1), "payload": {"cycle": 1, "index": 1, "acton": "typo"}}
    persister._handle([(eid, "event", _record(eid, 0)), (eid, "event", bad), (eid, "event", _record(eid, 2))])
    stored = store.events(eid)
    assert [e.seq for e in stored] == [0, 2] and stored[1] == parse_event(_record(eid, 2))
    assert isinstance(stored[1].payload, ActionStartPayload) and stored[1].payload.action == "move left 2 mm"
    [(ep, msgs)] = published
    assert ep == eid and [m["seq"] for m in msgs] == [0, 2]
    assert json.loads(msgs[1]["text"])["event"] == _record(eid, 2)  # the wire carries the same record
    engine.dispose()
