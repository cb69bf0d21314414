"""The reproduction check compares main-loop events, ignores the wall-clock-timed threads, and fails
on the smallest difference that matters (a measured motion off by more than its tolerance)."""

from __future__ import annotations

from collections.abc import Callable

from harness.config import EpisodeConfig
from harness.events import (
    ActionEndPayload,
    ActionStartPayload,
    AlertPayload,
    EpisodeEndPayload,
    EpisodeStartPayload,
    Event,
    EventLog,
    EventPayload,
    PlannedSubgoal,
    PlanPayload,
    SubgoalStartPayload,
    VerdictPayload,
    VLMCallPayload,
)
from harness.reproduction import compare
from harness.result import EpisodeResult

Tweak = Callable[[list[EventPayload]], list[EventPayload]]


def _cycle(cycle: int, moved_z: float = -50.0) -> list[EventPayload]:
    return [VLMCallPayload(role="executor", backend="oracle", oracle=True, ok=True, raw_text=f'{{"cycle": {cycle}}}',
                           latency_s=0.01 * cycle),
            ActionStartPayload(cycle=cycle, index=0, action="move down 50 mm"),
            ActionEndPayload(cycle=cycle, index=0, action="move down 50 mm", status="completed",
                             moved_mm=(0.0, 0.0, moved_z), rotated_deg=0.0, gripper_width_mm=80.0, holding=False,
                             duration_s=1.0)]


def _end(cycles: int) -> EpisodeEndPayload:
    return EpisodeEndPayload.of(EpisodeResult(
        episode_id="x", instruction="do it", status="finished", agent_done=True, failure=None, cycles=cycles,
        vlm_calls=99, wall_time_s=1.0, sim_time_s=2.0, subgoals_done=1, subgoals_total=1, replans=0,
        backend="oracle", oracle=True))


def _log(episode: str, payloads: list[EventPayload]) -> list[Event]:
    log = EventLog(episode, lambda: 0.0)
    for p in payloads:
        log.emit(p)
    return log.events


def _origin_and_fork(tweak: Tweak | None = None) -> tuple[list[Event], int, list[Event]]:
    plan = PlanPayload(subgoals=[PlannedSubgoal(description="reach")], replan=False, instruction="do it")
    start = SubgoalStartPayload(index=0, attempt=1, description="reach", success_criterion="there")
    head = [EpisodeStartPayload(instruction="do it", backend="oracle", oracle=True, config=EpisodeConfig(),
                                robot="sim"), plan, start, *_cycle(1)]
    tail = [*_cycle(2), AlertPayload(role="motion_supervisor", level="info", category="other", attempt_key="0.1.0",
                                     message="a late look"),
            VerdictPayload(scope="subgoal", success=True, reason="there", source="model"), _end(2)]
    origin = _log("origin", head + tail)
    fork_tail: list[EventPayload] = [p for p in tail if not isinstance(p, AlertPayload)]  # the Monitor spoke at another time
    fork_tail.insert(1, VLMCallPayload(role="scene_monitor", backend="oracle", oracle=True, ok=True, raw_text="{}"))
    fork = _log("fork", [head[0], plan.model_copy(update={"reason": "forked from origin at cycle 2"}), start,
                         *(tweak(fork_tail) if tweak else fork_tail)])
    return origin, len(head), fork


def test_the_same_continuation_reproduces_whatever_the_monitor_and_the_clocks_did() -> None:
    origin, since, fork = _origin_and_fork()
    r = compare(origin, since, fork)
    assert r.reproduced and r.compared == 5 and r.max_deviation == 0.0, r.line()


def test_a_motion_measured_differently_is_not_a_reproduction() -> None:
    def moved(tail: list[EventPayload]) -> list[EventPayload]:
        return [*_cycle(2, moved_z=-50.01), *tail[4:]]  # after the scene monitor call

    r = compare(*_origin_and_fork(moved))
    assert not r.reproduced and r.compared == 2
    assert r.first_difference is not None and "moved_mm[2]" in r.first_difference and "-50.01" in r.first_difference
    within = compare(*_origin_and_fork(lambda tail: [*_cycle(2, moved_z=-50.0004), *tail[4:]]))
    assert within.reproduced and 0 < within.max_deviation < 1e-3  # inside the stated tolerance


def test_another_answer_or_a_missing_event_is_not_a_reproduction() -> None:
    def answer(tail: list[EventPayload]) -> list[EventPayload]:
        first = tail[0]
        assert isinstance(first, VLMCallPayload)
        return [first.model_copy(update={"raw_text": '{"cycle": 3}'}), *tail[1:]]

    r = compare(*_origin_and_fork(answer))
    assert not r.reproduced and r.first_difference is not None and "raw_text" in r.first_difference
    short = compare(*_origin_and_fork(lambda tail: [p for p in tail if not isinstance(p, VerdictPayload)]))
    assert not short.reproduced and short.first_difference is not None and "verdict" in short.first_difference
