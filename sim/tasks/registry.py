"""The task registry: an explicit dict and `register()`."""

from __future__ import annotations

from sim.errors import SimError
from sim.tasks.spec import TaskSpec


class UnknownTask(SimError):
    """No task with that id; the message lists the registered ids."""


TASKS: dict[str, TaskSpec] = {}


def register(task: TaskSpec) -> TaskSpec:
    if task.id in TASKS:
        raise ValueError(f"task {task.id!r} is already registered")
    TASKS[task.id] = task
    return task


def get_task(task_id: str) -> TaskSpec:
    try:
        return TASKS[task_id]
    except KeyError:
        raise UnknownTask(f"unknown task {task_id!r}; registered tasks: {', '.join(sorted(TASKS))}") from None


def list_tasks(suite: str | None = None) -> list[TaskSpec]:
    return [t for t in TASKS.values() if suite is None or t.suite == suite]


def suites() -> list[str]:
    return sorted({t.suite for t in TASKS.values()})
