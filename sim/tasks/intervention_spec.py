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
    """Replace the episode's instruction and goal (the caller applies it; the scene is kept).
    `keep_on_table`: objects the new instruction says to leave on the table (they must end
    released, at rest and borne by the table, besides the new goal's placement)."""

    instruction: str
    target: str
    receiver: str
    relation: Relation
    keep_on_table: tuple[str, ...] = ()
    set_down_first: bool = False
    """The target must first be put down on the table (prompt shift task 3) ..."""
    turn_on_first: str | None = None
    """... and this fixture turned on before the final placement, and kept on (task 3)."""
    avoid: str | None = None
    """An obstacle the robot, and what it holds, must not touch from now on (task 4)."""

    def describe(self) -> str:
        return f"replace the instruction with {self.instruction!r}"

    @property
    def staged(self) -> bool:
        """Whether the new goal asks for more than its placement (what `sim.tasks.stages` watches)."""
        return self.set_down_first or self.turn_on_first is not None or self.avoid is not None

    def items(self) -> set[str]:
        extra = {self.turn_on_first} if self.turn_on_first else set()
        return {self.target, self.receiver, *self.keep_on_table, *extra, *((self.avoid,) if self.avoid else ())}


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


@dataclass(frozen=True)
class GripperClosed:
    """The paper's gripper-closing event (prompt shift task 4): a positive closing command and
    `steps` consecutive control steps with under `still_mm` change of width. It does not certify
    a grasp; `obj` names what the close is meant for (the layout must place it)."""

    obj: str
    steps: int = 3
    still_mm: float = 1.0

    def describe(self) -> str:
        return (f"the gripper closing on the {self.obj}: a close command, then {self.steps} steps with under "
                f"{self.still_mm:g} mm change of width")


Trigger = GripperNear | Transport | GripperClosed


def gripper_closed(obj: str) -> GripperClosed:
    return GripperClosed(obj)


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
class Block:
    """Move `name` (an obstacle) into the way: onto the valid table spot nearest the straight path
    from the tool point to `toward`'s centre (the clearances of `Displace` apply, so it lands as
    close to the path as they allow; its clearance to the other items and to the held object is
    `clearance_mm`), upright."""

    name: str
    toward: str
    clearance_mm: float = 10.0


Action = Displace | Block | ReplaceInstruction


@dataclass(frozen=True)
class InterventionSpec:
    """When `trigger` is reached, do `action`; at most `max_count` times per episode."""

    trigger: Trigger
    action: Action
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
        elif isinstance(self.action, Block):
            out |= {self.action.name, self.action.toward}
        else:
            out |= self.action.items()
        return out

    def describe(self) -> str:
        act = f"displace {self.action.name}" if isinstance(self.action, Displace) else \
            f"move {self.action.name} into the way to {self.action.toward}" if isinstance(self.action, Block) else \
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
