"""Evaluation metrics over episode summaries (paper section 4): success rate, wall time, time score."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any


def time_score(success_pct: float, mean_wall_s: float) -> float:
    """Time-normalised success, 60 * s / T in percentage points per minute (s on 0..100)."""
    if mean_wall_s <= 0:
        return 0.0
    return 60.0 * success_pct / mean_wall_s


@dataclass(frozen=True)
class Aggregate:
    episodes: int
    successes: int
    mean_wall_s: float
    mean_cycles: float
    mean_vlm_calls: float
    failures: dict[str, int]

    @property
    def success_pct(self) -> float:
        return 100.0 * self.successes / self.episodes if self.episodes else 0.0

    @property
    def time_score(self) -> float:
        return time_score(self.success_pct, self.mean_wall_s)


def aggregate(summaries: Iterable[Mapping[str, Any]]) -> Aggregate:
    rows = list(summaries)
    n = len(rows)
    failures: dict[str, int] = {}
    for r in rows:
        if not r["success"]:
            key = str(r.get("failure") or "unknown")
            failures[key] = failures.get(key, 0) + 1
    return Aggregate(
        episodes=n,
        successes=sum(1 for r in rows if r["success"]),
        mean_wall_s=sum(float(r["wall_time_s"]) for r in rows) / n if n else 0.0,
        mean_cycles=sum(float(r["cycles"]) for r in rows) / n if n else 0.0,
        mean_vlm_calls=sum(float(r["vlm_calls"]) for r in rows) / n if n else 0.0,
        failures=failures,
    )
