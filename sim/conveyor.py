"""A single-pass conveyor belt (the paper's appendix F, Dynamic Manipulation and Dynamic Reasoning).

`ConveyorSpec` (frozen data, part of a task) says where the belt runs on the table, how fast, and
which items start on it and where. `add_belt` draws it into a scene's MjSpec: a dark band on the
table with two low side rails and, where the spec sets `line_mm`, a yellow line across the belt,
visual only (no contacts: the items on it are moved by script, and once handed over they rest on
the table beneath). `Conveyor` is the per-episode state; its `control_hook` runs on the stepping
thread every control period:

- an item riding the belt is carried along it: every control period it is moved by speed x the
  period in the belt's direction (what physics did to it meanwhile stands: a finger that pushes it
  moves it, as on a real belt, instead of the script pressing it back into the finger);
- once both finger pads hold it (`ArmSim.held_by_contact`), it is handed to ordinary rigid-body
  dynamics for good, and where its centre was along the belt at that moment is recorded (the
  grasp's place: `RiderState.handed_along_mm`); one pushed off the side of the belt stops riding
  too, where it is;
- an item the belt carries past its end leaves the scene: it is parked out of reach and out of
  every camera's view, and never comes back (the motion does not loop).

`summary()` says, per rider, whether it was handed over or left the belt, when, and where.
`line_verdict(name)` says whether a rider was grasped downstream of the yellow line (the task
layer adds it to the success predicate: `sim.tasks.grasp_line`).
"""

from __future__ import annotations

import math
import threading
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

if TYPE_CHECKING:
    from sim.armsim import ArmSim

BELT_RGBA = (0.16, 0.17, 0.18, 1.0)
RAIL_RGBA = (0.55, 0.57, 0.60, 1.0)
LINE_RGBA = (0.98, 0.82, 0.08, 1.0)
LINE_WIDTH_MM = 12.0
"""The yellow line's width along the belt; it spans the belt's width between the rails."""
RAIL_HEIGHT_MM = 12.0
RAIL_WIDTH_MM = 8.0
PARKING_MM = (-900.0, 0.0, -700.0)
"""Where an item that left the belt is put: behind the robot on the floor, in no camera's view."""


@dataclass(frozen=True)
class Rider:
    """An item that starts on the belt: `start_mm` along the belt from its start, `offset_mm` across
    it (positive to the left of the motion), `yaw_deg` its heading on the table."""

    name: str
    start_mm: float
    offset_mm: float = 0.0
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class ConveyorSpec:
    """A straight belt on the table from `start_xy_mm` along `heading_deg` (0: +x, 90: +y) for
    `length_mm`, `width_mm` wide, moving its riders at `speed_mm_s` (the paper: 1.5 mm/s)."""

    start_xy_mm: tuple[float, float]
    heading_deg: float
    length_mm: float
    width_mm: float = 150.0
    speed_mm_s: float = 1.5
    riders: tuple[Rider, ...] = ()
    order: tuple[str, ...] = ()
    """The riders' names from downstream to upstream, where a task's reference needs their
    arrangement ("between the two bowls"); empty: the seed shuffles them (`seed_riders`)."""
    line_mm: float | None = None
    """A yellow line across the belt this far along it from its start (None: no line). A rider is
    downstream of it when its centre is farther along than `line_mm` (`downstream_of_line`)."""

    def __post_init__(self) -> None:
        if not self.length_mm > 0 or not self.width_mm > 0 or self.speed_mm_s < 0:
            raise ValueError(f"a belt needs length and width > 0 and speed >= 0, not {self.length_mm!r}, "
                             f"{self.width_mm!r}, {self.speed_mm_s!r}")
        if self.line_mm is not None and not 0.0 < self.line_mm < self.length_mm:
            raise ValueError(f"the yellow line must lie on the belt (0 < line_mm < {self.length_mm:g}), "
                             f"not {self.line_mm!r}")
        for r in self.riders:
            if not 0.0 <= r.start_mm <= self.length_mm or abs(r.offset_mm) > self.width_mm / 2:
                raise ValueError(f"rider {r.name!r} starts off the belt ({r.start_mm} mm along, {r.offset_mm} across)")

    @property
    def direction(self) -> np.ndarray:
        h = math.radians(self.heading_deg)
        return np.array([math.cos(h), math.sin(h)])

    @property
    def across(self) -> np.ndarray:
        d = self.direction
        return np.array([-d[1], d[0]])

    def point_mm(self, along_mm: float, offset_mm: float = 0.0) -> tuple[float, float]:
        """The table point `along_mm` along the belt and `offset_mm` across it."""
        p = np.asarray(self.start_xy_mm, float) + along_mm * self.direction + offset_mm * self.across
        return float(p[0]), float(p[1])

    def along_of(self, xy_mm: tuple[float, float] | np.ndarray) -> float:
        """How far along the belt (from its start, mm) the table point `xy_mm` lies."""
        return float((np.asarray(xy_mm, float)[:2] - np.asarray(self.start_xy_mm, float)) @ self.direction)

    def downstream_of_line(self, along_mm: float) -> bool:
        """Whether a centre `along_mm` along the belt is past the yellow line (False without one)."""
        return self.line_mm is not None and along_mm > self.line_mm

    def rider(self, name: str) -> Rider | None:
        return next((r for r in self.riders if r.name == name), None)

    def describe(self) -> dict[str, object]:
        return {"start_xy_mm": list(self.start_xy_mm), "heading_deg": self.heading_deg, "length_mm": self.length_mm,
                "width_mm": self.width_mm, "speed_mm_s": self.speed_mm_s, "line_mm": self.line_mm,
                "riders": [r.name for r in sorted(self.riders, key=lambda r: -r.start_mm)]}


