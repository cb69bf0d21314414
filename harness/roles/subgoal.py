"""A subgoal: one intended state change with its target and an observable success criterion."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class Subgoal(BaseModel):
    """One intended state change with its target and an observable success criterion."""

    model_config = ConfigDict(extra="forbid")

    description: str = Field(min_length=1)
    target: str = ""
    success_criterion: str = Field(min_length=1)
    expects_holding: bool | None = None
