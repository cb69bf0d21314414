"""What an evaluation runs: one specification for `motormind eval` and the REST evaluation job.

An evaluation is the product configurations x conditions x tasks x seeds. A configuration is a
set of harness switches (ablations, schedule); a condition is a LIBERO-PRO condition `KIND[:N]`
(`base` is the unperturbed task, and for a non-LIBERO task the task as registered). With
`control`, every perturbed condition brings its unperturbed twin (`base`) on the same seeds.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictInt, field_serializer, field_validator, model_validator

from harness.config import ABLATIONS, Ablation, Budgets, Schedule
from server.backend_spec import BackendSpec

CONDITION_KINDS = ("base", "lan", "object", "swap", "task", "environment")
PAPER_CONDITION_NAMES = {"base": "Base", "lan": "Semantic", "object": "Object", "swap": "Position", "task": "Task",
                         "environment": "Environment"}
"""The paper's column names for LIBERO-PRO's conditions (its main results table)."""
PRESETS: dict[str, dict[str, Any]] = {
    "full": {},
    "no-replan": {"ablations": ["no-replan"]},
    "no-verifier": {"ablations": ["no-verifier"]},
    "no-planner": {"ablations": ["no-planner"]},
    "no-monitor": {"ablations": ["no-monitor"]},
    "sync": {"schedule": "sync"},
}
"""Named configurations: the full harness and the ablations of the paper's ablation table."""
MAX_EVAL_EPISODES = 20_000
_CONDITION = re.compile(r"^(base|lan|object|swap|task|environment)(:\d{1,3})?$")
DecisionPoints = Literal["attempts", "cycles"]


