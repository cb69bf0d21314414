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

    found = {b.name: {"name": b.name, "description": b.description, "is_oracle": b.is_oracle}
             for b in registry.available()}
    found.setdefault("oracle", {"name": "oracle", "description": ORACLE_DESCRIPTION, "is_oracle": True})
    return [found[k] for k in sorted(found)]


def check_backend(name: str, settings: dict[str, Any]) -> None:
    """Raise ValueError if `name` is unknown or rejects `settings` (without calling the model)."""
    names = [b["name"] for b in backends()]
    if name not in names:
        raise ValueError(f"unknown backend {name!r}; backends: {', '.join(names)}")
    if name == "oracle":
        return
    from harness.errors import HarnessError
    from harness.vlm import registry

    try:
        backend = registry.create(name, **settings)
    except (HarnessError, Exception) as err:  # any refusal is the caller's bad input
        raise ValueError(f"backend {name!r} rejected its settings: {err}") from None
    close = getattr(backend, "close", None)
    if callable(close):
        close()
