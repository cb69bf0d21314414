"""Evaluation metrics (paper section 4): success rate with its Wilson interval, wall time, time score."""

from __future__ import annotations

import math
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


Z95 = 1.959963984540054
"""The standard normal quantile of a two-sided 95% interval."""


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (as fractions in 0..1); (0, 1) for n = 0.
    7 successes of 10 give (0.397, 0.892)."""
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def difference_interval(s1: int, n1: int, s2: int, n2: int, z: float = Z95) -> tuple[float, float, float]:
    """p1 - p2 with Newcombe's hybrid score interval (his method 10, built from the two Wilson
    intervals): (difference, low, high) as fractions. Treats the two samples as independent,
    which is conservative for a perturbed condition and its control on the same seeds."""
    if n1 == 0 or n2 == 0:
        return (0.0, -1.0, 1.0)
    p1, p2 = s1 / n1, s2 / n2
    l1, u1 = wilson_interval(s1, n1, z)
    l2, u2 = wilson_interval(s2, n2, z)
    d = p1 - p2
    low = d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)
    high = d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)
    return (d, max(-1.0, low), min(1.0, high))


def mcnemar_exact(b: int, c: int) -> float:
    """McNemar's exact test of paired binary outcomes: the two-sided binomial test of the
    discordant pairs, `b` (only the first condition succeeded) against `c` (only the second),
    p = min(1, 2 P(X <= min(b, c))) for X ~ Binomial(b + c, 1/2); 1 without discordant pairs.
    b = 1, c = 9 gives 2 * (1 + 10) / 1024 = 0.0215."""
    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be non-negative, got {b} and {c}")
    n, k = b + c, min(b, c)
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2.0 * tail)
