"""Environment interventions with physical triggers (the paper's appendix F: scene and prompt shift).

A task lists `InterventionSpec`s (frozen data, in `intervention_spec`): a trigger evaluated every 50 ms control step from
simulator state, an action, and how often it may fire. `make_tracker(task, seed)` gives the
per-episode state; register its `control_hook` on the episode's SimRobot:

    tracker = make_tracker(task, seed, on_fire=None)
    robot.add_control_hook(tracker.control_hook)     # runs on the stepping thread
    ...
    for fired in tracker.drain():                    # any thread: what fired since the last drain
        log(fired.describe())
        if isinstance(fired.effect, ReplaceInstruction):
            ...  # the caller switches the episode's goal and instruction (TaskEnv's job)

`poll(sim)` evaluates the triggers, applies every `DisplaceObject` itself (teleporting the item
with `sim.world.set_object_pose`, on the stepping thread) and returns all fired effects;
`ReplaceInstruction` is only returned, never applied here. Triggers:

- `gripper_near(obj, radius_mm)`: the tool point's xy is within `radius_mm` of the object's
  centre and the tool is at most `above_top_mm` above the object's top, while the robot does not
  touch it and before it has ever been lifted. Re-armed once the tool is farther than
  `radius_mm + rearm_mm` away (a displaced object always lands that far away, so the next firing
  needs a new approach).
- `gripper_closed(obj)`: the paper's gripper-closing event: a positive close command (the gauge's
  close has begun and its command lies below the width) and `steps` (3) consecutive control steps
  with under `still_mm` (1 mm) change of width. It does not certify a grasp.
- `transport(obj, toward=...)`: the object is held (both pads) with its bottom more than `lift_mm`
  above the table. Without `toward` it fires once per transport phase (re-armed after the object
  has been put down or released). With `toward` (a receiver) it fires once the object has covered
  `approach_frac` of its xy distance to that receiver, measured from where the phase started or
  from the previous firing (so a displaced receiver must be approached afresh).

`Block(name, toward)` moves an obstacle into the way: to the valid spot (as below, no minimum
shift, its own clearance) nearest the straight path from the tool point to `toward`, clear of
the held object.

Displacement targets are sampled from the tracker's seeded generator: inside the reachable region
(x 300..560, y -260..260 mm), at least `min_shift_mm` from the old spot, clear of every other item
(footprint circles plus a clearance), away from the robot base, and never under the gripper.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from sim.catalog import get_entry
from sim.tasks.intervention_spec import (
    MIN_SHIFT_MM,
    Block,
    Displace,
    DisplaceObject,
    Effect,
    Fired,
    GripperClosed,
    GripperNear,
    InterventionSpec,
    ReplaceInstruction,
    Transport,
    Trigger,
    displace,
    gripper_closed,
    gripper_near,
    transport,
)
from sim.tasks.layout import footprint_radius_mm
from sim.world import set_object_pose

__all__ = ["MIN_SHIFT_MM", "Block", "Displace", "DisplaceObject", "Effect", "Fired", "GripperClosed", "GripperNear",
           "InterventionSpec", "InterventionTracker", "ReplaceInstruction", "Transport", "Trigger", "displace",
           "gripper_closed", "gripper_near", "make_tracker", "sample_spot", "transport"]

if TYPE_CHECKING:
    from sim.armsim import ArmSim
    from sim.tasks.spec import TaskSpec

REACH_X_MM = (300.0, 560.0)
REACH_Y_MM = (-260.0, 260.0)
CLEARANCE_MM = 20.0  # between footprint circles of a displaced item and the others
BASE_KEEPOUT_MM = 150.0  # a displaced footprint stays this far from the robot's base axis
FINGER_CLEAR_MM = 60.0  # a displaced item's footprint edge stays this far from the tool point's xy
_CANDIDATES = 512


@dataclass
class _State:
    count: int = 0
    armed: bool = True
    in_phase: bool = False
    ref_mm: float | None = None
    lost_ticks: int = 0
    grasped_once: bool = False
    skipped: int = 0  # firings that found no valid displacement spot (retried next step)
    widths: list[float] = field(default_factory=list)  # gripper_closed: the last widths (mm), one per step


# ---- per-step readers (cheap: a few array reads, no snapshot) ---------------------------------
def _pos_mm(sim: ArmSim, name: str) -> tuple[float, float, float]:
    p = sim.data.xpos[sim.scene.item(name).body_id]
    return float(p[0] * 1000.0), float(p[1] * 1000.0), float(p[2] * 1000.0)


def _tcp_mm(sim: ArmSim) -> tuple[float, float, float]:
    p = sim.data.site_xpos[sim.tcp_site]
    return float(p[0] * 1000.0), float(p[1] * 1000.0), float(p[2] * 1000.0)


def _held_lifted(sim: ArmSim, obj: str, lift_mm: float) -> bool:
    return _pos_mm(sim, obj)[2] > lift_mm and sim.held_by_contact() == obj


def sample_spot(rng: np.random.Generator, sim: ArmSim, name: str, min_shift_mm: float = MIN_SHIFT_MM,
                min_tcp_mm: float = 0.0, clearance_mm: float = CLEARANCE_MM,
                near_path: tuple[tuple[float, float], tuple[float, float]] | None = None) -> tuple[float, float] | None:
    """A valid new table spot for item `name`, or None if none of the sampled candidates fits.

    Valid: centre in the reachable region, >= min_shift_mm from its current centre, footprint
    circles clear of every other item by clearance_mm, footprint >= BASE_KEEPOUT_MM from the
    robot base, centre >= max(min_tcp_mm, footprint + FINGER_CLEAR_MM) from the tool point's xy.
    `near_path` (two xy points, mm): of the valid candidates, the one nearest that segment."""
    r = footprint_radius_mm(sim.scene.item(name).entry.name)
    old = _pos_mm(sim, name)
    tcp = _tcp_mm(sim)
    xs = rng.uniform(*REACH_X_MM, _CANDIDATES)
    ys = rng.uniform(*REACH_Y_MM, _CANDIDATES)
    ok = np.hypot(xs - old[0], ys - old[1]) >= min_shift_mm
    ok &= np.hypot(xs, ys) - r >= BASE_KEEPOUT_MM
    ok &= np.hypot(xs - tcp[0], ys - tcp[1]) >= max(min_tcp_mm, r + FINGER_CLEAR_MM)
    for other, item in sim.scene.items.items():
        if other == name:
            continue
        p = _pos_mm(sim, other)
        ok &= np.hypot(xs - p[0], ys - p[1]) >= r + footprint_radius_mm(item.entry.name) + clearance_mm
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return None
    k = int(idx[0])
    if near_path is not None:
        a, b = np.asarray(near_path[0], float), np.asarray(near_path[1], float)
        ab = b - a
        u = np.clip(((xs - a[0]) * ab[0] + (ys - a[1]) * ab[1]) / max(1e-9, float(ab @ ab)), 0.0, 1.0)
        off = np.hypot(xs - (a[0] + u * ab[0]), ys - (a[1] + u * ab[1]))
        k = int(idx[np.argmin(off[idx])])
    return round(float(xs[k]), 1), round(float(ys[k]), 1)


class InterventionTracker:
    """Per-episode trigger state for a task's interventions. `poll`/`control_hook` run on the
    SimRobot's stepping thread; `drain`, `history`, `counts` and `summary` may be read anywhere."""

    def __init__(self, specs: Sequence[InterventionSpec], seed: int,
                 on_fire: Callable[[Fired], None] | None = None) -> None:
        self.specs = tuple(specs)
        self.seed = seed
        self.on_fire = on_fire
        self._rng = np.random.default_rng([seed, 0x5EED])
        self._states = [_State() for _ in self.specs]
        self._lock = threading.Lock()
        self._history: list[Fired] = []
        self._pending: list[Fired] = []

    # ---- stepping thread ----------------------------------------------------------------------
    def control_hook(self, sim: ArmSim) -> None:
        """`SimRobot.add_control_hook(tracker.control_hook)`: poll; fired effects go to `drain()`."""
        self.poll(sim)

    def poll(self, sim: ArmSim) -> list[Effect]:
        """Evaluate every trigger once; apply displacements; return the effects that fired."""
        fired: list[Effect] = []
        for i, (spec, st) in enumerate(zip(self.specs, self._states, strict=True)):
            if st.count >= spec.max_count or not self._triggered(sim, spec.trigger, st):
                continue
            effect = self._effect(sim, spec, st)
            if effect is None:
                st.skipped += 1
                continue
            self._disarm(sim, spec.trigger, st)
            st.count += 1
            if isinstance(effect, DisplaceObject):
                set_object_pose(sim, effect.name, effect.x_mm, effect.y_mm, None, effect.yaw_deg)
            record = Fired(effect, float(sim.data.time), i, st.count, spec.trigger.describe(), _tcp_mm(sim))
            with self._lock:
                self._history.append(record)
                self._pending.append(record)
            fired.append(effect)
            if self.on_fire is not None:
                self.on_fire(record)
        return fired

    def _triggered(self, sim: ArmSim, trig: Trigger, st: _State) -> bool:
        if isinstance(trig, GripperClosed):
            st.widths = [*st.widths[1 - trig.steps:], sim.gap_m() * 1000.0]
            reading = sim.gripper.reading()
            closing = reading.commanded_mm < reading.width_mm and reading.closed_by_mm > 0.0
            still = len(st.widths) >= trig.steps and max(st.widths) - min(st.widths) < trig.still_mm
            return closing and still
        if isinstance(trig, GripperNear):
            if st.grasped_once:
                return False
            x, y, z = _pos_mm(sim, trig.obj)
            top = z + get_entry(sim.scene.item(trig.obj).entry.name).height_mm
            tx, ty, tz = _tcp_mm(sim)
            d = math.hypot(tx - x, ty - y)
            if not st.armed:
                st.armed = d > trig.radius_mm + trig.rearm_mm
                return False
            if d > trig.radius_mm or tz > top + trig.above_top_mm:
                return False
            if z > 20.0 and sim.held_by_contact() == trig.obj:
                st.grasped_once = True
                return False
            return trig.obj not in sim.robot_object_contacts()
        held = _held_lifted(sim, trig.obj, trig.lift_mm)
        if not held:
            st.lost_ticks += 1
            if st.in_phase and st.lost_ticks >= 3:  # put down or released (not a one-step flicker)
                st.in_phase, st.ref_mm, st.armed = False, None, True
            return False
        st.lost_ticks = 0
        st.in_phase = True
        if trig.toward is None:
            return st.armed
        ox, oy, _ = _pos_mm(sim, trig.obj)
        rx, ry, _ = _pos_mm(sim, trig.toward)
        d = math.hypot(rx - ox, ry - oy)
        if st.ref_mm is None:
            st.ref_mm = d
            return False
        return d <= st.ref_mm * (1.0 - trig.approach_frac)

    def _disarm(self, sim: ArmSim, trig: Trigger, st: _State) -> None:
        st.armed = False
        st.ref_mm = None  # transport toward: the next approach is measured from the next step

    def _effect(self, sim: ArmSim, spec: InterventionSpec, st: _State) -> Effect | None:
        act = spec.action
        if isinstance(act, ReplaceInstruction):
            return act
        if isinstance(act, Block):
            return self._block(sim, act)
        item = sim.scene.item(act.name)
        min_tcp = 0.0
        trig = spec.trigger
        if isinstance(trig, GripperNear) and trig.obj == act.name:
            min_tcp = trig.radius_mm + trig.rearm_mm + 10.0
        held = sim.held_by_contact()
        if held is not None and held != act.name:  # clear of the carried object, which hangs at the tool
            min_tcp = max(min_tcp, footprint_radius_mm(item.entry.name) + footprint_radius_mm(
                sim.scene.item(held).entry.name) + CLEARANCE_MM)
        spot = sample_spot(self._rng, sim, act.name, act.min_shift_mm, min_tcp)
        if spot is None:
            return None
        yaw = None
        if item.entry.graspable:
            yaw = round(float(self._rng.uniform(-act.yaw_jitter_deg, act.yaw_jitter_deg)), 1) if act.yaw_jitter_deg > 0 else 0.0
        return DisplaceObject(act.name, spot[0], spot[1], yaw)

    def _block(self, sim: ArmSim, act: Block) -> Effect | None:
        held = sim.held_by_contact()
        r_held = footprint_radius_mm(sim.scene.item(held).entry.name) if held is not None else 0.0
        min_tcp = footprint_radius_mm(sim.scene.item(act.name).entry.name) + r_held + act.clearance_mm
        tcp = _tcp_mm(sim)
        dest = _pos_mm(sim, act.toward)
        spot = sample_spot(self._rng, sim, act.name, 0.0, min_tcp, act.clearance_mm,
                           near_path=((tcp[0], tcp[1]), (dest[0], dest[1])))
        return None if spot is None else DisplaceObject(act.name, spot[0], spot[1], 0.0)

    # ---- snapshots (stepping thread) ----------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """The trigger states, the seeded generator and the firings so far, as JSON-ready data."""
        with self._lock:
            history = [{"effect": asdict(f.effect) if isinstance(f.effect, DisplaceObject) else None,
                        "t_sim": f.t_sim, "intervention": f.intervention, "count": f.count, "trigger": f.trigger,
                        "tcp_mm": list(f.tcp_mm)} for f in self._history]
        return {"rng": self._rng.bit_generator.state, "states": [asdict(st) for st in self._states],
                "history": history}

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from `state()` of a tracker of the same task (a fork)."""
        if len(state["states"]) != len(self.specs):
            raise ValueError(f"the snapshot has {len(state['states'])} intervention states, this task "
                             f"{len(self.specs)}")
        self._rng.bit_generator.state = state["rng"]
        self._states = [_State(**st) for st in state["states"]]
        history = []
        for f in state["history"]:
            effect = DisplaceObject(**f["effect"]) if f["effect"] is not None else self.specs[f["intervention"]].action
            history.append(Fired(effect, f["t_sim"], f["intervention"], f["count"], f["trigger"], tuple(f["tcp_mm"])))
        with self._lock:
            self._history, self._pending = history, []

    # ---- any thread -------------------------------------------------------------------------
    def drain(self) -> list[Fired]:
        """Firings since the last drain, oldest first."""
        with self._lock:
            out, self._pending = self._pending, []
        return out

    @property
    def history(self) -> list[Fired]:
        with self._lock:
            return list(self._history)

    @property
    def counts(self) -> tuple[int, ...]:
        return tuple(st.count for st in self._states)

    @property
    def triggered(self) -> bool:
        """Whether any intervention fired (scored separately from task success, as in the paper)."""
        return any(st.count for st in self._states)

    def summary(self) -> dict[str, object]:
        return {
            "triggered": self.triggered,
            "interventions": [
                {"spec": spec.describe(), "fired": st.count, "max": spec.max_count, "no_spot": st.skipped}
                for spec, st in zip(self.specs, self._states, strict=True)
            ],
            "fired": [f.describe() for f in self.history],
        }


def make_tracker(task: TaskSpec, seed: int, on_fire: Callable[[Fired], None] | None = None) -> InterventionTracker:
    """The per-episode tracker for `task`'s interventions (an empty one for tasks without any).
    `on_fire` (optional) is called on the stepping thread for every firing, right after it is
    applied: keep it quick and non-blocking (e.g. `OperatorChannel.change_prompt`)."""
    return InterventionTracker(task.interventions, seed, on_fire)
