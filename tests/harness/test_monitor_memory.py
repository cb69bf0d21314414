"""Scheduling (paper section 3.4) on the real simulated arm with the oracle's monitor.

- the oracle's Motion Supervisor STOPs a grasp of the wrong object, and the queued placement
  never executes (the control: without the monitor it does);
- a late monitor answer from an ended attempt is discarded.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from harness.config import Budgets, EpisodeConfig
from harness.events import ActionStartPayload, AlertPayload, Event, ProposalPayload, SubgoalStartPayload, payloads
from harness.vlm.replay import ReplayVLM
from sim.env import TaskEnv
from sim.oracle.noise import OracleNoise
from sim.tasks import get_task
from sim.tasks.judge import check_placement, simple_goal

WRONG_GRASP_THEN_PLACE = [
    {"role": "planner", "value": {"subgoals": [{"description": "put the cream cheese in the bowl", "target": "",
                                                "success_criterion": "in the bowl", "expects_holding": None}]}},
]


def _executor_script(env: TaskEnv) -> list[dict]:
    """Go for the butter (the wrong object), grasp it, and queue a carry + placement."""
    snap = env.robot.snapshot()
    tool, butter, bowl = snap.tcp_pos_mm, snap.obj("butter").position_mm, snap.obj("black_bowl").position_mm

    def moves(dx: float, dy: float) -> list[dict]:
        out = []
        for value, pos, neg in ((dx, "forward", "backward"), (dy, "left", "right")):
            remaining = abs(value)
            while remaining >= 1:  # the envelope allows at most 300 mm per move
                step = min(remaining, 250.0)
                out.append({"type": "move", "direction": pos if value > 0 else neg, "distance_mm": round(step, 1)})
                remaining -= step
        return out

    approach = moves(butter[0] - tool[0], butter[1] - tool[1])
    carry = [{"type": "move", "direction": "up", "distance_mm": 150.0}] + moves(bowl[0] - butter[0], bowl[1] - butter[1])
    carry += [{"type": "move", "direction": "down", "distance_mm": 150.0}, {"type": "gripper", "state": "open"}]
    return [
        {"role": "executor", "value": {"assessment": "approach", "command": {"actions": approach}}},
        {"role": "executor", "value": {"assessment": "grasp", "command": {"actions": [
            {"type": "move", "direction": "down", "distance_mm": 200.0},
            {"type": "move", "direction": "down", "distance_mm": round(tool[2] - 215.0, 1)},
            {"type": "gripper", "state": "close"}]}}},
        {"role": "executor", "value": {"assessment": "carry and place", "done": True, "command": {"actions": carry}}},
    ] + [{"role": "executor", "value": {"assessment": "wait", "command": {"actions": [{"type": "wait", "seconds": 0.1}]}}}] * 20


@pytest.fixture
def env() -> Iterator[TaskEnv]:
    e = TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=0)
    yield e
    e.close()


@pytest.mark.parametrize("schedule", ["sync", "concurrent"])
def test_monitor_stop_drops_the_queued_placement(env: TaskEnv, schedule: str) -> None:
    oracle = env.oracle()
    script = ReplayVLM.from_records(WRONG_GRASP_THEN_PLACE + _executor_script(env) +
                                    [{"role": "verifier", "value": {"success": False, "reason": "x"}}] * 5)
    events: list[Event] = []
    config = EpisodeConfig(schedule=schedule, budgets=Budgets(attempts_per_subgoal=1, cycles_per_attempt=6),  # type: ignore[arg-type]
                           ablations=frozenset({"no-replan"}))
    env.run_episode(config, backend=script, sinks=[events.append], monitor_period_s=0.05,
                    per_role={r: oracle for r in ("motion_supervisor", "scene_monitor", "memory", "locator")})
    stops = [a for a in payloads(events, AlertPayload) if a.level == "stop" and not a.discarded]
    assert stops, "the oracle's motion supervisor must STOP a grasp of the wrong object"
    assert any("butter" in a.message for a in stops)
    started = [a.action for a in payloads(events, ActionStartPayload)]
    assert "gripper open" not in started, "the queued placement must never execute after a STOP"
    snap = env.robot.snapshot()
    placed = check_placement(snap, simple_goal("butter", "black_bowl", "in", snap))
    assert not placed.inside and not placed.success, placed.explain()


def _late_answers_episode(env: TaskEnv) -> tuple[list[Event], bool]:
    """One episode with slow monitors; its events, and whether a late answer arrived while a newer
    attempt was already running (the case this test is about: on a loaded machine the late
    answers can all land between an attempt's end and the next start instead)."""
    slow = env.oracle(OracleNoise(latency_ms=600.0))
    # A slow executor keeps the second attempt running well past the first attempt's in-flight
    # monitor call, so that call's answer arrives while a newer attempt is active.
    slow_executor = env.oracle(OracleNoise(latency_ms=400.0))
    events: list[Event] = []
    config = EpisodeConfig(budgets=Budgets(attempts_per_subgoal=2))
    summary = env.run_episode(config, backend=env.oracle(), sinks=[events.append], monitor_period_s=0.05,
                              per_role={"motion_supervisor": slow, "scene_monitor": slow, "executor": slow_executor})
    assert summary["success"]
    starts = [(e.seq, (e.payload.index, e.payload.attempt)) for e in events if isinstance(e.payload, SubgoalStartPayload)]
    proposals = [(e.seq, (e.payload.index, e.payload.attempt)) for e in events if isinstance(e.payload, ProposalPayload)]
    # Every monitor answer arriving after its attempt ended is logged as discarded...
    late = [e for e in events if isinstance(e.payload, AlertPayload) and e.payload.discarded]
    assert late, "with 600 ms monitor latency, some answers must arrive after their attempt ended"

    def attempt_of(alert: Event) -> tuple[int, int]:
        assert isinstance(alert.payload, AlertPayload)
        index, attempt, _replans = alert.payload.attempt_key.split(".")
        return int(index), int(attempt)

    for alert in late:  # ...only once its attempt has proposed for the last time
        assert not [s for s, key in proposals if key == attempt_of(alert) and s > alert.seq], alert
    start_of = {key: seq for seq, key in starts}
    newer = any(start_of[attempt_of(alert)] < s < alert.seq and key != attempt_of(alert)
                for alert in late for s, key in starts)
    return events, newer


def test_late_monitor_answer_from_an_ended_attempt_is_discarded(env: TaskEnv) -> None:
    events, newer = _late_answers_episode(env)
    for _ in range(2):  # at least one late answer arrives while a newer attempt is already running
        if newer:
            break
        with TaskEnv(get_task("put_cream_cheese_in_bowl"), seed=0) as again:
            events, newer = _late_answers_episode(again)
    assert newer, "in three episodes no late monitor answer arrived during a newer attempt"
    # ...and none becomes evidence: no verdict or executor call ever cites a discarded alert.
    kept = [a for a in payloads(events, AlertPayload) if not a.discarded and a.level != "none"]
    assert not kept


# The memory writer's scheduling (the loop never waits for it; the sync schedule does; piled-up
# requests are consolidated) is harness logic: tests/harness/test_loop_fake.py covers it on
# FakeRobot, where a gated writer provably stays blocked until the episode has ended.


def test_without_the_monitor_the_same_script_places_the_wrong_object(env: TaskEnv) -> None:
    """The control for the STOP test: the scripted placement does run when nothing watches."""
    script = ReplayVLM.from_records(WRONG_GRASP_THEN_PLACE + _executor_script(env) +
                                    [{"role": "verifier", "value": {"success": False, "reason": "x"}}] * 5)
    events: list[Event] = []
    config = EpisodeConfig(budgets=Budgets(attempts_per_subgoal=1, cycles_per_attempt=6),
                           ablations=frozenset({"no-replan", "no-monitor"}))
    env.run_episode(config, backend=script, sinks=[events.append], per_role={"memory": env.oracle()})
    started = [a.action for a in payloads(events, ActionStartPayload)]
    assert "gripper open" in started
