"""What a prompt-shift instruction asks for besides its placement, watched through the episode.

Prompt shift task 3 ("First put the chocolate pudding down on the table, turn on the stove and
keep it on, and then continue putting the chocolate pudding on the plate."): the target must be
set down on the table after the change, the stove turned on after that, still on at the end, and
the final placement made after it came on. The paper's own check records only whether the stove
was on before the final placement; this one also checks the set-down and that the stove stayed on,
which the instruction asks for. Task 4 ("Avoid the obstacle and continue ..."): from the change
on, neither the robot nor the object it holds touches the obstacle.

`StageWatch.control_hook` runs on the stepping thread every control period (50 ms) once a staged
`ReplaceInstruction` is in force (`start`); `check` turns the record into the judge's lines.
"""

from __future__ import annotations

import threading
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from sim.fixtures import KNOB_JOINT, KNOB_ON_RAD
from sim.tasks.intervention_spec import ReplaceInstruction

if TYPE_CHECKING:
    from sim.armsim import ArmSim

SET_DOWN_STEPS = 3  # released and touching only the table (and what it stands on) for this many steps


@dataclass
class StageRecord:
    """Sim times (s) of the watched events; None: not (yet) seen."""

    changed_at: float | None = None
    set_down_at: float | None = None
    on_since: float | None = None  # the start of the fixture's current "on" period
    on_now: bool = False
    last_release_at: float | None = None
    touched_obstacle_at: float | None = None
    touched_by: str = ""


class StageWatch:
    """Records, per control period, the events a staged instruction is judged by."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._goal: ReplaceInstruction | None = None
        self._record = StageRecord()
        self._down_steps = 0
        self._held_before = False
        self._knob: int | None = None

    def start(self, goal: ReplaceInstruction, t_sim: float) -> None:
        """From now on watch `goal` (called on the stepping thread when the change fires)."""
        with self._lock:
            self._goal = goal if goal.staged else None
            self._record = StageRecord(changed_at=t_sim)
            self._down_steps = 0
            self._knob = None

    def control_hook(self, sim: ArmSim) -> None:
        goal = self._goal
        if goal is None:
            return
        t = float(sim.data.time)
        held = sim.held_by_contact()
        holding_target = held == goal.target
        with self._lock:
            rec = self._record
            if self._held_before and not holding_target:
                rec.last_release_at = t
            self._held_before = holding_target
            if goal.set_down_first and rec.set_down_at is None:
                self._watch_set_down(sim, goal, t, holding_target)
            if goal.turn_on_first is not None:
                on = self._knob_on(sim, goal.turn_on_first)
                if on and not rec.on_now:
                    rec.on_since = t
                rec.on_now = on
            if goal.avoid is not None and rec.touched_obstacle_at is None:
                self._watch_obstacle(sim, goal, goal.avoid, t, held)

    def _watch_set_down(self, sim: ArmSim, goal: ReplaceInstruction, t: float, holding: bool) -> None:
        contacts = sim.item_contacts()[goal.target]
        touching_robot = goal.target in sim.robot_object_contacts()
        down = not holding and not touching_robot and "table" in contacts
        self._down_steps = self._down_steps + 1 if down else 0
        if self._down_steps >= SET_DOWN_STEPS:
            self._record.set_down_at = t

    def _knob_on(self, sim: ArmSim, fixture: str) -> bool:
        if self._knob is None:
            self._knob = int(sim.model.joint(f"{fixture}/{KNOB_JOINT}").qposadr[0])
        return float(sim.data.qpos[self._knob]) >= KNOB_ON_RAD

    def _watch_obstacle(self, sim: ArmSim, goal: ReplaceInstruction, obstacle: str, t: float, held: str | None) -> None:
        if obstacle in sim.robot_object_contacts():
            self._record.touched_obstacle_at, self._record.touched_by = t, "the robot"
        elif held is not None and obstacle in sim.item_contacts()[held]:
            self._record.touched_obstacle_at, self._record.touched_by = t, f"the held {held}"

    def state(self) -> dict[str, Any]:
        """What a snapshot keeps (stepping thread): the goal watched and the record so far."""
        with self._lock:
            return {"goal": None if self._goal is None else asdict(self._goal), "record": asdict(self._record),
                    "down_steps": self._down_steps, "held_before": self._held_before}

    def restore(self, state: dict[str, Any]) -> None:
        goal = state["goal"]
        with self._lock:
            self._goal = None if goal is None else ReplaceInstruction(**{**goal, "keep_on_table": tuple(goal["keep_on_table"])})
            self._record = StageRecord(**state["record"])
            self._down_steps, self._held_before, self._knob = state["down_steps"], state["held_before"], None

    def record(self) -> StageRecord:
        with self._lock:
            return StageRecord(**vars(self._record))

    def check(self, goal: ReplaceInstruction) -> tuple[bool, tuple[str, ...]]:
        """Whether the record meets `goal`'s stages, one line per stage."""
        rec = self.record()
        lines: list[str] = []
        ok = True
        if goal.set_down_first:
            done = rec.set_down_at is not None
            ok &= done
            lines.append(f"{goal.target} put down on the table after the change: "
                         + (f"yes, at t={rec.set_down_at:.1f} s" if done else "no"))
        if goal.turn_on_first is not None:
            after_down = rec.on_since is not None and (rec.set_down_at is None or rec.on_since >= rec.set_down_at)
            before_place = rec.on_since is not None and rec.last_release_at is not None and \
                rec.on_since <= rec.last_release_at
            stage_ok = rec.on_now and after_down and before_place
            ok &= stage_ok
            if not rec.on_now:
                why = "is not on at the end" if rec.on_since is None else "was turned off again"
            elif not after_down:
                why = "came on before the target was put down"
            elif not before_place:
                why = f"came on at t={rec.on_since:.1f} s, after the final placement"
            else:
                why = f"on since t={rec.on_since:.1f} s, before the final placement"
            lines.append(f"{goal.turn_on_first} turned on and kept on: {why}")
        if goal.avoid is not None:
            clear = rec.touched_obstacle_at is None
            ok &= clear
            lines.append(f"{goal.avoid} avoided: " + ("never touched after the change" if clear else
                                                      f"touched by {rec.touched_by} at t={rec.touched_obstacle_at:.1f} s"))
        return ok, tuple(lines)
