"""A LIBERO task under one of LIBERO-PRO's conditions (`motormind run TASK --perturb KIND[:N]`).

`perturbed_task(task, "object:2")` reads the task's shipped BDDL file, applies the condition
(sim.perturb: `lan` the instruction, `task` the goal and instruction, `swap` two initial
placements, `object` an object's model/colour/size, `environment` the arena's look) and builds
the TaskSpec the episode runs: replaced objects become catalog variants (`sim.catalog.
variant_entry`: their scene instances drawn with the variant's look, their sizes scaled for the
layout and the oracle's priors), the environment restyles the scene. The TaskSpec's
`perturbation` is the record of what changed; the run summary and the stored episode carry it.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from sim.bddl import load_bddl
from sim.bddl.mapping import map_problem
from sim.catalog import variant_entry
from sim.perturb import PerturbError, apply, parse_perturb
from sim.tasks.libero import BDDL_DIR, task_from_problem
from sim.tasks.spec import TaskSpec


def perturbed_task(task: TaskSpec, text: str) -> TaskSpec:
    """`task` under the condition `text` ("base", "lan:1", "object", ...). Raises PerturbError
    with what is valid for a non-LIBERO task, an unknown condition or an index out of range."""
    if task.libero is None:
        raise PerturbError(f"--perturb applies to the LIBERO suites (libero_spatial, libero_object, libero_goal); "
                           f"{task.id!r} is a {task.suite} task")
    stem = Path(task.source).stem
    spec = parse_perturb(text, stem)
    if spec.kind == "base":
        return replace(task, perturbation={"task": task.id, "perturb": "base", "kind": "base", "index": 0,
                                           "description": "the unperturbed task (control)", "changed": []})
    problem = load_bddl(BDDL_DIR / task.source)
    p = apply(problem, spec, stem)
    mapped = map_problem(p.problem, suite=task.suite)
    looks = {}
    for name, variant in p.object_variants.items():
        looks[name] = variant_entry(variant.model, variant.look).name
    mapped = replace(
        mapped,
        objects=tuple(replace(o, model=looks.get(o.name, o.model)) for o in mapped.objects),
        fixtures=tuple(replace(f, model=looks.get(f.name, f.model)) for f in mapped.fixtures))
    out = task_from_problem(p.problem, task.suite, task_id=task.id, mapped=mapped)
    return replace(out, perturbation=p.record.to_json(), environment=p.environment)
