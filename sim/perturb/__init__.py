"""LIBERO-PRO's five perturbed conditions on MotorMind's 30 LIBERO tasks, at the simulation level.

LIBERO-PRO (MIT; its definitions converted into `data/`, see data/PROVENANCE.md) defines per
task, keyed by the BDDL file stem:

- `lan`: three paraphrases of the instruction; only the language changes.
- `object`: per LIBERO category, the variants it may be replaced with (colour, size, another
  model). One index is one (category, variant) pair; every instance of the category is replaced.
  The problem keeps the category (mapping and goals are unchanged); the variant travels beside it
  in `Perturbed.object_variants` (model + `ObjectLook`, see variants.py and README.md).
- `swap`: per instance, the instances it may swap places with. One index is one pair; the two
  exchange their `:init` placements (what each stands On/In).
- `task`: new instructions with a new goal and objects of interest in the same scene.
- `environment`: the task's workspace (`main_table`, `floor`); LIBERO-PRO moves the task into
  another scene (kitchen table, living-room table). Ours restyles the arena instead
  (`Perturbed.environment`, `apply_environment`).
- `base`: the unperturbed task (the control), index 0 only.

Indices are 0-based and enumerate each kind in the data's order: `lan:0` is the first paraphrase.
Unlike LIBERO-PRO, which draws one variant at random and for `object` and `swap` changes every
listed category or pair at once, one spec here is one named variant, so runs are reproducible
and a result says what was changed.

API:
    spec = parse_perturb("lan:2", task_stem)     # PerturbSpec("lan", 2); PerturbError lists what is valid
    available(task_stem)                         # {"base": 1, "lan": 3, "object": 7, ...}
    variants(task_stem)                          # every PerturbSpec of the task
    p = apply(problem, spec, task_stem)          # Perturbed: .problem (a BddlProblem), .record,
                                                 # .object_variants, .environment
    add_instance(spec, model, name, pos, yaw, variant=p.object_variants.get(name))
    apply_environment(mjspec, p.environment)     # when p.environment is not None

`apply` raises PerturbError for a condition that would change nothing (a silent no-op is a
known failure of benchmark tooling), for instance LIBERO-PRO's `milk` variants on the orange
juice task, whose scene has no milk.
"""

from sim.perturb.apply import apply
from sim.perturb.data import NewTask, TaskPerturbations, available, task_perturbations, task_stems, variants
from sim.perturb.errors import PerturbError
from sim.perturb.record import PerturbationRecord, Perturbed, PlacementSwap
from sim.perturb.scene import add_instance, apply_environment
from sim.perturb.spec import KINDS, PerturbKind, PerturbSpec, parse_perturb
from sim.perturb.variants import ENVIRONMENT_VARIANTS, OBJECT_VARIANTS, EnvironmentVariant, ObjectVariant

__all__ = [
    "ENVIRONMENT_VARIANTS", "KINDS", "OBJECT_VARIANTS", "EnvironmentVariant", "NewTask", "ObjectVariant",
    "PerturbError", "PerturbKind", "PerturbSpec", "PerturbationRecord", "Perturbed", "PlacementSwap",
    "TaskPerturbations", "add_instance", "apply", "apply_environment", "available", "parse_perturb",
    "task_perturbations", "task_stems", "variants",
]
