"""Grounding within one attempt: when to ask the Locator, and what the Executor is told each cycle.

The Locator is asked on the first cycle of an attempt, again on every cycle while the target is
not located, whenever the Monitor has raised a new alert since the last estimate (a scene
change, a dropped or wrong object), and, on a scene that
moves (`relocate_every` > 0), every few cycles. Between estimates the target's position is
kept, but its offset from the tool is recomputed every cycle from the tool pose measured for
that cycle, so the Executor is never told to descend 320 mm when it is already at the object.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from harness.grounding import Box, TargetEstimate, label_matches, locate, same_words
from harness.roles.inputs import TargetView
from harness.roles.locator import Detections
from harness.snapshot import TrackerState
from harness.state import CameraModel, Observation, Vec3


@dataclass(frozen=True)
class LocatorReading:
    """One Locator answer split into the target's boxes and the rest (context)."""

    target_boxes: dict[str, Box]
    other_labels: tuple[str, ...]


def split_detections(target: str, detections: Detections, cameras: dict[str, CameraModel]) -> LocatorReading:
    """The requested target's box per camera (the first box whose label names it) and the
    labels of everything else the Locator reported. When some box carries the target's own words
    exactly, only such boxes count: a label with fewer words then names something else (the
    "wooden cabinet 1" around its "wooden cabinet 1 cabinet middle" drawer, in a view that does
    not see the drawer)."""
    mine: dict[str, Box] = {}
    others: list[str] = []
    exact = any(d.camera in cameras and same_words(target, d.label) for d in detections.detections)
    for d in detections.detections:
        if d.camera not in cameras:
            continue
        if label_matches(target, d.label) and (not exact or same_words(target, d.label)):
            mine.setdefault(d.camera, d.box)
        elif d.label not in others:
            others.append(d.label)
    return LocatorReading(mine, tuple(others))


@dataclass
class TargetTracker:
    """The target estimate of one attempt and the rule for refreshing it."""

    label: str
    relocate_every: int = 0
    estimate: TargetEstimate | None = None
    reading: LocatorReading | None = None
    located_cycle: int = -1
    _alerts_seen: int = 0
    _asked: bool = field(default=False, repr=False)

    def needs_locating(self, cycle: int, alerts: int) -> bool:
        """Whether to ask the Locator before this cycle's proposal (`alerts`: the Monitor's
        non-trivial alerts so far in this attempt)."""
        if not self.label:
            return False
        if not self._asked or alerts > self._alerts_seen:
            return True
        if self.estimate is None:
            return True  # not located last cycle: look again (the tool may have moved out of the way)
        return self.relocate_every > 0 and cycle - self.located_cycle >= self.relocate_every

    def update(self, cycle: int, alerts: int, reading: LocatorReading, obs: Observation) -> TargetEstimate | None:
        cams = {name: f.camera for name, f in obs.frames.items()}
        self._asked, self._alerts_seen, self.located_cycle, self.reading = True, alerts, cycle, reading
        self.estimate = locate(self.label, reading.target_boxes, cams, obs.frames)
        return self.estimate

    def state(self) -> TrackerState:
        """What a cycle snapshot keeps of this tracker (`harness.snapshot`)."""
        reading = self.reading
        return TrackerState(label=self.label, relocate_every=self.relocate_every, asked=self._asked,
                            alerts_seen=self._alerts_seen, located_cycle=self.located_cycle, estimate=self.estimate,
                            reading_boxes=None if reading is None else dict(reading.target_boxes),
                            reading_others=[] if reading is None else list(reading.other_labels))

    @classmethod
    def from_state(cls, s: TrackerState) -> TargetTracker:
        reading = None if s.reading_boxes is None else LocatorReading(dict(s.reading_boxes), tuple(s.reading_others))
        return cls(s.label, s.relocate_every, s.estimate, reading, s.located_cycle, _alerts_seen=s.alerts_seen,
                   _asked=s.asked)

    def view(self, tool_mm: Vec3) -> TargetView | None:
        """What the Executor is told this cycle, with the offset from `tool_mm` (measured now)."""
        if not self.label or not self._asked:
            return None
        est = self.estimate
        if est is None:
            return TargetView(label=self.label, located=False, cycle_located=self.located_cycle)
        return TargetView(label=est.label, located=True, position_mm=est.position_mm, offset_mm=est.offset_from(tool_mm),
                          uncertainty_mm=est.uncertainty_mm, disagreement_mm=est.disagreement_mm, views=est.views,
                          cycle_located=self.located_cycle)
