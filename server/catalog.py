"""What the service can run: tasks and suites from `sim.tasks`, VLM backends from the registry."""

from __future__ import annotations

from typing import Any

ORACLE_DESCRIPTION = "ORACLE: privileged simulator state, not a VLM (test and demo backend)"


def tasks(suite: str | None = None) -> list[dict[str, Any]]:
    from sim.tasks import list_tasks

    return [t.describe() for t in list_tasks(suite)]


def task_ids() -> list[str]:
    from sim.tasks import TASKS

    return sorted(TASKS)


def suites() -> list[str]:
    from sim.tasks import suites as _suites

    return _suites()


def expand(names: list[str]) -> list[str]:
    """Task ids and suite names -> task ids (in order, without repeats); ValueError lists the valid ones."""
    from sim.tasks import TASKS, list_tasks

    known_suites = suites()
    out: list[str] = []
    for name in names:
        if name in TASKS:
            ids = [name]
        elif name in known_suites:
            ids = [t.id for t in list_tasks(name)]
        else:
            raise ValueError(f"unknown task or suite {name!r}; tasks: {', '.join(sorted(TASKS))}; "
                             f"suites: {', '.join(known_suites)}")
        out.extend(i for i in ids if i not in out)
    return out


def instruction(task_id: str) -> str:
    from sim.tasks import get_task

    return get_task(task_id).instruction


def backends() -> list[dict[str, Any]]:
    from harness.vlm import registry
    from server.backend_spec import BACKEND_NAMES

    described = {b.name: b.description for b in registry.available()}
    described["oracle"] = ORACLE_DESCRIPTION
    return [{"name": n, "description": described.get(n, n), "is_oracle": n == "oracle"} for n in BACKEND_NAMES]


def safe_relative(path: str) -> bool:
    """A request-supplied file name: relative, no `..`, no NUL (resolved under the data directory)."""
    from pathlib import PurePosixPath

    p = PurePosixPath(path)
    return bool(path) and "\x00" not in path and not p.is_absolute() and ".." not in p.parts and "\\" not in path
