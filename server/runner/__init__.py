"""The job runner: episodes in spawn worker processes, a concurrency limit, a queue."""

from server.runner.pool import JobRunner, Worker, exit_reason

__all__ = ["JobRunner", "Worker", "exit_reason"]
