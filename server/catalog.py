"""What the service can run: tasks and suites from `sim.tasks`, VLM backends from the registry."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from server.endpoints import ModelEndpoint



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


def check_perturb(task_ids: list[str], perturb: str) -> None:
    """ValueError (listing what is valid) unless `perturb` applies to every task."""
    from sim.perturb import PerturbError
    from sim.tasks import get_task
    from sim.tasks.perturbed import perturbed_task

    for task_id in task_ids:
        try:
            perturbed_task(get_task(task_id), perturb)
        except PerturbError as err:
            raise ValueError(f"perturb {perturb!r} for task {task_id!r}: {err}") from None


def instruction(task_id: str, perturb: str | None = None) -> str:
    """The instruction an episode of the task starts with (under the condition `perturb`)."""
    from sim.tasks import get_task

    task = get_task(task_id)
    if perturb:
        from sim.tasks.perturbed import perturbed_task

        task = perturbed_task(task, perturb)
    return task.instruction


def load_backends() -> None:
    """Make sure the simulator's backends (the oracle) are in the VLM registry."""
    import sim.backends  # noqa: F401  (registers on import)


def backends(endpoints: list[ModelEndpoint] | None = None) -> list[dict[str, Any]]:
    """The registered VLM backends; `openai` lists the configured endpoints and their models (never keys)."""
    from harness.vlm import registry

    load_backends()
    public = [e.public() for e in endpoints or []]
    return [{"name": b.name, "description": b.description, "is_oracle": b.is_oracle,
             "endpoints": public if b.name == "openai" else []} for b in registry.available()]


def safe_relative(path: str) -> bool:
    """A request-supplied file name: relative, no `..`, no NUL (resolved under the data directory)."""
    from pathlib import PurePosixPath

    p = PurePosixPath(path)
    return bool(path) and "\x00" not in path and not p.is_absolute() and ".." not in p.parts and "\\" not in path