def add_belt(spec: mujoco.MjSpec, belt: ConveyorSpec) -> None:
    """Draw the belt on the table of `spec` (world geoms, no contacts): the band, its rails and,
    where `belt.line_mm` is set, the yellow line across it (`conveyor_line`, just above the band)."""
    mid = belt.point_mm(belt.length_mm / 2)
    quat = [math.cos(math.radians(belt.heading_deg) / 2), 0.0, 0.0, math.sin(math.radians(belt.heading_deg) / 2)]
    wb = spec.worldbody
    wb.add_geom(name="conveyor_belt", type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[belt.length_mm / 2000.0, belt.width_mm / 2000.0, 0.0008], pos=[mid[0] / 1000.0, mid[1] / 1000.0, -0.0004],
                quat=quat, rgba=list(BELT_RGBA), contype=0, conaffinity=0)
    for side in (1, -1):
        p = belt.point_mm(belt.length_mm / 2, side * (belt.width_mm / 2 + RAIL_WIDTH_MM / 2))
        wb.add_geom(name=f"conveyor_rail_{'left' if side > 0 else 'right'}", type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=[belt.length_mm / 2000.0, RAIL_WIDTH_MM / 2000.0, RAIL_HEIGHT_MM / 2000.0],
                    pos=[p[0] / 1000.0, p[1] / 1000.0, RAIL_HEIGHT_MM / 2000.0], quat=quat, rgba=list(RAIL_RGBA),
                    contype=0, conaffinity=0)
    if belt.line_mm is not None:
        p = belt.point_mm(belt.line_mm)
        wb.add_geom(name="conveyor_line", type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=[LINE_WIDTH_MM / 2000.0, belt.width_mm / 2000.0, 0.0004],
                    pos=[p[0] / 1000.0, p[1] / 1000.0, 0.0002], quat=quat, rgba=list(LINE_RGBA), contype=0, conaffinity=0)


@dataclass(frozen=True)
class RiderState:
    """What became of a rider, in sim seconds since the belt started: `handed_at_s` (grasped off the
    belt), `left_at_s` (carried off its end), `off_side_at_s` (pushed off its side); none while it
    still rides. `handed_along_mm`: where its centre was along the belt when it was grasped (mm
    from the belt's start, as `ConveyorSpec.along_of` measures it)."""

    name: str
    handed_at_s: float | None = None
    left_at_s: float | None = None
    off_side_at_s: float | None = None
    handed_along_mm: float | None = None

    @property
    def riding(self) -> bool:
        return self.handed_at_s is None and self.left_at_s is None and self.off_side_at_s is None


