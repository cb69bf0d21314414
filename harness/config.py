"""Episode configuration: budgets, ablation switches and schedule, validated up front."""

from __future__ import annotations

from typing import Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, field_validator

from harness.safety import SafetyEnvelope

Ablation = Literal["no-replan", "no-verifier", "no-planner", "no-monitor"]
ABLATIONS: tuple[Ablation, ...] = get_args(Ablation)
Schedule = Literal["concurrent", "sync"]


class Budgets(BaseModel):
    """Limits that end an episode with a named reason when they run out."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    wall_clock_s: float = Field(default=450.0, gt=0, description=(
        "episode wall-clock budget (paper: 450 s for the base suites; a task may set its own, "
        "e.g. 600 s for the online suites, used when a config leaves this unset)"))
    cycles_per_attempt: int = Field(default=12, ge=1)
    attempts_per_subgoal: int = Field(default=3, ge=1)
    replans: int = Field(default=2, ge=0)
    executor_corrections: int = Field(default=3, ge=0, description="refused proposals in a row before the attempt ends")


class EpisodeConfig(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    budgets: Budgets = Budgets()
    envelope: SafetyEnvelope = SafetyEnvelope()
    ablations: frozenset[str] = frozenset()
    schedule: Schedule = "concurrent"
    history_len: int = Field(default=6, ge=1)
    relocate_every_cycles: int = Field(default=0, ge=0, description=(
        "ask the Locator again every N executor cycles (0: only at an attempt's start and after a "
        "Monitor alert); set it for scenes that move on their own"))
    keyframe_every_cycle: bool = True

    @field_validator("ablations")
    @classmethod
    def _known(cls, v: frozenset[str]) -> frozenset[str]:
        unknown = sorted(set(v) - set(ABLATIONS))
        if unknown:
            raise ValueError(f"unknown ablation(s) {unknown}; valid: {list(ABLATIONS)}")
        return v

    def ablated(self, name: Ablation) -> bool:
        return name in self.ablations
