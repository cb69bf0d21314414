"""`--robot xarm-sim`: an oracle episode through the real xArm adapter on the fake SDK, moved by
the MuJoCo xArm6; the task's predicate judges the simulation. And `--robot xarm:CONFIG` with no
arm (here: no file) fails with one line."""

from __future__ import annotations

import json
from typing import Any

import pytest

from hardware.xarm.robot import XArmRobot
from server.cli import main
from server.xarm_sim import xarm_sim_robot
from sim.env import TaskEnv
from sim.robot import SimRobot
from sim.tasks import get_task

TASK = "put_ketchup_in_basket"
POSE_KEYS = ("x", "y", "z", "roll", "pitch", "yaw")
ALLOWED = {"set_position", "set_servo_angle", "set_gripper_position"}


def _instrumented(sim: SimRobot, in_flight: list[int]) -> XArmRobot:
    """The xarm-sim robot, recording how many commands were queued when each one arrived."""
    robot = xarm_sim_robot(sim)
    ctl = robot.api.ctl
    enqueue = ctl.enqueue

    def recording(move: Any) -> int:
        in_flight.append(len(ctl.queue))
        return int(enqueue(move))

    ctl.enqueue = recording
    return robot


def test_an_oracle_episode_runs_through_the_adapter() -> None:
    in_flight: list[int] = []
    with TaskEnv(get_task(TASK), seed=0, robot_factory=lambda sim: _instrumented(sim, in_flight)) as env:
        assert isinstance(env.actor, XArmRobot) and env.actor.report.ok
        summary = env.run_episode()
        api, cfg = env.actor.api, env.actor.config
        calls = api.motion_calls()
        hook_faults = api.backend.hook_faults
    assert summary["success"] is True, summary["predicate"]
    assert not hook_faults
    names = [c.name for c in calls]
    assert set(names) <= ALLOWED and "set_position" in names and "set_gripper_position" in names, names
    caps = min(cfg.arm.max_tcp_speed_mm_s, cfg.envelope.max_speed_mm_s)
    for c in calls:
        if c.name == "set_position":  # absolute targets, all six values, within the caps
            assert all(isinstance(c.kwargs[k], float) for k in POSE_KEYS), c.kwargs
            assert c.kwargs["relative"] is False and c.kwargs["wait"] is False and 0 < c.kwargs["speed"] <= caps
            assert cfg.envelope.contains((c.kwargs["x"], c.kwargs["y"], c.kwargs["z"])), c.kwargs
        elif c.name == "set_servo_angle":
            assert len(c.kwargs["angle"]) == 6 and c.kwargs["relative"] is False and c.kwargs["wait"] is False
            assert 0 < c.kwargs["speed"] <= cfg.arm.max_joint_speed_deg_s
        else:
            assert 0 <= c.args[0] <= cfg.gripper.max_units
    assert in_flight and set(in_flight) == {0}, in_flight  # one command in flight, never a queue


def test_the_cli_runs_xarm_sim(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", TASK, "--robot", "xarm-sim", "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["success"] is True and summary["robot"] == "xarm-sim"


def test_a_real_arm_without_its_config_fails_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", TASK, "--robot", "xarm:nonexistent.toml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: nonexistent.toml") and "Traceback" not in err[0]
