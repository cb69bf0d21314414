"""Firmware error codes injected mid-action end it FAULTED with the code shown; nothing clears them."""

from __future__ import annotations

import pytest

from hardware.xarm.codes import controller_error
from harness.controller import Controller
from harness.errors import SafetyViolation
from harness.robot import CancelToken, TranslateStep
from tests.hardware.xarm.helpers import command, config, fake_api, robot

CODES = [22, 23, 24, 31, 35, 40, 11, 16, 1]  # self-collision, joint limit, overspeed, collision, boundary, no IK, servos, e-stop button
NEVER_BY_ITSELF = {"clean_error", "clean_warn", "motion_enable"}


@pytest.mark.parametrize("code", CODES)
def test_an_error_mid_batch_faults_the_action_and_stays(code: int) -> None:
    api = fake_api()
    r = robot(api)
    start = len(api.calls)
    controller = Controller(r, r.config.envelope)
    api.inject_error(code, after_s=0.3)  # inside the first move (about 1.5 s of controller time)
    out = controller.execute(command({"type": "move", "direction": "down", "distance_mm": 150},
                                     {"type": "move", "direction": "left", "distance_mm": 40}), CancelToken())
    assert out.status == "fault" and out.dropped == ["move left 40 mm"]
    assert f"C{code}" in out.message and controller_error(code).split(":")[0] in out.message
    assert r.state().fault is not None and f"C{code}" in r.state().fault  # type: ignore[operator]
    after = api.calls[start:]
    assert [c.name for c in api.motion_calls() if c in after] == ["set_position"]
    assert not NEVER_BY_ITSELF & {c.name for c in after}
    assert not [c for c in after if c.name == "set_state" and c.args[:1] != (4,) and c.kwargs.get("state", 4) != 4]
    # the next command is refused before anything is sent, and the fault is still there later
    with pytest.raises(SafetyViolation, match=f"C{code}"):
        controller.execute(command({"type": "move", "direction": "up", "distance_mm": 10}), CancelToken())
    refused = r.execute(TranslateStep((0.0, 0.0, 10.0), 50.0), CancelToken())
    assert refused.status == "fault" and "nothing sent" in refused.message
    assert sum(c.name == "set_position" for c in api.calls[start:]) == 1
    assert api.ctl.error == code


def test_the_boundary_itself_stops_the_arm_with_c35() -> None:
    r = robot()
    out = r.execute(TranslateStep((0.0, 0.0, 300.0), 200.0), CancelToken())  # z 360 -> 660: over the 600 fence
    assert out.status == "fault" and "C35 Safety Boundary Limit" in out.message
    assert r.state().tool_pos_mm[2] <= 605.0  # stopped where it crossed (one 20 ms slice)


def test_a_refused_command_is_an_api_code_fault() -> None:
    api = fake_api()
    r = robot(api)
    api.set_mode(0)  # a configuration change behind the adapter's back: state 5, motion refused (-2)
    out = r.execute(TranslateStep((0.0, 10.0, 0.0), 50.0), CancelToken())
    assert out.status == "fault" and "API code -2" in out.message


def test_reenable_is_explicit_and_clears() -> None:
    api = fake_api()
    r = robot(api)
    api.inject_error(31)
    assert r.execute(TranslateStep((0.0, 10.0, 0.0), 50.0), CancelToken()).status == "fault"
    r.reenable()
    assert r.state().fault is None and api.ctl.error == 0
    assert r.execute(TranslateStep((0.0, 10.0, 0.0), 50.0), CancelToken()).status == "completed"


def test_a_move_past_its_deadline_is_stopped_and_faults() -> None:
    api = fake_api(speedup=0.05)  # the arm crawls: the 40 mm move would take ~10 s of wall time
    r = robot(api, config(deadline_factor=1.0, deadline_margin_s=0.2))
    out = r.execute(TranslateStep((0.0, 40.0, 0.0), 100.0), CancelToken())
    assert out.status == "fault" and "did not finish" in out.message
    assert api.calls[-1].name != "set_position" and any(c.name == "set_state" and c.args == (4,) for c in api.calls)
    assert api.ctl.state == 4 and not api.ctl.queue
