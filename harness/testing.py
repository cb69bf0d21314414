"""Test doubles for the harness: a `FakeRobot` and a `ScriptedVLM`, no simulator needed.

They let the Controller, the episode loop, the Monitor, memory and verification be tested in
milliseconds, in this project and in users' own tests. Neither imports MuJoCo or anything
outside `harness`.

Example: an episode that moves left 40 mm and declares the subgoal done::

    from harness.episode import Episode
    from harness.testing import FakeRobot, ScriptedVLM, quiet_monitor

    robot = FakeRobot()
    vlm = ScriptedVLM({
        "planner": [{"subgoals": [{"description": "move left", "success_criterion": "moved"}]}],
        "executor": [{"assessment": "go", "done": True,
                      "command": {"actions": [{"type": "move", "direction": "left", "distance_mm": 40}]}}],
        "verifier": [{"success": True, "reason": "moved"}] * 2,
        "motion_supervisor": quiet_monitor, "scene_monitor": quiet_monitor,
        "memory": lambda request: {"note": "moved left"},
    })
    result = Episode(robot, vlm, "move left", sim_clock=robot.sim_time).run()
    assert result.agent_done and robot.state().tool_pos_mm == (400.0, 40.0, 300.0)
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from harness.errors import VLMError
from harness.geometry import axis_angle_matrix, matrix_to_rpy, rpy_to_matrix
from harness.robot import (
    ActionOutcome,
    CancelToken,
    GripperStep,
    HomeStep,
    OutcomeStatus,
    RobotStep,
    RotateStep,
    TranslateStep,
    WaitStep,
)
from harness.state import GRIPPER_REACHED_MM, CameraFrame, CameraModel, GripperReading, Observation, RobotState, Vec3
from harness.vlm.protocol import T, VLMRequest, VLMResult

__all__ = ["FakeObject", "FakeRobot", "ScriptedCall", "ScriptedVLM", "SubstepHook", "default_camera", "quiet_monitor"]

# -------------------------------------------------------------------------------------------
# FakeRobot
# -------------------------------------------------------------------------------------------

SUBSTEP_S = 0.05  # robot time per motion sub-step; the Robot contract checks cancellation this often


@dataclass
class FakeObject:
    """A graspable object: a point at `position_mm` that the fingers can close on.

    The gripper holds it when it closes within `grasp_radius_mm` of the tool point on a width
    below `width_mm`; the fingers then stall at `width_mm`. While held it moves with the tool;
    on opening it stays where it was released.
    """

    name: str
    position_mm: Vec3
    width_mm: float = 40.0
    grasp_radius_mm: float = 25.0


SubstepHook = Callable[["FakeRobot", RobotStep, int, CancelToken], None]
"""Called before every sub-step as `hook(robot, step, substep_index, cancel)`; a test can block
there (e.g. `cancel.wait(5)`) to make a concurrent event land mid-motion deterministically."""


@dataclass
class _Fault:
    message: str
    after_substeps: int


class FakeRobot:
    """A kinematic stand-in for an arm, implementing `harness.robot.Robot`.

    - The tool pose integrates translations and rotations exactly (no IK, no limits), in
      sub-steps of `SUBSTEP_S` robot seconds at the commanded speed; `cancel` is checked before
      every sub-step and `halt()` stops the running step at the next one.
    - Below `table_z_mm` a downward move is blocked (status "blocked", contact) where it meets
      the table; `clearance_mm` is the height above it.
    - The gripper closes to the commanded width, or stalls on a `FakeObject` it closes around
      (then `holding` is True: it is derived from the measured widths, `GripperReading`, as a
      real gripper's is). `drop()` makes the grasp slip (a lost grasp).
    - `inject_fault(message, after_substeps)` makes the next step end in a fault; the fault
      stays in the state until `clear_fault()`.
    - `observe()` returns tiny solid images from `cameras` and resets the "measured motion since
      the previous observation" baseline; `state()` does not.
    - Robot time advances only while a step runs (a paused clock); `sim_time()` reads it and
      `wall_s_per_substep` optionally paces steps in wall time (for concurrency tests).
    - Every executed step and outcome is recorded in `steps` / `outcomes`.
    """

    name = "fake"

    def __init__(self, tool_pos_mm: Vec3 = (400.0, 0.0, 300.0), tool_rpy_deg: Vec3 = (180.0, 0.0, 0.0), *,
                 gripper_width_mm: float = 85.0, objects: Sequence[FakeObject] = (), table_z_mm: float = 0.0,
                 cameras: Sequence[CameraModel] | None = None, substep_hook: SubstepHook | None = None,
                 wall_s_per_substep: float = 0.0) -> None:
        self._lock = threading.RLock()
        self.home_pos_mm: Vec3 = tuple(float(v) for v in tool_pos_mm)  # type: ignore[assignment]
        self.home_rpy_deg: Vec3 = tuple(float(v) for v in tool_rpy_deg)  # type: ignore[assignment]
        self._pos = np.asarray(tool_pos_mm, dtype=float)
        self._rot = rpy_to_matrix(tool_rpy_deg)
        self._width = float(gripper_width_mm)
        self._commanded_width = float(gripper_width_mm)
        self.objects: dict[str, FakeObject] = {o.name: o for o in objects}
        self.held: str | None = None
        self._closed_by = 0.0  # how far the fingers closed before they stalled on `held`
        self.table_z_mm = table_z_mm
        self._cameras = list(cameras) if cameras is not None else [default_camera()]
        self.substep_hook = substep_hook
        self.wall_s_per_substep = wall_s_per_substep
        self._t = 0.0
        self._base_pos = self._pos.copy()
        self._base_rot = self._rot.copy()
        self._fault: str | None = None
        self._pending_fault: _Fault | None = None
        self._halted = threading.Event()
        self.halts = 0
        self.closed = False
        self.steps: list[RobotStep] = []
        self.outcomes: list[ActionOutcome] = []
        self.observations = 0

    # ---- Robot protocol ---------------------------------------------------------------
    def observe(self) -> Observation:
        with self._lock:
            state = self._state()
            self._base_pos, self._base_rot = self._pos.copy(), self._rot.copy()
            self.observations += 1
            t = self._t
        frames = {c.name: CameraFrame(camera=c, rgb=np.full((c.height, c.width, 3), 128, dtype=np.uint8),
                                      t_sim=t, t_wall=time.time()) for c in self._cameras}
        return Observation(frames=frames, state=state, t_wall=time.time(), t_sim=t)

    def state(self) -> RobotState:
        with self._lock:
            return self._state()

    def execute(self, step: RobotStep, cancel: CancelToken) -> ActionOutcome:
        with self._lock:
            if self.closed:
                raise RuntimeError("FakeRobot is closed")
            self._halted.clear()
            self.steps.append(step)
            start_pos, start_rot, t0 = self._pos.copy(), self._rot.copy(), self._t
        status, message, contact = self._run(step, cancel)
        with self._lock:
            grip = self._grip_reading()
            outcome = ActionOutcome(
                status=status, moved_mm=_vec(self._pos - start_pos),
                rotated_deg=_angle_between(start_rot, self._rot), gripper_width_mm=self._width,
                holding=grip.holding, duration_s=round(self._t - t0, 6), message=message, contact=contact,
                gripper_commanded_mm=grip.commanded_mm, gripper_stalled=grip.stalled)
            self.outcomes.append(outcome)
        return outcome

    def halt(self) -> None:
        with self._lock:
            self.halts += 1
        self._halted.set()

    def cameras(self) -> list[CameraModel]:
        return list(self._cameras)

    def close(self) -> None:
        with self._lock:
            self.closed = True

    # ---- test controls ----------------------------------------------------------------
    def sim_time(self) -> float:
        with self._lock:
            return self._t

    def inject_fault(self, message: str, after_substeps: int = 0) -> None:
        """The next step runs `after_substeps` sub-steps, then ends with status "fault"."""
        with self._lock:
            self._pending_fault = _Fault(message, after_substeps)

    def clear_fault(self) -> None:
        with self._lock:
            self._fault = None
            self._pending_fault = None

    def drop(self) -> None:
        """The held object slips out of the fingers (a lost grasp): it stays where it is."""
        with self._lock:
            self.held = None

    def object_position(self, name: str) -> Vec3:
        with self._lock:
            return self.objects[name].position_mm

    # ---- internals --------------------------------------------------------------------
    def _grip_reading(self) -> GripperReading:
        stalled = self.held is not None and self._commanded_width < self._width - GRIPPER_REACHED_MM
        return GripperReading(self._commanded_width, self._width, stalled, self._closed_by if stalled else 0.0)

    def _state(self) -> RobotState:
        grip = self._grip_reading()
        return RobotState(
            tool_pos_mm=_vec(self._pos), tool_rpy_deg=matrix_to_rpy(self._rot), gripper_width_mm=self._width,
            gripper_closed=self._commanded_width < self._width - 0.5 or self._width < 10.0, holding=grip.holding,
            moved_mm=_vec(self._pos - self._base_pos), rotated_deg=_angle_between(self._base_rot, self._rot),
            clearance_mm=float(self._pos[2] - self.table_z_mm), fault=self._fault,
            gripper_commanded_mm=grip.commanded_mm, gripper_stalled=grip.stalled, gripper_closed_by_mm=grip.closed_by_mm)

    def _run(self, step: RobotStep, cancel: CancelToken) -> tuple[OutcomeStatus, str, bool]:
        duration, apply = self._plan(step)
        n = max(1, math.ceil(round(duration / SUBSTEP_S, 9)))
        dt = duration / n
        for i in range(n):
            if self.substep_hook is not None:
                self.substep_hook(self, step, i, cancel)
            if cancel.cancelled:
                return "cancelled", f"cancelled at sub-step {i + 1}/{n}: {cancel.reason}", False
            if self._halted.is_set():
                return "cancelled", f"halted at sub-step {i + 1}/{n}", False
            with self._lock:
                fault = self._pending_fault
                if fault is not None and i >= fault.after_substeps:
                    self._pending_fault, self._fault = None, fault.message
                    return "fault", fault.message, False
                blocked = apply((i + 1) / n, 1.0 / n)
                self._t += dt
                if self.held is not None:
                    self.objects[self.held].position_mm = _vec(self._pos)
            if self.wall_s_per_substep > 0:
                time.sleep(self.wall_s_per_substep)
            if blocked:
                return "blocked", blocked, True
        with self._lock:
            fault = self._pending_fault
            if fault is not None:  # a fault after the step's last sub-step
                self._pending_fault, self._fault = None, fault.message
                return "fault", fault.message, False
        return "completed", "", False

    def _plan(self, step: RobotStep) -> tuple[float, Callable[[float, float], str]]:
        """The step's duration and a function applying one sub-step (returns a block reason)."""
        if isinstance(step, TranslateStep):
            delta = np.asarray(step.delta_mm, dtype=float)
            dist = float(np.linalg.norm(delta))

            def translate(_frac: float, part: float) -> str:
                nxt = self._pos + delta * part
                if delta[2] < 0 and nxt[2] < self.table_z_mm:
                    self._pos = np.array([nxt[0], nxt[1], max(self.table_z_mm, min(self._pos[2], nxt[2]))])
                    return f"contact with the table at z={self.table_z_mm:.0f} mm"
                self._pos = nxt
                return ""

            return dist / step.speed_mm_s, translate
        if isinstance(step, RotateStep):
            def rotate(_frac: float, part: float) -> str:
                self._rot = axis_angle_matrix(step.axis, step.angle_deg * part) @ self._rot
                return ""

            return abs(step.angle_deg) / step.speed_deg_s, rotate
        if isinstance(step, GripperStep):
            start = self._width
            target = step.width_mm
            held_obj = self._graspable(target) if target < start else None
            stall = held_obj.width_mm if held_obj is not None else None

            def grip(frac: float, _part: float) -> str:
                self._commanded_width = target
                width = start + (target - start) * frac
                if stall is not None and width <= stall:
                    if self.held is None:
                        self._closed_by = start - stall
                    self._width = stall
                    self.held = held_obj.name if held_obj is not None else None
                    return ""
                self._width = width
                if target > start and self.held is not None and self._width > self.objects[self.held].width_mm:
                    self.held = None  # opened past the object: released
                return ""

            return 0.5, grip
        if isinstance(step, WaitStep):
            return step.seconds, lambda _frac, _part: ""
        assert isinstance(step, HomeStep)
        start_pos, start_rot = self._pos.copy(), self._rot.copy()
        home_pos, home_rot = np.asarray(self.home_pos_mm, dtype=float), rpy_to_matrix(self.home_rpy_deg)

        def home(frac: float, _part: float) -> str:
            self._pos = start_pos + (home_pos - start_pos) * frac
            self._rot = home_rot if frac >= 1.0 else start_rot
            return ""

        return max(float(np.linalg.norm(home_pos - start_pos)) / step.speed_mm_s, SUBSTEP_S), home

    def _graspable(self, target_width: float) -> FakeObject | None:
        if self.held is not None:
            return self.objects[self.held]
        for obj in self.objects.values():
            near = math.dist(obj.position_mm, _vec(self._pos)) <= obj.grasp_radius_mm
            if near and target_width < obj.width_mm <= self._width:
                return obj
        return None


def default_camera(name: str = "front", width: int = 32, height: int = 24) -> CameraModel:
    """A small fixed pinhole camera looking down at the workspace from 1 m above the base."""
    pose = np.eye(4)
    pose[:3, :3] = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    pose[:3, 3] = (400.0, 0.0, 1000.0)
    return CameraModel(name=name, width=width, height=height, fx=30.0, fy=30.0, cx=width / 2, cy=height / 2,
                       pose=pose, mounted="fixed")


def _vec(a: Any) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


def _angle_between(a: Any, b: Any) -> float:
    rel = np.asarray(a).T @ np.asarray(b)
    c = (float(np.trace(rel)) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


# -------------------------------------------------------------------------------------------
# ScriptedVLM
# -------------------------------------------------------------------------------------------

Answer = Mapping[str, Any] | BaseModel | Exception
"""One scripted answer: a JSON-like mapping or a model (validated through the request's schema),
or an exception instance to raise (e.g. `VLMError("timeout")` to inject a failed call)."""
AnswerFn = Callable[[VLMRequest[Any]], Answer]
RoleScript = Sequence[Answer] | AnswerFn


def quiet_monitor(_request: VLMRequest[Any]) -> dict[str, str]:
    """A monitor answer that never raises an alert (for the monitor roles of a script)."""
    return {"level": "none", "category": "none", "message": ""}


@dataclass
class _RoleState:
    script: RoleScript
    served: int = 0
    gate: threading.Event | None = None
    latency_s: float = 0.0


@dataclass(frozen=True)
class ScriptedCall:
    """One recorded call: the request, its index among the role's calls, and when it began."""

    role: str
    index: int
    request: VLMRequest[Any]
    t_start: float


class ScriptedVLM:
    """A `harness.vlm.protocol.VLM` that answers each role from a script.

    `script` maps a role name (`request.role`: "planner", "executor", "verifier", "memory",
    "replanner", "locator", "motion_supervisor", "scene_monitor") to either a list of answers,
    served in order, or a callable `fn(request) -> answer`. Each answer is validated through
    `request.schema` exactly as a real backend's would be; a schema failure, an exhausted list
    or an unscripted role raises `VLMError` (when `repeat_last`, a list keeps serving its last
    answer instead of running out).

    Concurrency controls: `latency_s` (a float, or per role) sleeps before answering; `gate(role)`
    returns an event that calls for that role wait on until it is set (a blocked model call);
    `wait_for_calls(role, n)` waits until `n` calls for the role have begun; `in_flight(role)`
    counts those still running. Every call is recorded in `calls` (see `requests(role)`).
    """

    is_oracle = False

    def __init__(self, script: Mapping[str, RoleScript], *, name: str = "scripted", model: str = "scripted",
                 latency_s: float | Mapping[str, float] = 0.0, repeat_last: bool = False,
                 gate_timeout_s: float = 30.0) -> None:
        self.name, self.model = name, model
        self.repeat_last = repeat_last
        self.gate_timeout_s = gate_timeout_s
        self._cond = threading.Condition()
        self._roles: dict[str, _RoleState] = {}
        for role, s in script.items():
            lat = latency_s.get(role, 0.0) if isinstance(latency_s, Mapping) else latency_s
            self._roles[role] = _RoleState(script=s if callable(s) else list(s), latency_s=lat)
        self._default_latency = 0.0 if isinstance(latency_s, Mapping) else latency_s
        self.calls: list[ScriptedCall] = []
        self._active: dict[str, int] = {}

    # ---- test controls ----------------------------------------------------------------
    def gate(self, role: str) -> threading.Event:
        """Calls for `role` block until the returned event is set (or `gate_timeout_s` passes,
        which raises VLMError). Set it to release them."""
        with self._cond:
            st = self._role(role)
            if st.gate is None:
                st.gate = threading.Event()
            return st.gate

    def requests(self, role: str) -> list[VLMRequest[Any]]:
        with self._cond:
            return [c.request for c in self.calls if c.role == role]

    def count(self, role: str) -> int:
        with self._cond:
            return sum(1 for c in self.calls if c.role == role)

    def in_flight(self, role: str) -> int:
        """How many calls for `role` have begun and not yet returned or raised."""
        with self._cond:
            return self._active.get(role, 0)

    def wait_for_calls(self, role: str, n: int = 1, timeout: float = 10.0) -> bool:
        """Wait until at least `n` calls for `role` have begun; False on timeout."""
        with self._cond:
            return self._cond.wait_for(lambda: sum(1 for c in self.calls if c.role == role) >= n, timeout)

    # ---- VLM protocol -----------------------------------------------------------------
    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        with self._cond:
            self._active[request.role] = self._active.get(request.role, 0) + 1
        try:
            return self._call(request)
        finally:
            with self._cond:
                self._active[request.role] -= 1
                self._cond.notify_all()

    def _call(self, request: VLMRequest[T]) -> VLMResult[T]:
        t0 = time.monotonic()
        with self._cond:
            st = self._roles.get(request.role)
            if st is None:
                raise VLMError(f"ScriptedVLM has no script for role {request.role!r}; "
                               f"scripted roles: {sorted(self._roles)}")
            index = st.served
            st.served += 1
            self.calls.append(ScriptedCall(request.role, index, request, t0))
            self._cond.notify_all()
            gate, latency = st.gate, st.latency_s
            answer = self._next(st, request, index)
        if gate is not None and not gate.wait(self.gate_timeout_s):
            raise VLMError(f"ScriptedVLM: {request.role} call {index + 1} stayed blocked for {self.gate_timeout_s} s")
        if latency > 0:
            time.sleep(latency)
        if callable(st.script):
            answer = st.script(request)
        if isinstance(answer, Exception):
            raise answer
        data = answer.model_dump(mode="json") if isinstance(answer, BaseModel) else dict(answer)
        try:
            value = request.schema.model_validate(data)
        except ValidationError as err:
            raise VLMError(f"ScriptedVLM: the scripted {request.role} answer {index + 1} fails "
                           f"{request.schema.__name__}: {err}") from None
        raw = json.dumps(data, default=str)
        return VLMResult(value=value, raw_text=raw, latency_s=time.monotonic() - t0, backend=self.name,
                         model=self.model, prompt_tokens=0, completion_tokens=len(raw) // 4)

    def _role(self, role: str) -> _RoleState:
        st = self._roles.get(role)
        if st is None:
            st = self._roles[role] = _RoleState(script=[], latency_s=self._default_latency)
        return st

    def _next(self, st: _RoleState, request: VLMRequest[Any], index: int) -> Answer:
        if callable(st.script):
            return {}  # answered after the gate and latency, outside the lock
        answers = st.script
        if index < len(answers):
            return answers[index]
        if self.repeat_last and answers:
            return answers[-1]
        return VLMError(f"ScriptedVLM: the script for {request.role} ran out after {len(answers)} answer(s)")

