"""`apply(problem, spec, task_stem)`: one LIBERO-PRO condition on a parsed BDDL problem.

Each kind changes only its part and is refused where it would change nothing (a perturbation
that silently leaves the task as it was is a known failure of benchmark tooling: LIBERO-PRO's
own string replacement does that for a category its scene lacks).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from sim.bddl import BddlError, BddlProblem, with_goal
from sim.bddl.model import Atom
from sim.perturb.data import TaskPerturbations, task_perturbations
from sim.perturb.errors import PerturbError
from sim.perturb.record import PerturbationRecord, Perturbed, PlacementSwap
from sim.perturb.spec import PerturbSpec, check_index
from sim.perturb.variants import ENVIRONMENT_VARIANTS, OBJECT_VARIANTS, EnvironmentVariant, ObjectVariant


def _same_words(a: str, b: str) -> bool:
    return " ".join(a.lower().split()) == " ".join(b.lower().split())


def _record(base: BddlProblem, new: BddlProblem, spec: PerturbSpec, task: str, description: str,
            extra_changed: tuple[str, ...] = (), *, swaps: tuple[PlacementSwap, ...] = (),
            replacements: tuple[tuple[str, str], ...] = (), environment: str | None = None,
            notes: tuple[str, ...] = ()) -> PerturbationRecord:
    changed = tuple(name for name, differs in (
        ("language", not _same_words(base.language, new.language)),
        ("goal", base.goal.render() != new.goal.render()),
        ("obj_of_interest", base.obj_of_interest != new.obj_of_interest),
        ("init", [a.render() for a in base.init] != [a.render() for a in new.init]),
    ) if differs) + extra_changed
    if not changed:
        raise PerturbError(f"{spec} on {task} would change nothing ({description}); refusing a silent no-op")
    return PerturbationRecord(
        task=task, kind=spec.kind, index=spec.index, description=description, changed=changed,
        instruction_before=base.language, instruction_after=new.language, goal_before=base.goal.render(),
        goal_after=new.goal.render(), obj_of_interest_before=base.obj_of_interest,
        obj_of_interest_after=new.obj_of_interest, swaps=swaps, replacements=replacements, environment=environment,
        notes=tuple(n for n in notes if n))


def _lan(p: BddlProblem, spec: PerturbSpec, tp: TaskPerturbations) -> Perturbed:
    text = tp.paraphrases[spec.index]
    if _same_words(text, p.language):
        raise PerturbError(f"{spec} on {tp.stem}: the paraphrase {text!r} is the task's own instruction")
    new = replace(p, language=text)
    desc = f"paraphrase {spec.index + 1} of {len(tp.paraphrases)}: {p.language!r} -> {text!r}"
    return Perturbed(new, _record(p, new, spec, tp.stem, desc))


def _task(p: BddlProblem, spec: PerturbSpec, tp: TaskPerturbations) -> Perturbed:
    nt = tp.tasks[spec.index]
    try:
        new = with_goal(p, nt.goal, nt.obj_of_interest, source=f"LIBERO-PRO task {tp.stem} {spec}")
    except BddlError as err:
        raise PerturbError(f"{spec} on {tp.stem}: LIBERO-PRO's goal does not fit the scene: {err}") from None
    if new.goal.render() == p.goal.render():
        raise PerturbError(f"{spec} on {tp.stem}: the new goal {nt.goal} is the task's own goal")
    new = replace(new, language=nt.language)
    notes = (f"goal repaired from LIBERO-PRO's unbalanced {nt.goal_as_published!r}",) if nt.goal_as_published else ()
    desc = f"new task in the same scene: {nt.language!r}, goal {new.goal.render()}"
    return Perturbed(new, _record(p, new, spec, tp.stem, desc, notes=notes))


def _placement(p: BddlProblem, name: str, spec: PerturbSpec, task: str) -> tuple[int, Atom]:
    found = [(i, a) for i, a in enumerate(p.init) if a.predicate in ("On", "In") and a.args[0] == name]
    if len(found) != 1:
        placed = ", ".join(a.args[0] for a in p.init if a.predicate in ("On", "In"))
        raise PerturbError(f"{spec} on {task}: {name!r} needs exactly one (On|In {name} ...) in :init to swap, "
                           f"found {len(found)}; placed instances: {placed}")
    return found[0]


def _swap(p: BddlProblem, spec: PerturbSpec, tp: TaskPerturbations) -> Perturbed:
    a, b = tp.swaps[spec.index]
    ia, pa = _placement(p, a, spec, tp.stem)
    ib, pb = _placement(p, b, spec, tp.stem)
    if pa.args[1] == b or pb.args[1] == a:
        raise PerturbError(f"{spec} on {tp.stem}: cannot swap {a} and {b}: one rests on the other "
                           f"({pa.render()}, {pb.render()})")
    if (pa.predicate, pa.args[1]) == (pb.predicate, pb.args[1]):
        raise PerturbError(f"{spec} on {tp.stem}: {a} and {b} share a placement ({pa.args[1]}); a swap changes nothing")
    na = Atom(pb.predicate, (a, pb.args[1]), pa.line)
    nb = Atom(pa.predicate, (b, pa.args[1]), pb.line)
    init = list(p.init)
    init[ia], init[ib] = na, nb
    new = replace(p, init=tuple(init))
    swap = PlacementSwap(a, b, pa.render(), na.render(), pb.render(), nb.render())
    desc = f"{a} and {b} swap their initial placements: {na.render()}, {nb.render()}"
    return Perturbed(new, _record(p, new, spec, tp.stem, desc, swaps=(swap,)))


def _object(p: BddlProblem, spec: PerturbSpec, tp: TaskPerturbations) -> Perturbed:
    category, name = tp.objects[spec.index]
    variant = OBJECT_VARIANTS.get(name)
    if variant is None or variant.category != category:
        raise PerturbError(f"{spec} on {tp.stem}: no realisation of LIBERO-PRO's {name!r} for category {category!r}; "
                           f"known: {', '.join(sorted(OBJECT_VARIANTS))}")
    instances = [i.name for i in p.instances if i.category == category]
    if not instances:
        cats = ", ".join(sorted({i.category for i in p.instances}))
        raise PerturbError(f"{spec} on {tp.stem}: LIBERO-PRO lists {category!r} -> {name!r} for this task, but its "
                           f"scene has no {category} (LIBERO-PRO's replacement would change nothing); "
                           f"categories here: {cats}")
    from sim.bddl.mapping import MODEL_NAMES

    if variant.look is None and variant.model == MODEL_NAMES.get(category):
        raise PerturbError(f"{spec} on {tp.stem}: {name!r} is built exactly as {category!r}; it would change nothing")
    chosen: dict[str, ObjectVariant] = {inst: variant for inst in instances}
    desc = f"{category} ({', '.join(instances)}) -> {name}: {variant.realisation}"
    notes = (variant.approximation,) if variant.approximation else ()
    record = _record(p, p, spec, tp.stem, desc, ("objects",), replacements=tuple((i, name) for i in instances),
                     notes=notes)
    return Perturbed(p, record, object_variants=chosen)


def _environment(p: BddlProblem, spec: PerturbSpec, tp: TaskPerturbations) -> Perturbed:
    workspace = tp.environments[spec.index]
    env: EnvironmentVariant | None = ENVIRONMENT_VARIANTS.get(workspace)
    if env is None:
        raise PerturbError(f"{spec} on {tp.stem}: no environment variant for workspace {workspace!r}; "
                           f"valid: {', '.join(ENVIRONMENT_VARIANTS)}")
    if p.instance(workspace) is None:
        fixtures = ", ".join(f.name for f in p.fixtures)
        raise PerturbError(f"{spec} on {tp.stem}: LIBERO-PRO names the workspace {workspace!r}, which this problem "
                           f"does not declare; fixtures: {fixtures}")
    desc = f"the {workspace} scene moves to LIBERO-PRO's {env.name}: {env.realisation}"
    record = _record(p, p, spec, tp.stem, desc, ("environment",), environment=env.name, notes=(env.approximation,))
    return Perturbed(p, record, environment=env)


def _base(p: BddlProblem, spec: PerturbSpec, tp: TaskPerturbations) -> Perturbed:
    record = PerturbationRecord(
        task=tp.stem, kind="base", index=0, description="the unperturbed task", changed=(),
        instruction_before=p.language, instruction_after=p.language, goal_before=p.goal.render(),
        goal_after=p.goal.render(), obj_of_interest_before=p.obj_of_interest, obj_of_interest_after=p.obj_of_interest)
    return Perturbed(p, record)


_APPLY = {"base": _base, "lan": _lan, "task": _task, "swap": _swap, "object": _object, "environment": _environment}


def apply(problem: BddlProblem, spec: PerturbSpec, task_stem: str) -> Perturbed:
    """Apply condition `spec` of task `task_stem` (its BDDL file stem) to `problem`, that task's
    parsed file. `base` returns the problem as it is (the control). Raises PerturbError for an
    unknown task or index, a definition that does not fit the problem, or a condition that would
    change nothing."""
    tp = task_perturbations(task_stem)
    check_index(spec, task_stem)
    source = Path(problem.source)
    if source.suffix == ".bddl" and source.stem != task_stem:
        raise PerturbError(f"{spec}: the problem was read from {source.name}, not from {task_stem}.bddl; "
                           f"apply a task's own perturbations to its own file")
    return _APPLY[spec.kind](problem, spec, tp)
