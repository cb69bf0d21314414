"""A firmware error mid-episode ends the whole episode FAULTED (robot_fault) with the code shown,
and nothing re-enables the arm: the harness Episode driving XArmRobot on the fake controller."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.camera_source import StaticImageSource
from hardware.xarm.codes import CONTROLLER_ERRORS
from harness.config import EpisodeConfig
from harness.episode import Episode
from harness.events import Event
from harness.state import CameraModel
from harness.testing import ScriptedVLM
from tests.hardware.xarm.helpers import fake_api, robot
from tests.harness.fakeloop import QUIET, memory_notes, move, plan, propose

RE_ENABLING = {"clean_error", "clean_warn", "motion_enable", "set_state"}


def _camera() -> StaticImageSource:
    model = CameraModel(name="front", width=64, height=48, fx=60.0, fy=60.0, cx=32.0, cy=24.0, pose=np.eye(4),
                        mounted="fixed")
    return StaticImageSource(model, np.full((48, 64, 3), 9, np.uint8))


@pytest.mark.parametrize("code", [22, 23, 24, 31, 35, 40])
def test_an_error_mid_episode_ends_it_faulted_with_the_code(code: int) -> None:
    api = fake_api()
    arm = robot(api, cameras=[_camera()])
    script = ScriptedVLM({
        "planner": [plan(("move over there", None))],
        # each batch: two moves of 30 mm; the error arrives during the first batch
        "executor": [propose("moving", move("left", 30), move("forward", 30))],
        "verifier": [{"success": False, "reason": "not there yet"}],
        "memory": memory_notes, **QUIET,
    }, repeat_last=True)
    events: list[Event] = []
    start = len(api.call_names())
    api.inject_error(code, after_s=0.2)  # controller seconds: inside the first 30 mm move
    result = Episode(arm, script, "move over there", EpisodeConfig(), sinks=[events.append],
                     monitor_period_s=5.0).run()
    assert result.status == "failed" and result.failure == "robot_fault", result
    meaning = CONTROLLER_ERRORS[code][0]
    assert f"C{code}" in result.failure_detail and meaning[:20] in result.failure_detail, result.failure_detail
    ends = [e.payload for e in events if e.kind == "action_end"]
    assert ends and ends[-1].status == "fault"  # type: ignore[union-attr]
    calls = api.call_names()[start:]
    assert not RE_ENABLING & set(calls), calls  # the fault stays until an operator clears it
    assert api.ctl.error == code and api.ctl.state == 4
    moves_after_fault = calls[calls.index("get_err_warn_code"):] if "get_err_warn_code" in calls else calls
    assert moves_after_fault.count("set_position") <= 1  # at most the move that was running
