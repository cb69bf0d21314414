"""Whether a fork reproduces its origin: the origin's events after the snapshot against the fork's.

"Reproduces" means: the same main-loop events in the same order with the same content — plans,
subgoal starts and ends, the main roles' answers (Planner, Replanner, Executor, Verifier,
Locator: their raw text), proposals, refusals, every action's start and measured end, target
estimates, verdicts, interventions, prompt changes — with every number within `tolerance` (mm,
degrees, seconds), and the same end (status, failure, cycles, subgoals, replans).

Left out, because they are timed by the wall clock and differ between two runs of the same
episode: the Monitor's and the Memory writer's calls, alerts and notes (their number depends on
how long the main loop takes: identical runs made 23 and 24 model calls), frames, the pose
stream, and wall-clock fields (latency, `t_wall`, `wall_time_s`, `vlm_calls`).

The fork's own prologue — its start, the restored plan and the resumed attempt's `subgoal_start`
— stands for what the origin did before the snapshot and is not compared.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from harness.events import EpisodeEndPayload, Event, SubgoalStartPayload, VLMCallPayload

COMPARED_KINDS = frozenset({"plan", "subgoal_start", "subgoal_end", "proposal", "proposal_rejected", "action_start",
                            "action_end", "target_estimate", "verdict", "intervention", "prompt_change", "vlm_call",
                            "episode_end"})
BACKGROUND_ROLES = frozenset({"motion_supervisor", "scene_monitor", "memory"})
END_FIELDS = ("status", "failure", "agent_done", "cycles", "subgoals_done", "subgoals_total", "replans")
WALL_FIELDS = frozenset({"latency_s", "prompt_tokens", "completion_tokens", "attempts", "model", "backend"})
TOLERANCE = 1e-3
"""mm, degrees and seconds: measured motions of a paused-clock fork agree to the last bit."""


@dataclass(frozen=True)
class Reproduction:
    reproduced: bool
    compared: int
    """How many main-loop events of the origin after the snapshot were compared."""
    first_difference: str | None
    max_deviation: float
    """The largest difference of a compared number (mm, degrees or seconds)."""

    def line(self) -> str:
        if self.reproduced:
            return (f"reproduced: {self.compared} main-loop events after the snapshot agree (numbers within "
                    f"{self.max_deviation:.3g} of each other)")
        return f"not reproduced after {self.compared} main-loop events: {self.first_difference}"


def comparable(event: Event) -> dict[str, Any] | None:
    """The part of `event` a reproduction compares, or None when it is not compared."""
    p = event.payload
    if event.kind not in COMPARED_KINDS:
        return None
    if isinstance(p, VLMCallPayload):
        if p.role in BACKGROUND_ROLES:
            return None
        return {"kind": "vlm_call", "role": p.role, "ok": p.ok, "raw_text": p.raw_text, "error": p.error}
    if isinstance(p, EpisodeEndPayload):
        return {"kind": "episode_end", **{f: getattr(p, f) for f in END_FIELDS}}
    data = p.model_dump(mode="json")
    return {k: v for k, v in data.items() if k not in WALL_FIELDS}


def after_prologue(fork: Sequence[Event]) -> list[Event]:
    """The fork's events from its resumed attempt's first cycle on."""
    starts = [i for i, e in enumerate(fork) if isinstance(e.payload, SubgoalStartPayload)]
    return list(fork[starts[0] + 1:]) if starts else list(fork)


def compare(origin: Sequence[Event], since_seq: int, fork: Sequence[Event],
            tolerance: float = TOLERANCE) -> Reproduction:
    """Does `fork` (all its events) reproduce `origin`'s events with `seq >= since_seq`?"""
    a = [c for c in (comparable(e) for e in origin if e.seq >= since_seq) if c is not None]
    b = [c for c in (comparable(e) for e in after_prologue(fork)) if c is not None]
    worst = 0.0
    for i, (x, y) in enumerate(zip(a, b, strict=False)):
        ok, dev, where = _same(x, y, tolerance)
        worst = max(worst, dev)
        if not ok:
            u, v = _window(_at(x, where), _at(y, where))
            return Reproduction(False, i, f"event {i} ({x.get('kind')}) differs at {where}: origin {u}, fork {v}",
                                worst)
    if len(a) != len(b):
        longer, which = (a, "origin") if len(a) > len(b) else (b, "fork")
        extra = longer[min(len(a), len(b))]
        return Reproduction(False, min(len(a), len(b)), f"the {which} goes on with {extra.get('kind')} after "
                            f"{min(len(a), len(b))} matching events", worst)
    return Reproduction(True, len(a), None, worst)


def _same(x: Any, y: Any, tol: float, where: str = "") -> tuple[bool, float, str]:
    if isinstance(x, bool) or isinstance(y, bool) or x is None or y is None or isinstance(x, str):
        return x == y, 0.0, where
    if isinstance(x, int | float) and isinstance(y, int | float):
        dev = abs(float(x) - float(y))
        return (dev <= tol or (math.isnan(x) and math.isnan(y))), dev, where
    if isinstance(x, dict) and isinstance(y, dict):
        if set(x) != set(y):
            return False, 0.0, f"{where}.keys"
        worst = 0.0
        for k in x:
            ok, dev, w = _same(x[k], y[k], tol, f"{where}.{k}" if where else str(k))
            worst = max(worst, dev)
            if not ok:
                return False, worst, w
        return True, worst, where
    if isinstance(x, list) and isinstance(y, list):
        if len(x) != len(y):
            return False, 0.0, f"{where}.length"
        worst = 0.0
        for i, (u, v) in enumerate(zip(x, y, strict=True)):
            ok, dev, w = _same(u, v, tol, f"{where}[{i}]")
            worst = max(worst, dev)
            if not ok:
                return False, worst, w
        return True, worst, where
    return x == y, 0.0, where


def _at(value: Any, where: str) -> Any:
    for part in where.replace("[", ".[").split("."):
        if not part or part in ("keys", "length"):
            continue
        try:
            value = value[int(part[1:-1])] if part.startswith("[") else value[part]
        except (KeyError, IndexError, TypeError, ValueError):
            return value
    return value


def _window(a: Any, b: Any, width: int = 60) -> tuple[str, str]:
    """Both values shown short; two long strings around where they first differ."""
    if isinstance(a, str) and isinstance(b, str) and max(len(a), len(b)) > 2 * width:
        i = next((k for k, (p, q) in enumerate(zip(a, b, strict=False)) if p != q), min(len(a), len(b)))
        lo = max(0, i - width // 2)
        return (f"...{a[lo:lo + width]!r}...", f"...{b[lo:lo + width]!r}...")
    return _short(a), _short(b)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 160 else text[:157] + "..."
