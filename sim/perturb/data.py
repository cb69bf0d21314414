"""LIBERO-PRO's perturbation definitions as shipped in `sim/perturb/data/` (see PROVENANCE.md there),
read once and typed per task.

Indices enumerate each condition in the files' order: `lan` the paraphrases; `object` every
(category, variant) pair, category by category; `swap` every (instance, partner) pair, instance by
instance; `task` the new tasks; `environment` the workspace entries (one per task).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from sim.perturb.errors import PerturbError
from sim.perturb.spec import KINDS, PerturbKind, PerturbSpec

DATA_DIR = Path(__file__).resolve().parent / "data"
CONDITIONS: tuple[PerturbKind, ...] = ("lan", "object", "swap", "task", "environment")
"""The five conditions, each in `data/<kind>.json`."""


@dataclass(frozen=True)
class NewTask:
    """One `task` entry: a new instruction, its BDDL goal and objects of interest, in the same scene.
    `goal_as_published` is LIBERO-PRO's text where the converter had to repair it, else None."""

    language: str
    goal: str
    obj_of_interest: tuple[str, ...]
    goal_as_published: str | None = None


@dataclass(frozen=True)
class TaskPerturbations:
    """Everything LIBERO-PRO defines for one task (keyed by its BDDL file stem)."""

    stem: str
    suite: str
    paraphrases: tuple[str, ...]
    objects: tuple[tuple[str, str], ...]  # (LIBERO category, variant name)
    swaps: tuple[tuple[str, str], ...]  # (instance, instance it swaps places with)
    tasks: tuple[NewTask, ...]
    environments: tuple[str, ...]  # the task's workspace as LIBERO-PRO names it: main_table, floor

    def count(self, kind: PerturbKind) -> int:
        return {"base": 1, "lan": len(self.paraphrases), "object": len(self.objects), "swap": len(self.swaps),
                "task": len(self.tasks), "environment": len(self.environments)}[kind]


@cache
def _condition(kind: PerturbKind) -> dict[str, tuple[str, Any]]:
    """stem -> (suite, raw entry) for one condition file."""
    doc = json.loads((DATA_DIR / f"{kind}.json").read_text(encoding="utf-8"))
    return {stem: (suite, entry) for suite, tasks in doc["suites"].items() for stem, entry in tasks.items()}


@cache
def task_stems() -> tuple[str, ...]:
    """Every task LIBERO-PRO perturbs (the 30 of LIBERO-Goal, -Spatial and -Object), sorted."""
    stems = set(_condition("lan"))
    for kind in CONDITIONS[1:]:
        stems &= set(_condition(kind))
    return tuple(sorted(stems))


@cache
def task_perturbations(task_stem: str) -> TaskPerturbations:
    """The typed definitions for one task; PerturbError for a stem LIBERO-PRO does not define."""
    if task_stem not in task_stems():
        raise PerturbError(f"no LIBERO-PRO perturbations for task {task_stem!r} (give the BDDL file stem); "
                           f"valid: {', '.join(task_stems())}")
    suite, lan = _condition("lan")[task_stem]
    objects = _condition("object")[task_stem][1]
    swaps = _condition("swap")[task_stem][1]
    tasks = _condition("task")[task_stem][1]
    return TaskPerturbations(
        stem=task_stem, suite=suite, paraphrases=tuple(lan),
        objects=tuple((cat, v) for cat, vs in objects.items() for v in vs),
        swaps=tuple((a, b) for a, bs in swaps.items() for b in bs),
        tasks=tuple(NewTask(t["language"], t["goal"], tuple(t["obj_of_interest"]), t.get("goal_as_published"))
                    for t in tasks),
        environments=tuple(_condition("environment")[task_stem][1]))


def available(task_stem: str) -> dict[PerturbKind, int]:
    """How many variants each kind has for the task (`base`: 1, the unperturbed task)."""
    tp = task_perturbations(task_stem)
    return {k: tp.count(k) for k in KINDS}


def variants(task_stem: str) -> tuple[PerturbSpec, ...]:
    """Every condition of the task, `base:0` first, then each kind's variants in order."""
    return tuple(PerturbSpec(k, i) for k, n in available(task_stem).items() for i in range(n))