class Configuration(BaseModel):
    """A set of harness switches, named for the tables (`full`, `no-verifier`, `no-monitor+sync`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(default="", max_length=120, description="unset: made from the switches")
    ablations: list[Ablation] = Field(default=[], max_length=len(ABLATIONS))
    schedule: Schedule = "concurrent"

    @model_validator(mode="after")
    def _name(self) -> Configuration:
        if not self.name:
            parts = sorted(set(self.ablations)) + (["sync"] if self.schedule == "sync" else [])
            object.__setattr__(self, "name", "+".join(parts) or "full")
        if not re.fullmatch(r"[A-Za-z0-9_.+-]{1,120}", self.name):
            raise ValueError(f"configuration name {self.name!r}: letters, digits and _ . + - only")
        return self

    @classmethod
    def preset(cls, name: str) -> Configuration:
        if name not in PRESETS:
            raise ValueError(f"unknown configuration {name!r}; presets: {', '.join(PRESETS)}")
        return cls(name=name, **PRESETS[name])


def parse_seeds(text: str) -> list[int]:
    """'0-9' / '0,3,5-7' -> seeds, in order, without repeats; ValueError says what is accepted."""
    seeds: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise ValueError(f"seeds {text!r}: expected integers and ranges like 0-9 or 0,3,5-7")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise ValueError(f"seed range {part!r} runs backwards")
        seeds.extend(s for s in range(lo, hi + 1) if s not in seeds)
    return seeds


class EvalSpec(BaseModel):
    """An evaluation: every configuration x condition x task x seed once."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"targets": ["libero_goal"], "conditions": ["base", "lan"], "seeds": [0, 1, 2, 3, 4],
         "backend": {"name": "oracle"}, "configs": [{"name": "full"}]}]})

    targets: list[str] = Field(min_length=1, max_length=200, description="task ids or suite names")
    conditions: list[str] = Field(default=["base"], min_length=1, max_length=20, description=(
        "LIBERO-PRO conditions KIND[:N] (KIND one of base, lan, object, swap, task, environment; N the 0-based "
        "variant). `base` is the unperturbed task; a perturbed condition runs on LIBERO tasks only (others are "
        "listed as skipped)"))
    seeds: list[StrictInt] = Field(default=[0], min_length=1, max_length=1000)
    backend: BackendSpec = Field(default_factory=BackendSpec)
    configs: list[Configuration] = Field(default_factory=lambda: [Configuration()], min_length=1, max_length=20)
    clock: Literal["paused", "realtime"] | None = Field(default=None, description="unset: each task's own clock")
    budgets: Budgets | None = None
    control: bool = Field(default=False, description="add each perturbed condition's unperturbed twin (base)")
    include_assisted: bool = Field(default=False, description=(
        "count operator-assisted episodes (prompt change, stop, outcome marked) in success; by default they "
        "are flagged and left out of the success figures"))
    paired: bool = Field(default=False, description=(
        "a paired comparison (`server.evaluation.paired`): the first configuration is the baseline, run whole "
        "with a snapshot per executor cycle; every other configuration runs as forks of each baseline episode at "
        "its decision points, and each fork's outcome is paired with the baseline's (McNemar's exact test)"))
    paired_control: bool = Field(default=False, description=(
        "paired: also fork the baseline configuration itself at the same points, a check of the method: such a "
        "fork continues from the snapshot as the baseline did, so its outcome should be the baseline's"))
    decision_points: DecisionPoints = Field(default="attempts", description=(
        "paired: where the baseline episodes are forked: `attempts`, the first cycle of every subgoal attempt; "
        "`cycles`, every executor cycle"))

    @field_serializer("budgets")
    def _only_set_budgets(self, v: Budgets | None) -> dict[str, Any] | None:
        # Only the budgets given: a wall-clock budget left unset must leave a task's own (600 s for
        # the online suites) in force after the spec crosses a process boundary as JSON.
        return None if v is None else v.model_dump(mode="json", exclude_unset=True)

    @field_validator("targets")
    @classmethod
    def _targets(cls, v: list[str]) -> list[str]:
        from server.catalog import expand

        expand(v)  # unknown names fail here, listing the valid ones
        return v

    @field_validator("conditions")
    @classmethod
    def _conditions(cls, v: list[str]) -> list[str]:
        bad = [c for c in v if not _CONDITION.match(c)]
        if bad:
            raise ValueError(f"unknown condition(s) {bad}; valid: {', '.join(CONDITION_KINDS)}, each optionally :N")
        return list(dict.fromkeys(v))

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v: list[int]) -> list[int]:
        if any(s < 0 or s > 2**31 - 1 for s in v):
            raise ValueError("seeds must be integers in 0..2147483647")
        return list(dict.fromkeys(v))

    @model_validator(mode="after")
    def _checks(self) -> EvalSpec:
        names = [c.name for c in self.configs]
        if len(set(names)) != len(names):
            raise ValueError(f"configuration names must differ; got {names}")
        if self.paired and len(self.configs) < 2:
            raise ValueError("a paired evaluation needs a baseline and at least one other configuration "
                             "(e.g. --configs full,no-verifier)")
        planners = {"no-planner" in c.ablations for c in self.configs}
        if self.paired and len(planners) > 1:
            raise ValueError("no-planner changes how the plan is made, before the first snapshot: forks keep the "
                             "baseline's plan, so it cannot be compared by a paired evaluation")
        n = len(self.all_conditions()) * len(self.task_ids()) * len(self.seeds) * len(self.configs)
        if n > MAX_EVAL_EPISODES:
            raise ValueError(f"an evaluation may hold at most {MAX_EVAL_EPISODES} episodes; this one has {n}")
        try:
            json.dumps(self.model_dump(mode="json"), allow_nan=False)
        except ValueError:
            raise ValueError("numbers must be finite (no NaN or Infinity)") from None
        return self

    def task_ids(self) -> list[str]:
        from server.catalog import expand

        return expand(self.targets)

    def all_conditions(self) -> list[str]:
        """The conditions run: those asked for, and with `control` a `base` twin first."""
        out = list(self.conditions)
        if self.control and any(not c.startswith("base") for c in out) and "base" not in out:
            out.insert(0, "base")
        return out

    def jobs(self) -> tuple[list[EpisodeJob], list[dict[str, str]]]:
        """Every episode to run, in a stable order, and the (condition, task) pairs that do not
        apply (a perturbation of a non-LIBERO task, a variant out of range) with the reason."""
        from sim.perturb import PerturbError
        from sim.tasks import get_task
        from sim.tasks.perturbed import perturbed_task

        jobs: list[EpisodeJob] = []
        skipped: list[dict[str, str]] = []
        for condition in self.all_conditions():
            for task_id in self.task_ids():
                task = get_task(task_id)
                if task.libero is not None or condition != "base":
                    try:
                        perturbed_task(task, condition)
                    except PerturbError as err:
                        skipped.append({"condition": condition, "task": task_id, "reason": str(err)})
                        continue
                for config in self.configs:
                    jobs.extend(EpisodeJob(config.name, condition, task_id, task.suite, seed) for seed in self.seeds)
        return jobs, skipped

    def baseline(self) -> EvalSpec:
        """A paired evaluation's baseline: its first configuration alone, run as an ordinary one."""
        return self.model_copy(update={"configs": self.configs[:1], "paired": False})

    def config(self, name: str) -> Configuration:
        for c in self.configs:
            if c.name == name:
                return c
        raise ValueError(f"no configuration {name!r} in this evaluation")


@dataclass(frozen=True)
class EpisodeJob:
    """One episode of an evaluation, identified by its key."""

    config: str
    condition: str
    task: str
    suite: str
    seed: int

    @property
    def key(self) -> str:
        return f"{self.config}/{self.condition}/{self.task}/{self.seed}"

    @property
    def file_stem(self) -> str:
        return stem_of(self.key)


def stem_of(key: str) -> str:
    """The file name stem of an episode key ("full/lan:1/task/3" -> "full__lan-1__task__3")."""
    return key.replace("/", "__").replace(":", "-")
