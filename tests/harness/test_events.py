import threading

from harness.events import EVENT_KINDS, EventLog


def test_sequence_numbers_are_dense_across_threads() -> None:
    seen: list[int] = []
    log = EventLog("ep", lambda: 1.5, [lambda e: seen.append(e.seq)])
    threads = [threading.Thread(target=lambda: [log.emit("alert", n=i) for i in range(200)]) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(seen) == list(range(800)) and [e.seq for e in log.events] == list(range(800))
    assert all(e.t_sim == 1.5 and e.episode_id == "ep" for e in log.events)


def test_nothing_is_recorded_or_sent_after_close() -> None:
    sent: list[str] = []
    log = EventLog("ep", lambda: 0.0, [lambda e: sent.append(e.kind)])
    log.emit("episode_end")
    log.close()
    log.emit("alert", late=True)
    assert sent == ["episode_end"] and len(log.events) == 1 and log.closed
    assert "scene_description" in EVENT_KINDS and "scene_poses" in EVENT_KINDS
