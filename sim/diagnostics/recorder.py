"""Recording one perception-oracle rollout for the diagnostic: the decision points (every
observation the Executor's loop takes, and a sample every `sample_s` of simulated time while
the arm moves, each with its scene and wrist frames and a privileged world snapshot taken at the
same simulated instant), the executed actions from the episode's events, and the tool's
trajectory at every control period (for the displacement that labels the next action)."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from harness.config import EpisodeConfig
from harness.event_payloads import ActionEndPayload, ActionStartPayload
from harness.events import Event
from harness.state import Observation
from sim.armsim import ArmSim
from sim.env import TaskEnv
from sim.world import WorldSnapshot, build_snapshot

SAMPLE_S = 0.6
SCENE_CAMERAS = ("agentview", "front")  # the fixed camera shown as "scene": LIBERO's agentview where there is one
WRIST_CAMERA = "wrist"


@dataclass(frozen=True)
class DecisionPoint:
    index: int
    t_sim: float
    scene: NDArray[np.uint8]
    wrist: NDArray[np.uint8]
    snap: WorldSnapshot
    scene_camera: str


@dataclass(frozen=True)
class ExecutedAction:
    cycle: int
    index: int
    action: str  # 'move left 42 mm', as the events describe it
    t_start: float
    t_end: float
    status: str
    moved_mm: tuple[float, float, float]

    @property
    def type(self) -> str:
        return self.action.split(" ", 1)[0]

    @property
    def word(self) -> str:
        parts = self.action.split()
        return parts[1] if len(parts) > 1 else ""


@dataclass
class Rollout:
    task: str
    seed: int
    instruction: str
    episode_id: str = ""
    success: bool = False
    points: list[DecisionPoint] = field(default_factory=list)
    actions: list[ExecutedAction] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    positions: list[NDArray[np.float64]] = field(default_factory=list)  # tool position, mm
    rotations: list[NDArray[np.float64]] = field(default_factory=list)  # tool rotation matrix (base from tool)
    gaps: list[float] = field(default_factory=list)  # finger gap, mm
    wall_s: float = 0.0

    def _k(self, t: float) -> int:
        return max(0, int(np.searchsorted(np.asarray(self.times), t + 1e-9, side="right")) - 1)

    def tool_at(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The tool's pose at the last control period at or before sim time `t`."""
        k = self._k(t)
        return self.positions[k], self.rotations[k]

    def gap_at(self, t: float) -> float:
        return self.gaps[self._k(t)]


def diagnostic_config() -> EpisodeConfig:
    """Episodes for the diagnostic: no Monitor (every observation is an Executor decision point)
    and the synchronous schedule (memory blocks the loop), so a seed replays the same rollout."""
    return EpisodeConfig(ablations=frozenset({"no-monitor"}), schedule="sync")


def record(env: TaskEnv, sample_s: float = SAMPLE_S) -> Rollout:
    """Run the perception oracle on `env` and record what the diagnostic needs."""
    import time

    out = Rollout(env.task.id, env.seed, env.task.instruction)
    events: list[Event] = []
    lock = threading.Lock()
    seen: set[int] = set()
    points: list[DecisionPoint] = []

    def on_frame(seq: int, camera: str, obs: Observation) -> None:
        del seq, camera
        with lock:
            if id(obs) in seen:
                return
            seen.add(id(obs))
        scene_cam = next((c for c in SCENE_CAMERAS if c in obs.frames), None)
        if scene_cam is None or WRIST_CAMERA not in obs.frames:
            return
        snap = env.robot.snapshot()  # paused clock: the same instant the frames show
        with lock:
            points.append(DecisionPoint(0, obs.t_sim, obs.frames[scene_cam].rgb.copy(),
                                        obs.frames[WRIST_CAMERA].rgb.copy(), snap, scene_cam))

    scene_cam = next(c for c in SCENE_CAMERAS if c in env.robot.camera_names)
    next_sample = [sample_s]

    def on_tick(sim: ArmSim) -> None:  # the stepping thread, after every control period
        pos, mat = sim.tcp()
        t = float(sim.data.time)
        out.times.append(t)
        out.positions.append(pos * 1000.0)
        out.rotations.append(mat)
        out.gaps.append(sim.gap_m() * 1000.0)
        if t + 1e-9 >= next_sample[0]:
            next_sample[0] = t + sample_s
            size = env.robot.image_size
            point = DecisionPoint(0, t, sim.rig.rgb(sim.data, scene_cam, size), sim.rig.rgb(sim.data, WRIST_CAMERA, size),
                                  build_snapshot(sim), scene_cam)
            with lock:
                points.append(point)

    env.robot.run_on_sim_thread(on_tick)  # the pose before anything moves
    env.robot.add_control_hook(on_tick)
    t0 = time.perf_counter()
    try:
        result = env.run_episode(diagnostic_config(), backend=env.oracle(), sinks=[events.append], frame_sink=on_frame,
                                 episode_id=f"diag-{env.task.id}-s{env.seed}")
    finally:
        env.robot.remove_control_hook(on_tick)
    out.wall_s = time.perf_counter() - t0
    out.episode_id, out.success = str(result["episode_id"]), bool(result["success"])
    for pt in sorted(points, key=lambda q: q.t_sim):  # one point per instant (several observations share one)
        if not out.points or pt.t_sim - out.points[-1].t_sim > 0.05:
            out.points.append(DecisionPoint(len(out.points), pt.t_sim, pt.scene, pt.wrist, pt.snap, pt.scene_camera))
    starts: dict[tuple[int, int], Event] = {}
    for e in events:
        p = e.payload
        if isinstance(p, ActionStartPayload):
            starts[(p.cycle, p.index)] = e
        elif isinstance(p, ActionEndPayload) and (p.cycle, p.index) in starts:
            s = starts.pop((p.cycle, p.index))
            out.actions.append(ExecutedAction(p.cycle, p.index, p.action, s.t_sim, e.t_sim, p.status,
                                              (float(p.moved_mm[0]), float(p.moved_mm[1]), float(p.moved_mm[2]))))
    return out
