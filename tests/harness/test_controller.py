"""The Controller on the real simulated arm: bad commands are refused whole, before any motion."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from harness.actions import Command, parse_proposal
from harness.config import Budgets, EpisodeConfig
from harness.controller import Controller
from harness.episode import Episode
from harness.errors import ActionValidationError, SafetyViolation
from harness.events import ActionStartPayload, ProposalRejectedPayload
from harness.robot import CancelToken
from harness.safety import SafetyEnvelope
from harness.vlm.replay import ReplayVLM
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
    "action",
    [
        {"type": "move", "direction": "left", "distance_mm": float("nan")},
        {"type": "move", "direction": "left", "distance_mm": -10},
        {"type": "move", "direction": "left", "distance_mm": 0},
        {"type": "move", "direction": "diagonal", "distance_mm": 10},
    ],
)
def test_schema_errors_never_reach_the_robot(robot: SimRobot, action: dict) -> None:
    before = _pose(robot)
    with pytest.raises(ActionValidationError):
        _cmd(action)
    assert _pose(robot) == before


@pytest.mark.parametrize(
    ("actions", "defaults", "fragment"),
    [
        ([{"type": "move", "direction": "forward", "distance_mm": 5000}], {}, "limit per move"),
        ([{"type": "move", "direction": "down", "distance_mm": 200},
          {"type": "move", "direction": "down", "distance_mm": 200}], {}, "leaves the workspace"),
        ([{"type": "move", "direction": "up", "distance_mm": 20},
          {"type": "move", "direction": "left", "distance_mm": 280},
          {"type": "move", "direction": "left", "distance_mm": 280}], {}, "action 3"),
        ([{"type": "move", "direction": "up", "distance_mm": 20}], {"speed_mm_s": 900}, "exceeds the cap"),
        ([{"type": "rotate", "direction": "pitch_up", "angle_deg": 80}], {}, "lean"),
        ([{"type": "rotate", "direction": "yaw_left", "angle_deg": 120}], {}, "limit per rotation"),
        ([{"type": "gripper", "state": "open", "width_mm": 200}], {}, "exceeds the gripper"),
        ([{"type": "wait", "seconds": 60}], {}, "limit"),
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


def test_a_cancelled_token_drops_every_pending_action(robot: SimRobot) -> None:
    controller = Controller(robot, SafetyEnvelope())
    token = CancelToken()
    token.cancel("monitor STOP")
    before = _pose(robot)
    outcome = controller.execute(_cmd({"type": "move", "direction": "down", "distance_mm": 30},
                                      {"type": "gripper", "state": "close"}), token)
    assert outcome.status == "cancelled" and outcome.executed == [] and len(outcome.dropped) == 2
    assert _pose(robot)[:2] == before[:2]


def test_episode_sends_a_refused_command_back_as_a_correction(robot: SimRobot) -> None:
    records = [
        {"role": "planner", "value": {"subgoals": [{"description": "move a little left", "success_criterion": "moved"}]}},
        {"role": "executor", "value": {"assessment": "go far", "command": {"actions": [
            {"type": "move", "direction": "left", "distance_mm": 20},
            {"type": "move", "direction": "forward", "distance_mm": 5000}]}}},
        {"role": "executor", "value": {"assessment": "shorter", "done": True, "command": {"actions": [
            {"type": "move", "direction": "left", "distance_mm": 20}]}}},
        {"role": "verifier", "value": {"success": True, "reason": "moved"}},
        {"role": "verifier", "value": {"success": True, "reason": "done"}},
    ]
    backend = ReplayVLM.from_records(records)
    seen: list[str] = []
    config = EpisodeConfig(budgets=Budgets(cycles_per_attempt=4))
    episode = Episode(robot, backend, "move left", config, sim_clock=robot.sim_time)
    original = backend.call

    def spy(request):  # type: ignore[no-untyped-def]
        if request.role == "executor":
            seen.append(request.inputs.last_error)
        return original(request)

    backend.call = spy  # type: ignore[method-assign]
    result = episode.run()
    assert result.status == "finished" and result.agent_done and result.failure is None
    rejected = episode.log.payloads(ProposalRejectedPayload)
    assert len(rejected) == 1 and "limit per move" in rejected[0].error
    assert "limit per move" in seen[1], "the second executor call must see why the first was refused"
    starts = episode.log.payloads(ActionStartPayload)
    assert [a.action for a in starts] == ["move left 20 mm"], "nothing of the refused batch ran"
