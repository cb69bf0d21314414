"""The typed result of an episode and its failure reasons."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel

EpisodeStatus = Literal["finished", "stopped", "failed"]

FAILURE_REASONS: dict[str, str] = {
    "attempts_exhausted": "a subgoal failed on every allowed attempt",
    "replans_exhausted": "the replanning budget ran out",
    "wall_clock_budget": "the episode's wall-clock budget ran out",
    "cycle_budget": "an attempt used all its executor cycles without finishing",
    "vlm_error": "a model call failed for good",
    "robot_fault": "the robot reported a fault",
    "operator_stop": "an operator stopped the episode",
    "emergency_stop": "an operator pressed the emergency stop",
    "task_check_failed": "the plan finished but the task-level check said the task is not done",
    "predicate_failed": "the agent finished but the task's success predicate is false",
}


class EpisodeResult(BaseModel):
    """What the harness reports when an episode ends. `agent_done` is the agent's own view;
    task success is judged separately by the embodiment's predicate where one exists."""

    episode_id: str
    instruction: str
    status: EpisodeStatus
    agent_done: bool
    failure: str | None
    failure_detail: str = ""
    cycles: int
    vlm_calls: int
    wall_time_s: float
    sim_time_s: float
    subgoals_done: int
    subgoals_total: int
    replans: int
    backend: str
    oracle: bool
