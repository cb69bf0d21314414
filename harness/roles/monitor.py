"""Motion Supervisor and Scene Monitor roles: alerts only, no action field.

Their schemas are their authority. The Motion Supervisor watches the motion that is running
and may say "stop" (the batch is cancelled at the next boundary or sub-step). The Scene Monitor
watches the task as a whole and can only report ("info"): it has no "stop" level, as its
prompt says, and no action field either.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict

from harness.alerts import AlertCategory, AlertLevel
from harness.roles.base import RoleSpec, observation_images
from harness.roles.inputs import MonitorInput
from harness.roles.planner import Subgoal
from harness.state import Observation
from harness.vlm.protocol import VLMRequest


class MonitorReport(BaseModel):
    """What the Motion Supervisor may say. No action field: it cannot start or replace a motion."""

    model_config = ConfigDict(extra="forbid")

    level: AlertLevel
    category: AlertCategory
    message: str = ""


class SceneReport(BaseModel):
    """What the Scene Monitor may say: a report, never a stop and never a motion."""

    model_config = ConfigDict(extra="forbid")

    level: Literal["none", "info"]
    category: AlertCategory
    message: str = ""


MOTION_SUPERVISOR = RoleSpec(name="motion_supervisor", prompt="motion_supervisor", schema=MonitorReport)
SCENE_MONITOR = RoleSpec(name="scene_monitor", prompt="scene_monitor", schema=SceneReport)

AnyReport = MonitorReport | SceneReport
MonitorSpec = RoleSpec[MonitorReport] | RoleSpec[SceneReport]


def monitor_request(spec: MonitorSpec, instruction: str, subgoal: Subgoal, obs: Observation,
                    running: str, recent: list[str], finished: bool = False) -> VLMRequest[AnyReport]:
    """`running` is the action executing as `obs` was captured (mid-motion), or with `finished`
    the one that has just completed (the synchronous schedule checks after each action)."""
    log = "\n".join(f"- {line}" for line in recent[-6:]) or "- (nothing yet)"
    if not running:
        now = "Running now: nothing (between motions)"
    elif finished:
        now = f"Just finished (the synchronous schedule checks after each action): {running}"
    else:
        now = f"Running now (the images were taken during it): {running}"
    text = (
        f"Task: {instruction}\n"
        f"Current step: {subgoal.description} (success: {subgoal.success_criterion})\n"
        f"{now}\n"
        f"Robot: {obs.state.summary()}\n"
        f"Recent motions, as measured:\n{log}\n"
        "Report."
    )
    inputs = MonitorInput(role=spec.name, instruction=instruction, subgoal=subgoal, running=running,  # type: ignore[arg-type]
                          recent=tuple(recent[-6:]), motions=len(recent), finished=finished)
    return spec.request(text, observation_images(obs), inputs, max_tokens=256)  # type: ignore[return-value]
