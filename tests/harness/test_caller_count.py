"""The episode's count of model calls equals the calls its log records, even when a background
call (the Monitor's, the memory writer's) is still in flight as the episode ends."""

from __future__ import annotations

from harness.caller import RoleCaller
from harness.events import EventLog
from harness.memory_writer import MemoryWriter
from harness.testing import ScriptedVLM
from tests.harness.fakeloop import Recorder


def _writer(vlm: ScriptedVLM) -> tuple[RoleCaller, MemoryWriter, Recorder]:
    rec = Recorder()
    log = EventLog("ep", lambda: 0.0, [rec])
    caller = RoleCaller(vlm, log)
    return caller, MemoryWriter(caller, log, "task"), rec


def test_a_finished_call_is_counted_once_with_its_event() -> None:
    vlm = ScriptedVLM({"memory": [{"note": "one"}]})
    caller, writer, rec = _writer(vlm)
    try:
        writer.request(["line a"], ["step"], "task")
        assert rec.wait(lambda evs: any(e.kind == "memory_note" for e in evs))
    finally:
        writer.close()
    assert caller.calls == 1 == sum(e.kind == "vlm_call" for e in rec.events)


def test_a_call_in_flight_when_the_caller_is_sealed_is_neither_counted_nor_recorded() -> None:
    vlm = ScriptedVLM({"memory": [{"note": "late"}]})
    gate = vlm.gate("memory")
    caller, writer, rec = _writer(vlm)
    try:
        writer.request(["line a"], ["step"], "task")
        assert vlm.wait_for_calls("memory", 1)
        caller.seal()  # what Episode.run does just before it builds its result
        gate.set()
        assert rec.wait(lambda evs: any(e.kind == "memory_note" for e in evs))
    finally:
        writer.close()
    assert vlm.count("memory") == 1 and vlm.in_flight("memory") == 0
    assert caller.calls == 0 and not any(e.kind == "vlm_call" for e in rec.events)
