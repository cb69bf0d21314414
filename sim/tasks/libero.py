"""The 30 LIBERO-PRO base tasks, read from the BDDL files shipped in `sim/tasks/bddl/`.

Suites `libero_spatial`, `libero_object`, `libero_goal`, ten tasks each; a task's id is its BDDL
file's stem (LIBERO-PRO keys its perturbations by it). The scene, the layout and the goal come
from the file (sim.bddl reads and maps it; sim.tasks.libero_layout places it); success is the
BDDL goal under LIBERO's predicates (sim.tasks.judge).

`target`, `receiver` and `relation` say what the oracle and the logs call the task's main
placement: the goal's object, and its receiver instance (for In a container's region, the
container; for On a fixture's region, the region's name). An articulation goal (open a drawer,
turn on the stove) has the fixture part as its target and no receiver.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

from sim.bddl import load_bddl
from sim.bddl.mapping import SUITES, AllOf, GoalSpec, GoalTree, MappedTask, goal_specs, map_problem
from sim.bddl.model import BddlProblem
from sim.tasks.predicates import Relation
from sim.tasks.registry import register
from sim.tasks.spec import TaskSpec

BDDL_DIR = Path(__file__).resolve().parent / "bddl"
LOCATE_REGION = {"_cook_region": "_burner", "_top_side": ""}
"""A fixture region -> the segmentation label (`<instance><suffix>`) one looks for to put something
there: the stove's burner for its cooking zone, the cabinet itself for its top."""


def bddl_files(suite: str | None = None) -> list[Path]:
    """The shipped BDDL files, sorted, of one suite or of all three."""
    suites = (suite,) if suite else SUITES
    return sorted(p for s in suites for p in (BDDL_DIR / s).glob("*.bddl"))


def main_placement(goal: GoalTree) -> tuple[str, str, Relation]:
    """(target, receiver, relation) of a goal's first placement atom, or of its articulation."""
    specs = goal_specs(goal)
    spec = next((s for s in specs if s.relation != "articulation"), specs[0])
    if spec.relation == "articulation":
        assert spec.subject is not None
        return spec.subject, "", "on"
    assert spec.object is not None
    if spec.receiver is not None:
        return spec.object, spec.receiver, spec.relation  # type: ignore[return-value]
    assert spec.region is not None
    if spec.region_role == "container" and spec.region.endswith("_contain_region"):
        return spec.object, spec.region[: -len("_contain_region")], "in"
    for suffix, part in LOCATE_REGION.items():
        if spec.region.endswith(suffix):
            return spec.object, spec.region[: -len(suffix)] + part, spec.relation  # type: ignore[return-value]
    return spec.object, spec.region, spec.relation  # type: ignore[return-value]


def task_from_problem(problem: BddlProblem, suite: str, task_id: str | None = None,
                      mapped: MappedTask | None = None) -> TaskSpec:
    """A TaskSpec for a parsed LIBERO problem of `suite`."""
    mapped = mapped or map_problem(problem, suite=suite)
    target, receiver, relation = main_placement(mapped.goal)
    distractors = tuple(o.name for o in mapped.objects if o.name not in (target, receiver))
    stem = Path(problem.source).stem
    return TaskSpec(task_id or stem, mapped.instruction, suite, target, receiver, relation, distractors,
                    source=f"{suite}/{stem}.bddl", tags=("libero",), libero=mapped)


@cache
def base_tasks() -> tuple[TaskSpec, ...]:
    """The 30 base tasks, in suite order, then file order."""
    return tuple(task_from_problem(load_bddl(p), p.parent.name) for p in bddl_files())


def with_goal_tree(task: TaskSpec, goal: GoalTree) -> TaskSpec:
    """`task` with another goal (the `task` perturbation): target and receiver follow it."""
    assert task.libero is not None
    mapped = replace(task.libero, goal=goal)
    target, receiver, relation = main_placement(goal)
    return replace(task, libero=mapped, target=target, receiver=receiver, relation=relation)


def single_atom(goal: GoalTree) -> GoalSpec | None:
    """The goal's only atom, when it is `(And atom)` or a bare atom."""
    if isinstance(goal, GoalSpec):
        return goal
    if isinstance(goal, AllOf) and len(goal.items) == 1 and isinstance(goal.items[0], GoalSpec):
        return goal.items[0]
    return None


for _task in base_tasks():
    register(_task)
