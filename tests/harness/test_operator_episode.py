"""Operator control of a running episode from another thread: stop, emergency stop, new prompt."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from harness.config import Budgets, EpisodeConfig
from harness.events import ActionEndPayload, Event, PlanPayload, PromptChangePayload, payloads
from harness.operator import OperatorChannel
from harness.vlm.replay import ReplayVLM
from sim.armsim import ArmSim
from sim.env import TaskEnv
from sim.oracle.noise import OracleNoise
from sim.tasks import get_task
from sim.tasks.judge import check_placement, simple_goal


@pytest.fixture
def env() -> Iterator[TaskEnv]:
    e = TaskEnv(get_task("put_ketchup_in_basket"), seed=1)
    yield e
    e.close()


def _start(env: TaskEnv, operator: OperatorChannel, events: list[Event], **kw: object) -> tuple[threading.Thread, dict]:
    out: dict = {}

    def target() -> None:
        out.update(env.run_episode(EpisodeConfig(), operator=operator, sinks=[events.append], **kw))  # type: ignore[arg-type]

    t = threading.Thread(target=target)
    t.start()
    return t, out


def _wait_for(events: list[Event], kind: str, timeout: float = 20.0) -> Event:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for e in list(events):
            if e.kind == kind:
                return e
        time.sleep(0.01)
    raise AssertionError(f"no {kind} event within {timeout} s")


def test_stop_ends_the_episode_at_the_next_boundary(env: TaskEnv) -> None:
    op, events = OperatorChannel(), list[Event]()
    t, out = _start(env, op, events, backend=env.oracle(OracleNoise(latency_ms=50)))
    _wait_for(events, "action_start")
    op.stop("operator pressed stop")
    t.join(30)
    assert not t.is_alive()
    assert out["status"] == "stopped" and out["failure"] == "operator_stop"
    stop_seq = next(e.seq for e in events if e.kind == "operator_command")
    later_starts = [e for e in events if e.kind == "action_start" and e.seq > stop_seq]
    assert later_starts == [], "no new action may start after a stop"


def test_emergency_stop_halts_the_arm_at_once(env: TaskEnv) -> None:
    # A long scripted move, so the e-stop lands mid-motion.
    script = ReplayVLM.from_records([
        {"role": "planner", "value": {"subgoals": [{"description": "move", "success_criterion": "moved"}]}},
        {"role": "executor", "value": {"assessment": "slow move", "command": {
            "speed_mm_s": 20, "actions": [{"type": "move", "direction": "left", "distance_mm": 200}]}}},
    ])
    moving, pressed = threading.Event(), threading.Event()
    first_y: list[float] = []

    def hold_once_moving(sim: ArmSim) -> None:  # the stepping thread waits here for the e-stop
        y_mm = 1000.0 * float(sim.tcp()[0][1])
        if not first_y:
            first_y.append(y_mm)
        if not moving.is_set() and abs(y_mm - first_y[0]) >= 10.0:
            moving.set()
            pressed.wait(30)

    env.robot.add_control_hook(hold_once_moving)
    op, events = OperatorChannel(), list[Event]()
    t, out = _start(env, op, events, backend=script, per_role={r: env.oracle() for r in
                                                              ("motion_supervisor", "scene_monitor", "memory")})
    assert moving.wait(30), "the arm never started the long move"
    op.emergency_stop()
    pressed.set()
    t.join(30)
    assert out["status"] == "stopped" and out["failure"] == "emergency_stop"
    end = payloads(events, ActionEndPayload)[0]
    assert end.status == "cancelled"
    moved = abs(end.moved_mm[1])
    assert moved < 30.0, f"the arm kept moving after the e-stop ({moved:.0f} mm of 200)"


def test_prompt_change_replans_from_the_current_state(env: TaskEnv) -> None:
    op, events = OperatorChannel(), list[Event]()
    t, out = _start(env, op, events, backend=env.oracle(OracleNoise(latency_ms=20)))
    # Redirect the episode to another object of this scene once it has started.
    _wait_for(events, "subgoal_start")
    op.change_prompt("put the cream cheese in the basket instead")
    t.join(60)
    assert out["status"] == "finished"
    change = _wait_for(events, "prompt_change").payload
    assert isinstance(change, PromptChangePayload) and change.new == "put the cream cheese in the basket instead"
    replans = [p for p in payloads(events, PlanPayload) if p.replan]
    assert replans and "cream cheese" in replans[0].subgoals[0].description
    assert out["final_instruction"] == "put the cream cheese in the basket instead"
    assert out["success"], out
    snap = env.robot.snapshot()
    placed = check_placement(snap, simple_goal("cream_cheese", "basket", "in", snap))  # LIBERO's In(basket region)
    assert placed.success, placed.explain()


def test_budgets_end_the_episode_with_named_reasons(env: TaskEnv) -> None:
    slow = env.oracle(OracleNoise(latency_ms=150))
    summary = env.run_episode(EpisodeConfig(budgets=Budgets(wall_clock_s=0.6)), backend=slow)
    assert summary["failure"] == "wall_clock_budget" and summary["status"] == "finished"

    never = ReplayVLM.from_records(
        [{"role": "planner", "value": {"subgoals": [{"description": "x", "success_criterion": "y"}]}}]
        + [{"role": "replanner", "value": {"subgoals": [{"description": "x again", "success_criterion": "y"}]}}] * 3
        + [{"role": "executor", "value": {"assessment": "done?", "done": True}}] * 20
        + [{"role": "verifier", "value": {"success": False, "reason": "no"}}] * 20)
    summary = env.run_episode(EpisodeConfig(budgets=Budgets(attempts_per_subgoal=2, replans=1)), backend=never,
                              per_role={r: env.oracle() for r in ("motion_supervisor", "scene_monitor", "memory")})
    assert summary["failure"] == "replans_exhausted" and summary["replans"] == 2

    idle = ReplayVLM.from_records(
        [{"role": "planner", "value": {"subgoals": [{"description": "x", "success_criterion": "y"}]}}]
        + [{"role": "executor", "value": {"assessment": "thinking"}}] * 20)
    summary = env.run_episode(EpisodeConfig(budgets=Budgets(attempts_per_subgoal=2, cycles_per_attempt=3),
                                            ablations=frozenset({"no-replan"})), backend=idle,
                              per_role={r: env.oracle() for r in ("motion_supervisor", "scene_monitor", "memory")})
    assert summary["failure"] == "attempts_exhausted" and summary["cycles"] == 6
