"""The vocabulary of episode outcomes: statuses and failure reasons, defined once.

The harness ends an episode with one of `END_STATUSES`; the service adds the states an episode
has around a run (`queued`, `running`) and after a restart (`interrupted`). Everything that
names a status or a failure (results, the store, the wire, the dashboard, evaluation) imports
these names.
"""

from __future__ import annotations

from typing import Literal, get_args

EpisodeStatus = Literal["queued", "running", "finished", "stopped", "failed", "interrupted"]
EndStatus = Literal["finished", "stopped", "failed"]
"""The statuses a harness run ends with (a subset of `EpisodeStatus`)."""

EPISODE_STATUSES: tuple[EpisodeStatus, ...] = get_args(EpisodeStatus)
END_STATUSES: tuple[EndStatus, ...] = get_args(EndStatus)
TERMINAL_STATUSES: tuple[EpisodeStatus, ...] = ("finished", "stopped", "failed", "interrupted")
"""Statuses after which an episode never changes again (unless re-run as a new episode)."""

FailureReason = Literal[
    "attempts_exhausted",
    "replans_exhausted",
    "wall_clock_budget",
    "vlm_error",
    "robot_fault",
    "operator_stop",
    "emergency_stop",
    "task_check_failed",
    "predicate_failed",
    "worker_error",
    "server_restart",
    "server_shutdown",
    "job_cancelled",
]

FAILURE_REASONS: dict[FailureReason, str] = {
    "attempts_exhausted": "a subgoal failed on every allowed attempt",
    "replans_exhausted": "the replanning budget ran out",
    "wall_clock_budget": "the episode's wall-clock budget ran out",
    "vlm_error": "a model call failed for good",
    "robot_fault": "the robot reported a fault",
    "operator_stop": "an operator stopped the episode",
    "emergency_stop": "an operator pressed the emergency stop",
    "task_check_failed": "the plan finished but the task-level check said the task is not done",
    "predicate_failed": "the agent finished but the task's success predicate is false",
    "worker_error": "the episode's worker process failed (a crash or an exception outside the harness)",
    "server_restart": "the server restarted while the episode ran (marked interrupted, never re-run automatically)",
    "server_shutdown": "the server shut down while the episode ran",
    "job_cancelled": "the job was cancelled before the episode ran",
}
"""What each failure reason means (printed by `motormind run --help`-style docs and the API)."""

assert set(FAILURE_REASONS) == set(get_args(FailureReason)), "every failure reason needs its meaning"
