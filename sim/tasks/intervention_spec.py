"""Interventions as data (the paper's appendix F): triggers read from simulator state, effects,
and the specs a task lists. `sim.tasks.interventions` evaluates them during an episode."""

from __future__ import annotations

from dataclasses import dataclass

from sim.tasks.predicates import Relation

MIN_SHIFT_MM = 120.0


# ---- effects -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class DisplaceObject:
    """Teleport a scene item to (x_mm, y_mm) on the table; `yaw_deg` None keeps its yaw."""

    name: str
    x_mm: float
    y_mm: float
    yaw_deg: float | None = None

    def describe(self) -> str:
        yaw = "" if self.yaw_deg is None else f", yaw {self.yaw_deg:.0f} deg"
        return f"displace {self.name} to ({self.x_mm:.0f}, {self.y_mm:.0f}) mm{yaw}"


@dataclass(frozen=True)
class ReplaceInstruction:
    """Replace the episode's instruction and goal (the caller applies it; the scene is kept)."""

    instruction: str
    target: str
    receiver: str
    relation: Relation

    def describe(self) -> str:
        return f"replace the instruction with {self.instruction!r}"


Effect = DisplaceObject | ReplaceInstruction


# ---- triggers ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class GripperNear:
    obj: str
    radius_mm: float = 70.0
    above_top_mm: float = 80.0
    rearm_mm: float = 30.0

    def describe(self) -> str:
        return f"gripper within {self.radius_mm:.0f} mm of {self.obj} before grasping"


@dataclass(frozen=True)
class Transport:
    obj: str
    lift_mm: float = 40.0
    toward: str | None = None
    approach_frac: float = 0.3

    def __post_init__(self) -> None:
        if self.toward is not None and not 0.0 < self.approach_frac < 1.0:
            raise ValueError(f"transport toward {self.toward!r}: approach_frac must be in (0, 1)")

    def describe(self) -> str:
        toward = "" if self.toward is None else f" toward {self.toward} ({self.approach_frac:.0%} of the way)"
        return f"{self.obj} held {self.lift_mm:.0f} mm above the table{toward}"


Trigger = GripperNear | Transport


def gripper_near(obj: str, radius_mm: float = 70.0, above_top_mm: float = 80.0, rearm_mm: float = 30.0) -> GripperNear:
    return GripperNear(obj, radius_mm, above_top_mm, rearm_mm)


def transport(obj: str, lift_mm: float = 40.0, toward: str | None = None, approach_frac: float = 0.3) -> Transport:
    return Transport(obj, lift_mm, toward, approach_frac)


# ---- actions and specs -------------------------------------------------------------------------
@dataclass(frozen=True)
class Displace:
    """Move `name` to a freshly sampled valid table spot (objects get a new yaw within the jitter)."""

    name: str
    min_shift_mm: float = MIN_SHIFT_MM
    yaw_jitter_deg: float = 15.0


def displace(name: str, min_shift_mm: float = MIN_SHIFT_MM, yaw_jitter_deg: float = 15.0) -> Displace:
    return Displace(name, min_shift_mm, yaw_jitter_deg)


@dataclass(frozen=True)
class InterventionSpec:
    """When `trigger` is reached, do `action`; at most `max_count` times per episode."""

    trigger: Trigger
    action: Displace | ReplaceInstruction
    max_count: int = 1

    def __post_init__(self) -> None:
        if self.max_count < 1:
            raise ValueError(f"max_count must be >= 1, got {self.max_count}")

    def items(self) -> set[str]:
        """Every scene item the trigger or action refers to (the layout must contain them)."""
        out = {self.trigger.obj}
        if isinstance(self.trigger, Transport) and self.trigger.toward:
            out.add(self.trigger.toward)
        if isinstance(self.action, Displace):
            out.add(self.action.name)
        else:
            out |= {self.action.target, self.action.receiver}
        return out

    def describe(self) -> str:
        act = f"displace {self.action.name}" if isinstance(self.action, Displace) else \
            f"replace the instruction with {self.action.instruction!r}"
        times = "once" if self.max_count == 1 else f"up to {self.max_count} times"
        return f"{act} when {self.trigger.describe()}, {times}"


@dataclass(frozen=True)
class Fired:
    """One firing: the effect, when (sim time), which spec (index into the task's list), its count
    (1-based), the trigger's description and where the tool point was (mm) when it fired."""

    effect: Effect
    t_sim: float
    intervention: int
    count: int
    trigger: str
    tcp_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def describe(self) -> str:
        return f"t={self.t_sim:.2f} s: {self.effect.describe()} (#{self.count}; trigger: {self.trigger})"
