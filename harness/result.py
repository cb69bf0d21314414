"""The typed result of an episode (its vocabulary of statuses and failures is `harness.status`)."""

from __future__ import annotations

from pydantic import BaseModel

from harness.status import FAILURE_REASONS, EndStatus, FailureReason

__all__ = ["FAILURE_REASONS", "EndStatus", "EpisodeResult", "FailureReason"]

class EpisodeResult(BaseModel):
    """What the harness reports when an episode ends. `agent_done` is the agent's own view;
    task success is judged separately by the embodiment's predicate where one exists."""

    episode_id: str
    instruction: str
    status: EndStatus
    agent_done: bool
    failure: FailureReason | None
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
