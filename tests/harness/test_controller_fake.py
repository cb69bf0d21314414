"""The Controller on `FakeRobot`: the safety envelope refuses whole commands, execution runs
actions in order with measured outcomes, cancellation drops what has not run, and malformed or
refused proposals go back to the model before anything moves. No MuJoCo."""

from __future__ import annotations

import threading
from typing import Any

import pytest

from harness.actions import Command, parse_proposal
from harness.controller import Controller
from harness.episode import Episode
from harness.errors import SafetyViolation
from harness.robot import CancelToken, GripperStep, RobotStep, RotateStep, TranslateStep, WaitStep
from harness.roles.inputs import ExecutorInput
from harness.safety import SafetyEnvelope
from harness.testing import FakeObject, FakeRobot, ScriptedVLM
from harness.vlm import OpenAIClient, OpenAIConfig
from tests.harness.fakeloop import QUIET, memory_notes, move, plan, propose, text_of
from tests.harness.vlm_server import Reply, ScriptedVLMServer


def _cmd(*actions: dict[str, Any], **defaults: Any) -> Command:
    proposal = parse_proposal({"assessment": "test", "command": {"actions": list(actions), **defaults}})
    assert proposal.command is not None
    return proposal.command


_move = move


@pytest.mark.parametrize(
    ("actions", "defaults", "fragment"),
    [
        ([_move("forward", 5000)], {}, "limit per move"),
        ([_move("down", 200), _move("down", 200)], {}, "leaves the workspace"),
        ([_move("up", 20), _move("left", 280), _move("left", 280)], {}, "action 3"),
        ([_move("up", 20)], {"speed_mm_s": 900}, "exceeds the cap"),
        ([_move("up", 20)], {"rot_speed_deg_s": 500}, "exceeds the cap"),
        ([{"type": "rotate", "direction": "pitch_up", "angle_deg": 80}], {}, "lean"),
        ([{"type": "rotate", "direction": "yaw_left", "angle_deg": 120}], {}, "limit per rotation"),
        ([{"type": "gripper", "state": "open", "width_mm": 200}], {}, "exceeds the gripper"),
        ([{"type": "wait", "seconds": 60}], {}, "limit"),
        ([{"type": "home"}], {}, "no home pose"),
        ([_move("up", 1)] * 9, {}, "at most 8"),
    ],
)
def test_unsafe_commands_are_rejected_whole_and_nothing_moves(actions: list[dict[str, Any]], defaults: dict[str, Any],
                                                              fragment: str) -> None:
    robot = FakeRobot()
    before = robot.state()
    with pytest.raises(SafetyViolation) as err:
        Controller(robot, SafetyEnvelope()).execute(_cmd(*actions, **defaults), CancelToken())
    assert fragment in str(err.value)
    assert robot.steps == [], "a rejected command must not send a single step to the robot"
    assert robot.state() == before


def test_a_faulted_robot_refuses_every_command() -> None:
    robot = FakeRobot()
    robot.inject_fault("joint 3 overcurrent")
    out = Controller(robot).execute(_cmd(_move("left", 10)), CancelToken())
    assert out.status == "fault" and out.message == "joint 3 overcurrent"
    with pytest.raises(SafetyViolation, match="joint 3 overcurrent"):
        Controller(robot).execute(_cmd(_move("left", 10)), CancelToken())
    robot.clear_fault()
    assert Controller(robot).execute(_cmd(_move("left", 10)), CancelToken()).status == "completed"


