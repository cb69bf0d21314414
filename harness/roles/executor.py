"""Executor role: subgoal + current observation + recent history -> a short action batch."""

from __future__ import annotations

from dataclasses import dataclass

from harness.actions import Proposal
from harness.geometry import offset_in_words
from harness.roles.base import RoleSpec, observation_images
from harness.roles.camera_notes import camera_notes
from harness.roles.inputs import ExecutorInput, TargetView
from harness.roles.planner import Subgoal
from harness.safety import SafetyEnvelope
from harness.state import Observation
from harness.vlm.protocol import VLMRequest

EXECUTOR = RoleSpec(name="executor", prompt="executor", schema=Proposal)


@dataclass(frozen=True)
class CycleRecord:
    """One executor cycle as the next cycle sees it: what was proposed and what was measured."""

    cycle: int
    assessment: str
    actions: str
    outcome: str
    error: str = ""

    def line(self) -> str:
        if self.error:
            return f"cycle {self.cycle}: proposal refused: {self.error}"
        return f"cycle {self.cycle}: {self.assessment} | ran: {self.actions} | measured: {self.outcome}"


def target_line(target: TargetView) -> str:
    """The grounding hint in the action vocabulary, from this cycle's measured tool pose."""
    if not target.located or target.position_mm is None or target.offset_mm is None:
        return f"{target.label}: not located in the camera views"
    x, y, z = target.position_mm
    return (f"{target.label} at x={x:.0f} y={y:.0f} z={z:.0f} mm (+/- {target.uncertainty_mm or 0:.0f} mm, views "
            f"disagree by {target.disagreement_mm or 0:.0f} mm, from {', '.join(target.views)}, located in cycle "
            f"{target.cycle_located}); from the tool now: {offset_in_words(target.offset_mm)}")


def executor_request(instruction: str, subgoal: Subgoal, obs: Observation, history: list[CycleRecord],
                     envelope: SafetyEnvelope, target: TargetView | None = None, memory_note: str = "",
                     evidence: list[str] | None = None, history_len: int = 6) -> VLMRequest[Proposal]:
    recent = "\n".join(r.line() for r in history[-history_len:]) or "(first cycle of this attempt)"
    lines = [
        f"Overall task (context only): {instruction}",
        f"Your subgoal: {subgoal.description}",
        f"Success criterion: {subgoal.success_criterion}",
        f"Robot: {obs.state.summary()}",
        f"Workspace limits: {envelope.describe_box()}; at most {envelope.max_translation_mm:.0f} mm per move, "
        f"{envelope.max_actions} actions per command.",
        "Cameras: " + "; ".join(camera_notes(obs)),
    ]
    if target is not None:
        lines.append(f"Target: {target_line(target)}")
    if memory_note:
        lines.append(f"Memory: {memory_note}")
    shown = list(evidence or [])[-4:]
    if shown:
        lines.append("Alerts and evidence: " + "; ".join(shown))
    lines.append(f"Recent cycles:\n{recent}")
    lines.append("What should the robot do next?")
    inputs = ExecutorInput(
        instruction=instruction,
        subgoal=subgoal,
        robot=obs.state,
        target=target,
        memory_note=memory_note,
        evidence=tuple(shown),
        history=tuple(r.line() for r in history[-history_len:]),
        last_error=history[-1].error if history else "",
    )
    return EXECUTOR.request("\n".join(lines), observation_images(obs), inputs)
