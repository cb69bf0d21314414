"""Issue 9: an operator stop ends the episode within 100 ms whatever a model call is doing; the
call is abandoned and recorded as discarded (FakeRobot + ScriptedVLM, no MuJoCo)."""

from __future__ import annotations

import threading
import time

import pytest

from harness.operator import OperatorChannel
from harness.result import EpisodeResult
from harness.testing import FakeRobot, ScriptedVLM
from tests.harness.fakeloop import QUIET, Recorder, episode, field, memory_notes, move, plan, propose


@pytest.mark.parametrize("command", ["stop", "estop"])
def test_stop_ends_the_episode_while_the_executor_call_is_still_blocked(command: str) -> None:
    vlm = ScriptedVLM({"planner": [plan(("grasp the cheese", None))], "executor": [propose("go", move("left", 30))],
                       "verifier": [{"success": False, "reason": "stopped"}], "memory": memory_notes, **QUIET},
                      repeat_last=True)
    gate = vlm.gate("executor")  # the model call never answers until the test releases it
    operator, rec = OperatorChannel(), Recorder()
    ep = episode(FakeRobot(), vlm, sink=rec, operator=operator)
    out: list[EpisodeResult] = []
    runner = threading.Thread(target=lambda: out.append(ep.run()), daemon=True)
    runner.start()
    try:
        assert vlm.wait_for_calls("executor", 1), "the executor was never asked"
        t0 = time.monotonic()
        operator.stop("operator stop") if command == "stop" else operator.emergency_stop()
        runner.join(5)
        elapsed = time.monotonic() - t0
        assert out, "the episode did not end while its model call was blocked"
        assert vlm.in_flight("executor") == 1  # it ended with the call still in flight
        assert elapsed < 0.1, f"the episode took {elapsed * 1000:.0f} ms to end after the stop"
        result = out[0]
        assert result.status == "stopped"
        assert result.failure == ("operator_stop" if command == "stop" else "emergency_stop")
        calls = [e for e in rec.events if e.kind == "vlm_call" and field(e, "role") == "executor"]
        assert len(calls) == 1 and field(calls[0], "discarded") and not field(calls[0], "ok")
        assert "abandoned" in field(calls[0], "error")
    finally:
        gate.set()
    assert vlm.in_flight("executor") == 0 or not runner.is_alive()
    time.sleep(0.05)
    assert [e.kind for e in rec.events][-1] == "episode_end"  # the late answer is not recorded after the end
