"""Shared pieces of the FakeRobot episode tests: scripts, event access, condition waits."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from harness.config import Budgets, EpisodeConfig
from harness.episode import Episode
from harness.events import Event
from harness.operator import OperatorChannel
from harness.testing import FakeRobot, ScriptedVLM, quiet_monitor
from harness.vlm.protocol import TextPart, VLMRequest

QUIET = {"motion_supervisor": quiet_monitor, "scene_monitor": quiet_monitor}


def field(event: Event, name: str) -> Any:
    """A payload field, whether the payload is a dict or a typed model."""
    payload: Any = event.payload
    return payload[name] if isinstance(payload, dict) else getattr(payload, name)


def kinds(events: list[Event]) -> list[str]:
    return [e.kind for e in events]


def text_of(request: VLMRequest[Any]) -> str:
    """Everything a model would read in a request, as one string."""
    return "\n".join(p.text for m in request.messages for p in m.content if isinstance(p, TextPart))


def move(direction: str, mm: float) -> dict[str, Any]:
    return {"type": "move", "direction": direction, "distance_mm": mm}


def propose(assessment: str, *actions: dict[str, Any], done: bool = False, **defaults: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"assessment": assessment, "done": done}
    if actions:
        out["command"] = {"actions": list(actions), **defaults}
    return out


def plan(*subgoals: tuple[str, bool | None]) -> dict[str, Any]:
    return {"subgoals": [{"description": d, "success_criterion": f"{d}: done", "expects_holding": h}
                         for d, h in subgoals]}


def memory_notes(request: VLMRequest[Any]) -> dict[str, Any]:
    return {"note": f"note after {text_of(request).count('- subgoal')} subgoal line(s)"}


class Recorder:
    """An event sink that lets a test wait for a condition on the events seen so far."""

    def __init__(self) -> None:
        self.events: list[Event] = []
        self._cond = threading.Condition()

    def __call__(self, event: Event) -> None:
        with self._cond:
            self.events.append(event)
            self._cond.notify_all()

    def wait(self, pred: Callable[[list[Event]], bool], timeout: float = 10.0) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: pred(self.events), timeout)


def episode(robot: FakeRobot, vlm: ScriptedVLM, instruction: str = "do it", *, sink: Recorder | None = None,
            budgets: Budgets | None = None, operator: OperatorChannel | None = None, **config: Any) -> Episode:
    monitor_period_s = config.pop("monitor_period_s", 5.0)
    cfg = EpisodeConfig(budgets=budgets or Budgets(), **config)
    return Episode(robot, vlm, instruction, cfg, sinks=[sink] if sink else None, sim_clock=robot.sim_time,
                   operator=operator, monitor_period_s=monitor_period_s)
