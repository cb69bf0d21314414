"""Which perturbed condition to run: `PerturbSpec(kind, index)` and its text form `KIND[:N]`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast, get_args

from sim.perturb.errors import PerturbError

PerturbKind = Literal["base", "lan", "object", "swap", "task", "environment"]
KINDS: tuple[PerturbKind, ...] = get_args(PerturbKind)
"""`base` is the unperturbed task (the control); the other five are LIBERO-PRO's conditions."""


@dataclass(frozen=True)
class PerturbSpec:
    """One condition: `kind` and the 0-based `index` of its variant for the task (`lan:0` is the
    first paraphrase); `str()` gives the text form `parse_perturb` reads."""

    kind: PerturbKind
    index: int = 0

    def __str__(self) -> str:
        return f"{self.kind}:{self.index}"


def parse_perturb(text: str, task_stem: str | None = None) -> PerturbSpec:
    """`"lan:2"` -> PerturbSpec("lan", 2); `"lan"` is `"lan:0"`. With `task_stem`, the index is
    checked against what that task has (`available`). Raises PerturbError listing the valid kinds,
    or the valid indices for the task."""
    raw = text.strip()
    kind_text, sep, index_text = raw.partition(":")
    kind_text = kind_text.strip().lower()
    if kind_text not in KINDS:
        raise PerturbError(f"unknown perturbation {text!r}; write KIND or KIND:N (N counts from 0), "
                           f"KIND one of: {', '.join(KINDS)}")
    index = 0
    if sep:
        try:
            index = int(index_text.strip())
        except ValueError:
            raise PerturbError(f"perturbation {text!r}: the index {index_text.strip()!r} is not a whole number; "
                               f"write {kind_text}:N with N counting from 0") from None
    if index < 0:
        raise PerturbError(f"perturbation {text!r}: indices count from 0, found {index}")
    spec = PerturbSpec(cast(PerturbKind, kind_text), index)  # checked against KINDS above
    if task_stem is not None:
        check_index(spec, task_stem)
    return spec


def check_index(spec: PerturbSpec, task_stem: str) -> None:
    """Raise PerturbError unless `spec.index` is one of the task's variants of `spec.kind`."""
    from sim.perturb.data import available

    counts = available(task_stem)
    n = counts[spec.kind]
    if spec.index >= n:
        have = ", ".join(f"{k} ({c})" for k, c in counts.items())
        valid = "none" if n == 0 else (f"{spec.kind}:0" if n == 1 else f"{spec.kind}:0..{spec.kind}:{n - 1}")
        raise PerturbError(f"{spec} is out of range for {task_stem}: it has {n} {spec.kind} variant(s), "
                           f"valid: {valid}; variants per kind: {have}")
