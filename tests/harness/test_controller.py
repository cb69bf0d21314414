"""The Controller on the real simulated arm: a refused command leaves the arm (joints, clock)
untouched, and a valid one reports what the arm really measured.

The Controller's own logic (the whole safety envelope, cancellation, corrections, schema errors
re-asked before anything reaches it) is tested on FakeRobot in tests/harness/test_controller_fake.py.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from harness.actions import Command, parse_proposal
from harness.controller import Controller
from harness.errors import SafetyViolation
from harness.robot import CancelToken
from harness.safety import SafetyEnvelope
from sim.robot import SimRobot


@pytest.fixture(scope="module")
def robot() -> Iterator[SimRobot]:
    r = SimRobot([("cream_cheese", "cream_cheese", 420.0, -120.0, 0.0)])
    yield r
    r.close()


def _pose(robot: SimRobot) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    s = robot.state()
    return s.tool_pos_mm, s.joints_deg, robot.sim_time()


def _cmd(*actions: dict, **defaults: object) -> Command:
    proposal = parse_proposal({"assessment": "test", "command": {"actions": list(actions), **defaults}})
    assert proposal.command is not None
    return proposal.command


@pytest.mark.parametrize(
    ("actions", "defaults", "fragment"),
    [
        ([{"type": "move", "direction": "up", "distance_mm": 20},
          {"type": "move", "direction": "left", "distance_mm": 280},
          {"type": "move", "direction": "left", "distance_mm": 280}], {}, "action 3"),
        ([{"type": "rotate", "direction": "pitch_up", "angle_deg": 80}], {}, "lean"),
    ],
)
def test_unsafe_commands_are_rejected_whole_and_nothing_moves(robot: SimRobot, actions: list[dict], defaults: dict,
                                                              fragment: str) -> None:
    controller = Controller(robot, SafetyEnvelope())
    before = _pose(robot)
    with pytest.raises(SafetyViolation) as err:
        controller.execute(_cmd(*actions, **defaults), CancelToken())
    assert fragment in str(err.value)
    assert _pose(robot) == before, "a rejected command must not move the robot at all"


def test_valid_command_runs_and_reports_measured_motion(robot: SimRobot) -> None:
    controller = Controller(robot, SafetyEnvelope())
    start = robot.state().tool_pos_mm
    outcome = controller.execute(_cmd({"type": "move", "direction": "left", "distance_mm": 40},
                                      {"type": "move", "direction": "up", "distance_mm": 30}), CancelToken())
    assert outcome.status == "completed" and len(outcome.executed) == 2
    dy = outcome.executed[0].outcome.moved_mm[1]
    assert dy == pytest.approx(40.0, abs=2.0)
    end = robot.state().tool_pos_mm
    assert math.dist(end, (start[0], start[1] + 40.0, start[2] + 30.0)) < 3.0
