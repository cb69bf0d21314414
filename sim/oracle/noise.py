"""The oracle's seeded error model: the mistakes real VLMs make, injected on purpose.

`wrong_target`: an approach goes for a distractor; `premature_done`: claims a subgoal is done
before it is (and drops the command); `malformed`: the answer text is broken JSON (the backend
re-asks, as a real client would); `ineffective_motion`: move distances undershoot to 30 %;
`latency_ms`: mean delay per call, with jitter.

Perception mode only (the Locator answers from segmentation renders): `locator_wrong_box`: in one
camera the box labelled as the target is drawn on a distractor; `locator_miss`: the target is not
reported in one camera. In perception mode `wrong_target` is the Locator's mistake too: in one
Locator answer every view's target box is drawn on the same distractor, so the estimate lands
on it.
The Verifier (ground truth in both modes): `verifier_false_success`: a failed step is judged a
success; `verifier_false_failure`: a step that succeeded is judged a failure.
"""

from __future__ import annotations

import random
import threading
from dataclasses import dataclass, fields

from sim.errors import SimError

RATE_FIELDS = ("wrong_target", "premature_done", "malformed", "ineffective_motion", "locator_wrong_box",
               "locator_miss", "verifier_false_success", "verifier_false_failure")


@dataclass(frozen=True)
class OracleNoise:
    wrong_target: float = 0.0
    premature_done: float = 0.0
    malformed: float = 0.0
    ineffective_motion: float = 0.0
    locator_wrong_box: float = 0.0
    locator_miss: float = 0.0
    verifier_false_success: float = 0.0
    verifier_false_failure: float = 0.0
    latency_ms: float = 0.0

    def __post_init__(self) -> None:
        for f in RATE_FIELDS:
            v = getattr(self, f)
            if not 0.0 <= v <= 1.0:
                raise SimError(f"oracle noise {f}={v} must be a probability in [0, 1]")
        if self.latency_ms < 0:
            raise SimError(f"oracle latency {self.latency_ms} ms must be >= 0")

    @classmethod
    def parse(cls, spec: str, latency_ms: float = 0.0) -> OracleNoise:
        """Parse 'wrong_target=0.2,premature_done=0.1' (empty string: no noise)."""
        values: dict[str, float] = {}
        for part in filter(None, (p.strip() for p in spec.split(","))):
            key, sep, raw = part.partition("=")
            key = key.strip()
            if not sep or key not in RATE_FIELDS:
                raise SimError(f"bad oracle noise item {part!r}; use NAME=RATE with NAME in {', '.join(RATE_FIELDS)}")
            try:
                values[key] = float(raw)
            except ValueError:
                raise SimError(f"bad oracle noise rate {raw!r} for {key}: not a number") from None
        return cls(**values, latency_ms=latency_ms)

    @property
    def active(self) -> bool:
        return any(getattr(self, f.name) for f in fields(self))

    def describe(self) -> str:
        parts = [f"{f}={getattr(self, f)}" for f in RATE_FIELDS if getattr(self, f)]
        if self.latency_ms:
            parts.append(f"latency={self.latency_ms:g}ms")
        return ",".join(parts) or "none"


class NoiseSource:
    """A seeded random stream shared by the oracle's roles (thread-safe)."""

    def __init__(self, noise: OracleNoise, seed: int) -> None:
        self.noise = noise
        self._rng = random.Random(seed)
        self._lock = threading.Lock()

    @property
    def rng(self) -> random.Random:
        """The stream itself (for snapshots: `getstate`/`setstate`)."""
        return self._rng

    def happens(self, rate: float) -> bool:
        if rate <= 0.0:
            return False
        with self._lock:
            return self._rng.random() < rate

    def choice(self, items: list[str]) -> str:
        with self._lock:
            return self._rng.choice(items)

    def latency_s(self) -> float:
        mean = self.noise.latency_ms / 1000.0
        if mean <= 0:
            return 0.0
        with self._lock:
            return max(0.0, self._rng.gauss(mean, 0.25 * mean))