def test_words_resolve_to_base_frame_steps_and_the_pose_integrates() -> None:
    robot = FakeRobot(tool_pos_mm=(400.0, 0.0, 300.0))
    listened: list[tuple[str, int, str]] = []
    out = Controller(robot).execute(
        _cmd(_move("forward", 50), _move("left", 40), _move("down", 30), {"type": "move", "axis": "-y", "distance_mm": 10},
             {"type": "rotate", "direction": "yaw_left", "angle_deg": 30}, {"type": "gripper", "state": "close"},
             {"type": "wait", "seconds": 0.2}, speed_mm_s=50),
        CancelToken(), lambda phase, i, desc, _o: listened.append((phase, i, desc)))
    assert out.status == "completed" and out.dropped == []
    steps = [e.step for e in out.executed]
    assert [s.delta_mm for s in steps[:4] if isinstance(s, TranslateStep)] == [
        (50.0, 0.0, 0.0), (0.0, 40.0, 0.0), (0.0, 0.0, -30.0), (0.0, -10.0, 0.0)]
    assert all(isinstance(s, TranslateStep) and s.speed_mm_s == 50 for s in steps[:4])
    assert isinstance(steps[4], RotateStep) and steps[4].axis == (0.0, 0.0, 1.0)
    assert isinstance(steps[5], GripperStep) and steps[5].width_mm == 0.0
    assert isinstance(steps[6], WaitStep)
    state = robot.state()
    assert state.tool_pos_mm == pytest.approx((450.0, 30.0, 270.0))
    assert state.tool_rpy_deg[2] == pytest.approx(30.0, abs=1e-6)
    assert state.gripper_width_mm == 0.0 and state.gripper_closed and not state.holding
    assert out.executed[1].outcome.moved_mm == pytest.approx((0.0, 40.0, 0.0))
    assert out.executed[0].outcome.duration_s == pytest.approx(1.0)  # 50 mm at 50 mm/s
    assert out.executed[4].outcome.rotated_deg == pytest.approx(30.0)
    assert [p for p, _, _ in listened] == ["start", "end"] * 7
    assert listened[0] == ("start", 0, "move forward 50 mm")
    assert "measured move 40 mm (+0, +40, +0)" in out.summary()


def test_each_move_is_rechecked_from_the_measured_pose() -> None:
    """A step that fell short (blocked on the table) leaves the plan's later moves unverified:
    the Controller re-checks every translation from where the tool really is."""
    robot = FakeRobot(tool_pos_mm=(400.0, 0.0, 60.0), table_z_mm=40.0)
    envelope = SafetyEnvelope(z_mm=(5.0, 550.0))
    out = Controller(robot, envelope).execute(_cmd(_move("down", 50), _move("up", 10)), CancelToken())
    assert out.status == "blocked" and out.dropped == ["move up 10 mm"]
    first = out.executed[0].outcome
    assert first.contact and first.moved_mm[2] == pytest.approx(-20.0) and "table" in first.message
    assert robot.state().tool_pos_mm[2] == pytest.approx(40.0)


def test_stop_on_contact_names_the_contact() -> None:
    robot = FakeRobot(tool_pos_mm=(400.0, 0.0, 60.0), table_z_mm=40.0)
    out = Controller(robot).execute(_cmd(_move("down", 50), _move("left", 10), on_contact="stop"), CancelToken())
    assert out.status == "stopped_on_contact" and out.dropped == ["move left 10 mm"]


def test_a_cancelled_token_drops_every_pending_action() -> None:
    robot = FakeRobot()
    token = CancelToken()
    token.cancel("monitor STOP")
    out = Controller(robot).execute(_cmd(_move("down", 30), {"type": "gripper", "state": "close"}), token)
    assert out.status == "cancelled" and out.executed == [] and len(out.dropped) == 2
    assert "monitor STOP" in out.message and robot.steps == []