class Conveyor:
    """One episode's belt (see the module docstring). `start(sim)` sets the time origin (the first
    control hook call does it otherwise); the hook runs on the stepping thread, `summary` anywhere."""

    def __init__(self, belt: ConveyorSpec) -> None:
        self.belt = belt
        self._lock = threading.Lock()
        self._t0: float | None = None
        self.last_s = 0.0
        """The belt's time (sim seconds since it started) at its last control period."""
        self._state = {r.name: RiderState(r.name) for r in belt.riders}

    def start(self, sim: ArmSim) -> None:
        self._t0 = float(sim.data.time)

    def along_mm(self, name: str, t_s: float) -> float:
        """Where rider `name` is on the belt at `t_s` sim seconds after the belt started, if nothing
        touched it: its start plus speed x time."""
        r = self.belt.rider(name)
        if r is None:
            raise KeyError(f"{name!r} does not ride the belt")
        return r.start_mm + self.belt.speed_mm_s * t_s

    def control_hook(self, sim: ArmSim) -> None:
        if self._t0 is None:
            self.start(sim)
        assert self._t0 is not None
        t = float(sim.data.time) - self._t0
        dt, self.last_s = t - self.last_s, t
        held = sim.held_by_contact()
        step = self.belt.speed_mm_s * max(0.0, dt) * self.belt.direction / 1000.0
        start = np.asarray(self.belt.start_xy_mm, float)
        for r in self.belt.riders:
            with self._lock:
                st = self._state[r.name]
            if not st.riding:
                continue
            item = sim.scene.item(r.name)
            xy = sim.data.qpos[item.qpos_adr:item.qpos_adr + 2]
            rel = xy * 1000.0 - start
            if held == r.name:
                along = round(float(rel @ self.belt.direction), 1)
                self._set(r.name, RiderState(r.name, handed_at_s=round(t, 3), handed_along_mm=along))
                continue
            if abs(float(rel @ self.belt.across)) > self.belt.width_mm / 2:
                self._set(r.name, RiderState(r.name, off_side_at_s=round(t, 3)))
                continue
            if float(rel @ self.belt.direction) > self.belt.length_mm:
                _park(sim, r.name)
                self._set(r.name, RiderState(r.name, left_at_s=round(t, 3)))
                continue
            xy += step

    def _set(self, name: str, state: RiderState) -> None:
        with self._lock:
            self._state[name] = state

    def snapshot_state(self) -> dict[str, Any]:
        """What a cycle snapshot keeps (stepping thread): the belt's clock and what became of each rider."""
        with self._lock:
            return {"t0": self._t0, "last_s": self.last_s, "riders": {n: asdict(s) for n, s in self._state.items()}}

    def restore(self, state: dict[str, Any]) -> None:
        with self._lock:
            self._t0, self.last_s = state["t0"], float(state["last_s"])
            self._state = {n: RiderState(**s) for n, s in state["riders"].items()}

    def state(self, name: str) -> RiderState:
        with self._lock:
            return self._state[name]

    def summary(self) -> dict[str, object]:
        with self._lock:
            states = list(self._state.values())
        return {"belt": self.belt.describe(),
                "riders": {s.name: {"handed_at_s": s.handed_at_s, "left_at_s": s.left_at_s,
                                    "off_side_at_s": s.off_side_at_s, "handed_along_mm": s.handed_along_mm}
                           for s in states}}

    def line_verdict(self, name: str) -> tuple[bool, str] | None:
        """Whether rider `name` was grasped off the belt downstream of the yellow line, with one line
        that says where (None: the belt has no line, or `name` does not ride it). A rider never
        grasped off the belt (still riding, carried off its end, pushed off its side and picked up
        from the table) fails: the grasp the instruction asks for did not happen on the belt."""
        line = self.belt.line_mm
        if line is None or name not in self._state:
            return None
        st = self.state(name)
        words = name.replace("_", " ")
        if st.handed_along_mm is None:
            how = ("carried off the belt's end" if st.left_at_s is not None else
                   "pushed off the belt's side" if st.off_side_at_s is not None else "still riding")
            return False, f"the {words} was never grasped off the belt ({how}); it must be picked up downstream of " \
                          f"the yellow line at {line:g} mm"
        past = st.handed_along_mm - line
        if self.belt.downstream_of_line(st.handed_along_mm):
            return True, f"the {words} was grasped {past:.0f} mm downstream of the yellow line " \
                         f"({st.handed_along_mm:g} mm along the belt, the line at {line:g} mm)"
        return False, f"the {words} was grasped {-past:.0f} mm upstream of the yellow line " \
                      f"({st.handed_along_mm:g} mm along the belt, the line at {line:g} mm): it must be picked up " \
                      "downstream of it"


def _park(sim: ArmSim, name: str) -> None:
    """Put a free item at rest at `PARKING_MM` (the physics step that follows runs mj_forward)."""
    item = sim.scene.item(name)
    d = sim.data
    d.qpos[item.qpos_adr:item.qpos_adr + 3] = np.asarray(PARKING_MM) / 1000.0
    d.qvel[item.qvel_adr:item.qvel_adr + 6] = 0.0
