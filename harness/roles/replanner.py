"""Replanner role: rewrite the unfinished part of a plan from the current state."""

from __future__ import annotations

from harness.roles.base import RoleSpec, observation_images
from harness.roles.inputs import ReplannerInput
from harness.roles.planner import Plan, Subgoal
from harness.state import Observation
from harness.vlm.protocol import VLMRequest

REPLANNER = RoleSpec(name="replanner", prompt="replanner", schema=Plan)


def replanner_request(instruction: str, finished: list[Subgoal], remaining: list[Subgoal], reason: str,
                      obs: Observation, memory_note: str, evidence: list[str],
                      previous_instruction: str = "") -> VLMRequest[Plan]:
    done = "\n".join(f"- {s.description}" for s in finished) or "- (none)"
    todo = "\n".join(f"- {s.description}" for s in remaining) or "- (none)"
    changed = f"The instruction changed from {previous_instruction!r} to {instruction!r}.\n" if previous_instruction else ""
    text = (
        f"Task: {instruction}\n{changed}"
        f"Why a new plan is needed: {reason}\n"
        f"Finished (kept, do not repeat):\n{done}\n"
        f"Unfinished part of the old plan:\n{todo}\n"
        f"Robot now: {obs.state.summary()}\n"
        f"Memory: {memory_note or '(none)'}\n"
        f"Recent evidence:\n" + ("\n".join(f"- {e}" for e in evidence[-8:]) or "- (none)") + "\n"
        "Write the remaining steps."
    )
    inputs = ReplannerInput(instruction=instruction, reason=reason, finished=tuple(finished),
                            remaining=tuple(remaining), previous_instruction=previous_instruction)
    return REPLANNER.request(text, observation_images(obs, prefix="scene "), inputs)
