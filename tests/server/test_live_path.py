"""The dashboard stream's way out of the worker (server/runner/live_link.py) and through the bus
(server/bus.py): the latest message per key wins at every hop, so a slow reader gets fewer frames,
never a backlog; only subscribers that asked for the stream get it; a late viewer gets the latest."""

from __future__ import annotations

import asyncio
import queue
from typing import Any

import pytest

from server.bus import EventBus, live_message
from server.runner.live_link import LiveLink, LiveMarker
from sim.live_stream import StreamSettingsError


def frame(camera: str, index: int) -> dict[str, Any]:
    return {"kind": "frame", "camera": camera, "index": index, "jpeg": b"\xff\xd8"}


def drain(fifo: queue.Queue[Any], link: LiveLink) -> list[Any]:
    """What the worker's sender would send, in order."""
    sent = []
    while not fifo.empty():
        item = fifo.get_nowait()
        if isinstance(item, LiveMarker):
            item = link.take(item)
        if item is not None:
            sent.append(item)
    return sent


def test_the_worker_sends_the_latest_frame_per_camera_in_its_place_in_the_queue() -> None:
    fifo: queue.Queue[Any] = queue.Queue()
    link = LiveLink(fifo)
    fifo.put(("event", {"seq": 0}))
    for i in range(5):  # a burst while the pipe is busy
        link.put("frame:front", frame("front", i))
        link.put("frame:side", frame("side", i))
    fifo.put(("event", {"seq": 1}))
    sent = drain(fifo, link)
    assert sent == [("event", {"seq": 0}), ("live", frame("front", 4)), ("live", frame("side", 4)),
                    ("event", {"seq": 1})]
    assert link.replaced == 8
    link.put("frame:front", frame("front", 5))  # once sent, a slot takes the next frame afresh
    assert drain(fifo, link) == [("live", frame("front", 5))]


def test_a_stream_request_before_the_robot_exists_applies_when_it_does() -> None:
    from sim.robot import SimRobot

    fifo: queue.Queue[Any] = queue.Queue()
    link = LiveLink(fifo)
    link.request('{"width": 64, "height": 48}')  # the worker is still building the scene
    with SimRobot([("butter", "butter", 420, 150, 0)]) as robot:
        stream = robot.live_stream(link.put)
        link.attach(stream)
        assert stream.active and stream.settings.size == (64, 48)
        link.request("off")
        assert not stream.active
        with pytest.raises(StreamSettingsError, match="width=5"):
            link.request('{"width": 5}')
        with pytest.raises(StreamSettingsError, match="fields: frame_hz"):
            link.request('{"fps": 5}')
        stats = link.detach()
    assert stats["watched_s"] > 0 and {"images", "replaced_before_sending"} <= set(stats)
    assert LiveLink(fifo).detach() == {}  # a worker whose episode never got a stream


def test_the_bus_gives_the_stream_only_to_live_subscribers_latest_first_and_to_late_ones_too() -> None:
    async def scenario() -> None:
        bus = EventBus(max_pending=3)
        plain, dash = bus.subscribe("ep"), bus.subscribe("ep", live=True)
        for i in range(10):  # more than max_pending: stream messages never overflow a subscriber
            bus.publish("ep", [live_message(frame("front", i)), live_message({"kind": "poses", "index": i})])
        bus.publish("ep", [{"type": "event", "seq": 0, "text": ""}])
        got = await dash.take()
        assert [m["type"] for m in got] == ["event", "live", "live"] and dash.closed_reason is None
        assert [(m["key"], m["data"]["index"]) for m in got[1:]] == [("frame:front", 9), ("poses", 9)]
        assert [m["type"] for m in await plain.take()] == ["event"]
        late = bus.subscribe("ep", live=True)  # the scene may stand still now: the latest comes at once
        assert sorted(m["key"] for m in await late.take()) == ["frame:front", "poses"]
        bus.publish("ep", [{"type": "status", "status": "finished", "text": ""}])
        after = bus.subscribe("ep", live=True)
        assert not after.lives  # the episode ended: its stream is forgotten
        with pytest.raises(ValueError, match="frame or poses"):
            live_message({"kind": "video"})

    asyncio.run(scenario())