def test_cancellation_lands_at_a_sub_step_and_drops_the_rest() -> None:
    token = CancelToken()

    def cancel_mid_move(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        if isinstance(step, TranslateStep) and step.delta_mm[1] > 0 and substep == 4:
            cancel.cancel("operator stop")

    robot = FakeRobot(substep_hook=cancel_mid_move)
    out = Controller(robot).execute(_cmd(_move("up", 10), _move("left", 100), _move("forward", 20)), token)
    assert out.status == "cancelled" and out.dropped == ["move forward 20 mm"]
    assert [e.outcome.status for e in out.executed] == ["completed", "cancelled"]
    # 100 mm at the default 100 mm/s is 20 sub-steps of 5 mm; four ran before the stop.
    assert out.executed[1].outcome.moved_mm[1] == pytest.approx(20.0)
    assert "stopped mid-action: operator stop" in out.message


def test_halt_from_another_thread_stops_the_running_step() -> None:
    reached = threading.Event()
    resume = threading.Event()

    def pause(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        if substep == 3:
            reached.set()
            assert resume.wait(5)

    robot = FakeRobot(substep_hook=pause)
    result: list[Any] = []
    t = threading.Thread(target=lambda: result.append(Controller(robot).execute(_cmd(_move("left", 100)), CancelToken())))
    t.start()
    assert reached.wait(5)
    robot.halt()
    resume.set()
    t.join(5)
    out = result[0]
    assert robot.halts == 1 and out.executed[0].outcome.status == "cancelled"
    assert out.executed[0].outcome.moved_mm[1] == pytest.approx(15.0)


def test_grasp_carry_and_release_are_measured() -> None:
    robot = FakeRobot(tool_pos_mm=(400.0, 0.0, 100.0), objects=[FakeObject("cube", (400.0, 0.0, 60.0), width_mm=40.0)])
    c = Controller(robot)
    assert c.execute(_cmd(_move("down", 40), {"type": "gripper", "state": "close"}), CancelToken()).status == "completed"
    held = robot.state()
    assert held.holding and held.gripper_width_mm == 40.0 and held.gripper_closed
    c.execute(_cmd(_move("up", 50), _move("left", 100)), CancelToken())
    assert robot.object_position("cube") == pytest.approx((400.0, 100.0, 110.0))
    out = c.execute(_cmd({"type": "gripper", "state": "open"}), CancelToken())
    assert not out.executed[0].outcome.holding and not robot.state().holding
    c.execute(_cmd(_move("right", 100)), CancelToken())
    assert robot.object_position("cube") == pytest.approx((400.0, 100.0, 110.0)), "a released object stays put"


def test_closing_far_from_the_object_grasps_nothing() -> None:
    robot = FakeRobot(tool_pos_mm=(400.0, 0.0, 200.0), objects=[FakeObject("cube", (400.0, 0.0, 60.0))])
    Controller(robot).execute(_cmd({"type": "gripper", "state": "close"}), CancelToken())
    s = robot.state()
    assert not s.holding and s.gripper_width_mm == 0.0


# ---------------------------------------------------------------------------- through a real client
@pytest.mark.parametrize(
    ("action", "fragment"),
    [
        ({"type": "move", "direction": "left", "distance_mm": float("nan")}, "distance_mm"),
        ({"type": "move", "direction": "left", "distance_mm": -10}, "greater than 0"),
        ({"type": "move", "direction": "left", "distance_mm": 0}, "greater than 0"),
        ({"type": "move", "direction": "diagonal", "distance_mm": 10}, "direction"),
    ],
)
def test_schema_errors_are_re_asked_and_never_reach_the_controller(vlm_server: ScriptedVLMServer, action: dict[str, Any],
                                                                   fragment: str) -> None:
    """A malformed proposal from an OpenAI-compatible model goes back to it as a correction; only
    the corrected command reaches the Controller and the robot."""
    vlm_server.push(Reply.answer({"assessment": "bad", "command": {"actions": [action]}}),
                    Reply.answer({"assessment": "fixed", "done": True,
                                  "command": {"actions": [{"type": "move", "direction": "left", "distance_mm": 20}]}}))
    robot = FakeRobot()
    scripted = ScriptedVLM({"planner": [plan(("move left", None))], "verifier": [{"success": True}] * 2,
                            "memory": memory_notes, **QUIET})
    with OpenAIClient(OpenAIConfig(base_url=vlm_server.base_url, api_key="sk-test", model="m", max_reasks=1,
                                   max_retries=0)) as client:
        result = Episode(robot, scripted, "move left", per_role={"executor": client}, sim_clock=robot.sim_time).run()
    assert result.agent_done and result.failure is None, result
    assert robot.steps == [TranslateStep(delta_mm=(0.0, 20.0, 0.0), speed_mm_s=100.0)]
    correction = vlm_server.chat_bodies[1]["messages"][-1]["content"]
    assert fragment in correction, correction


def test_a_refused_command_goes_back_to_the_executor_and_nothing_of_it_runs() -> None:
    robot = FakeRobot()
    vlm = ScriptedVLM({
        "planner": [plan(("move a little left", None))],
        "executor": [propose("go far", move("left", 20), move("forward", 5000)),
                     propose("shorter", move("left", 20), done=True)],
        "verifier": [{"success": True, "reason": "moved"}] * 2, "memory": memory_notes, **QUIET,
    })
    result = Episode(robot, vlm, "move left", sim_clock=robot.sim_time).run()
    assert result.status == "finished" and result.agent_done and result.failure is None
    first, second = vlm.requests("executor")
    assert isinstance(first.inputs, ExecutorInput) and isinstance(second.inputs, ExecutorInput)
    assert first.inputs.last_error == "" and "limit per move" in second.inputs.last_error
    assert "limit per move" in text_of(second), "the model reads why its command was refused"
    assert robot.steps == [TranslateStep(delta_mm=(0.0, 20.0, 0.0), speed_mm_s=100.0)]


class _Overshooting(FakeRobot):
    """An arm whose first translation overshoots by half (a slipping joint, a bad calibration)."""

    def execute(self, step: RobotStep, cancel: CancelToken) -> Any:
        outcome = super().execute(step, cancel)
        if isinstance(step, TranslateStep) and len(self.steps) == 1:
            extra = tuple(0.5 * d for d in step.delta_mm)
            super().execute(TranslateStep(extra, step.speed_mm_s), cancel)  # type: ignore[arg-type]
        return outcome


def test_a_mid_batch_safety_stop_when_the_measured_pose_makes_the_next_move_unsafe() -> None:
    """Planned from the start pose, both moves stay inside the box; after the first overshoots,
    the second would leave it, so the Controller stops before it and nothing of it runs."""
    robot = _Overshooting(tool_pos_mm=(400.0, 0.0, 300.0))
    envelope = SafetyEnvelope(y_mm=(-450.0, 450.0))
    out = Controller(robot, envelope).execute(_cmd(_move("left", 200), _move("left", 200)), CancelToken())
    assert out.status == "safety_stop", out
    assert [e.description for e in out.executed] == ["move left 200 mm"] and out.dropped == ["move left 200 mm"]
    assert "outside the workspace" in out.message
    assert robot.state().tool_pos_mm[1] == pytest.approx(300.0)  # 200 commanded + 100 overshoot, then nothing


def test_home_runs_through_the_controller_to_the_declared_pose() -> None:
    robot = FakeRobot(tool_pos_mm=(400.0, 0.0, 300.0))
    controller = Controller(robot, home_tool_pos_mm=(400.0, 0.0, 300.0), home_tool_rpy_deg=(180.0, 0.0, 0.0))
    controller.execute(_cmd(_move("left", 120), _move("down", 80), {"type": "rotate", "direction": "yaw_left",
                                                                   "angle_deg": 20}), CancelToken())
    out = controller.execute(_cmd({"type": "home"}), CancelToken())
    assert out.status == "completed" and out.executed[0].description == "home"
    state = robot.state()
    assert state.tool_pos_mm == pytest.approx((400.0, 0.0, 300.0))
    assert state.tool_rpy_deg[2] == pytest.approx(0.0, abs=1e-6)
    moved = out.executed[0].outcome.moved_mm
    assert moved == pytest.approx((0.0, -120.0, 80.0))
