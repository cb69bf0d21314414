"""Planner role: instruction -> ordered subgoals with success criteria."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from harness.roles.base import RoleSpec, observation_images
from harness.roles.inputs import PlannerInput
from harness.roles.subgoal import Subgoal
from harness.state import Observation
from harness.vlm.protocol import VLMRequest

__all__ = ["PLANNER", "Plan", "Subgoal", "planner_request"]


class Plan(BaseModel):
    model_config = ConfigDict(extra="forbid")

    subgoals: list[Subgoal] = Field(min_length=1, max_length=10)
    rationale: str = ""


PLANNER = RoleSpec(name="planner", prompt="planner", schema=Plan)


def planner_request(instruction: str, obs: Observation) -> VLMRequest[Plan]:
    text = (
        f"Task: {instruction}\n"
        f"Robot: {obs.state.summary()}\n"
        "Write the plan."
    )
    return PLANNER.request(text, observation_images(obs, prefix="scene "), PlannerInput(instruction=instruction))
