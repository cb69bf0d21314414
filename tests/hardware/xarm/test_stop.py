"""A Monitor STOP mid-batch lets the running move finish and sends nothing more; an operator's
emergency stop sends set_state(4) at once and the adapter refuses motion until re-enabled."""

from __future__ import annotations

import threading

import pytest

from hardware.xarm.robot import ESTOP_FAULT
from harness.controller import CommandOutcome, Controller
from harness.errors import SafetyViolation
from harness.operator import OperatorChannel
from harness.robot import ActionOutcome, CancelToken, TranslateStep, WaitStep
from tests.hardware.xarm.helpers import command, fake_api, robot, wait_for

BATCH = ({"type": "move", "direction": "left", "distance_mm": 60}, {"type": "move", "direction": "down", "distance_mm": 40},
         {"type": "gripper", "state": "close"})


def _run_in_thread(fn: object) -> tuple[threading.Thread, list[object]]:
    out: list[object] = []
    t = threading.Thread(target=lambda: out.append(fn()))  # type: ignore[operator]
    t.start()
    return t, out


def test_monitor_stop_mid_batch_lets_the_move_finish_and_sends_nothing_more() -> None:
    api = fake_api(speedup=4.0)
    r = robot(api)
    controller, cancel = Controller(r, r.config.envelope), CancelToken()
    y0 = r.state().tool_pos_mm[1]
    start, first = len(api.motion_calls()), len(api.calls)
    t, out = _run_in_thread(lambda: controller.execute(command(*BATCH), cancel))
    wait_for(lambda: api.ctl.state == 1)  # the first move is running
    cancel.cancel("monitor: STOP (the bowl moved)")
    t.join(10)
    result = out[0]
    assert isinstance(result, CommandOutcome) and result.status == "cancelled"
    assert result.dropped == ["move down 40 mm", "gripper close"]
    assert result.executed[0].outcome.status == "completed" and "the move finished" in result.executed[0].outcome.message
    assert [c.name for c in api.motion_calls()[start:]] == ["set_position"]
    assert abs(r.state().tool_pos_mm[1] - (y0 + 60)) < 1.0  # the move was not cut short
    assert "set_state" not in api.call_names()[first:]  # an ordinary stop sends nothing at all


def test_emergency_stop_mid_move_sends_set_state_4_and_refuses_motion() -> None:
    api = fake_api(speedup=2.0)
    r = robot(api)
    operator, cancel = OperatorChannel(), CancelToken()
    operator.bind(r.halt)
    operator.set_active(cancel)
    controller = Controller(r, r.config.envelope)
    start = len(api.calls)
    t, out = _run_in_thread(lambda: controller.execute(command(*BATCH), cancel))
    wait_for(lambda: api.ctl.state == 1)
    y_mid = r.state().tool_pos_mm[1]
    operator.emergency_stop()
    t.join(10)
    result = out[0]
    assert isinstance(result, CommandOutcome) and result.status == "cancelled"
    names = [c.name for c in api.calls[start:]]
    assert names.count("set_position") == 1 and names.index("set_state") > names.index("set_position")
    assert [c.args for c in api.calls[start:] if c.name == "set_state"] == [(4,)]
    assert api.ctl.state == 4 and not api.ctl.queue
    assert r.state().tool_pos_mm[1] - y_mid < 30.0  # it stopped, well short of +60
    assert r.state().fault == ESTOP_FAULT
    # refused until an operator re-enables: nothing is sent
    with pytest.raises(SafetyViolation, match="emergency stop"):
        controller.execute(command({"type": "move", "direction": "up", "distance_mm": 10}), CancelToken())
    refused = r.execute(TranslateStep((0.0, 0.0, 10.0), 50.0), CancelToken())
    assert refused.status == "fault" and "nothing sent" in refused.message
    assert [c.name for c in api.motion_calls()].count("set_position") == 1
    assert not {"clean_error", "motion_enable"} & {c.name for c in api.calls[start:]}
    r.reenable()
    assert r.state().fault is None
    assert r.execute(TranslateStep((0.0, 0.0, 10.0), 50.0), CancelToken()).status == "completed"


def test_halt_during_a_wait_and_stop_during_a_wait() -> None:
    r = robot()
    cancel = CancelToken()
    t, out = _run_in_thread(lambda: r.execute(WaitStep(5.0), cancel))
    cancel.cancel("operator stop")
    t.join(5)
    assert isinstance(out[0], ActionOutcome) and out[0].status == "cancelled"
    assert not r.api.motion_calls()
