"""Whole episodes driven by the OpenAI-compatible client against a real loopback HTTP server.

The server plays scripted answers and failures (429 with Retry-After, 500, a stall, truncated
JSON, an invalid action, an unsafe action, a refusal). The episode must never execute an
invalid action and must always end with a clear, recorded reason.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from harness.config import Budgets, EpisodeConfig
from harness.events import EpisodeEndPayload, Event, ProposalRejectedPayload, VLMCallPayload, payloads
from harness.vlm import OpenAIClient, OpenAIConfig
from sim.env import TaskEnv
from sim.tasks import get_task
from tests.harness.vlm_server import Reply, ScriptedVLMServer

PLAN = {"subgoals": [{"description": "nudge the tool left", "target": "", "success_criterion": "moved left",
                      "expects_holding": None}]}
NUDGE = {"assessment": "nudge", "done": True, "command": {"actions": [{"type": "move", "direction": "left",
                                                                       "distance_mm": 30}]}}


@pytest.fixture
def env() -> Iterator[TaskEnv]:
    e = TaskEnv(get_task("put_butter_in_basket"), seed=2)
    yield e
    e.close()


def _client(server: ScriptedVLMServer) -> OpenAIClient:
    return OpenAIClient(OpenAIConfig(base_url=server.base_url, model="scripted-model", api_key="test-key",
                                     read_timeout_s=0.5, max_retries=3, backoff_base_s=0.05, backoff_cap_s=0.2,
                                     max_reasks=2))


def _run(env: TaskEnv, server: ScriptedVLMServer) -> tuple[dict, list[Event]]:
    events: list[Event] = []
    oracle = env.oracle()  # only for the background roles, so the scripted FIFO stays in order
    config = EpisodeConfig(budgets=Budgets(attempts_per_subgoal=1, cycles_per_attempt=4),
                           ablations=frozenset({"no-monitor", "no-replan"}))
    summary = env.run_episode(config, backend=_client(server), sinks=[events.append], per_role={"memory": oracle})
    return summary, events


def test_transport_failures_are_retried_and_the_episode_completes(env: TaskEnv) -> None:
    with ScriptedVLMServer() as server:
        server.push(
            Reply.status(429, "slow down", headers={"Retry-After": "0.1"}), Reply.answer(PLAN),
            Reply.status(500, "boom"), Reply.stall(2.0, Reply.answer(NUDGE)), Reply.answer(NUDGE),
            Reply.answer({"success": True, "reason": "moved"}), Reply.answer({"success": True, "reason": "done"}),
        )
        y0 = env.robot.state().tool_pos_mm[1]
        summary, events = _run(env, server)
    assert summary["status"] == "finished" and summary["failure"] in (None, "predicate_failed")
    assert summary["backend"] == "openai" and summary["oracle"] is False
    assert env.robot.state().tool_pos_mm[1] == pytest.approx(y0 + 30.0, abs=3.0)
    calls = [c for c in payloads(events, VLMCallPayload) if c.role != "memory"]
    assert [c.role for c in calls] == ["planner", "executor", "verifier", "verifier"]
    assert calls[0].attempts == 2 and calls[1].attempts == 3  # 429 + ok; 500 + stall + ok
    assert all((c.prompt_tokens or 0) > 0 for c in calls)


def test_invalid_and_unsafe_answers_never_move_the_robot_and_the_end_is_recorded(env: TaskEnv) -> None:
    bad_direction = {"assessment": "go", "command": {"actions": [{"type": "move", "direction": "sideways",
                                                                  "distance_mm": 10}]}}
    unsafe = {"assessment": "far", "command": {"actions": [{"type": "move", "direction": "left", "distance_mm": 20},
                                                           {"type": "move", "direction": "forward",
                                                            "distance_mm": 5000}]}}
    with ScriptedVLMServer() as server:
        server.push(
            Reply.answer(PLAN),
            Reply.answer(bad_direction), Reply.chat('{"assessment": "go", "command": {"actions": [{"ty'),
            Reply.answer(unsafe),  # third try validates as a schema but breaks the envelope
            Reply.chat(None, refusal="I can't help with controlling robots."),
        )
        before = env.robot.state().joints_deg
        summary, events = _run(env, server)
        reask = server.chat_bodies[2]["messages"][-1]["content"]
    assert "sideways" in str(reask) or "direction" in str(reask), "the re-ask must carry the validation error"
    assert summary["status"] == "failed" and summary["failure"] == "vlm_error"
    assert "refus" in summary["failure_detail"].lower()
    assert [e.kind for e in events if e.kind in ("action_start", "action_end")] == []
    rejected = [p.error for p in payloads(events, ProposalRejectedPayload)]
    assert len(rejected) == 1 and "limit per move" in rejected[0]
    assert env.robot.state().joints_deg == pytest.approx(before, abs=1e-6)
    end = payloads(events, EpisodeEndPayload)
    assert len(end) == 1 and end[0].failure == "vlm_error" and events[-1].kind == "episode_end"
