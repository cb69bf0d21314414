"""SimRobot: the harness Robot protocol over a MuJoCo scene, run by one stepping thread.

The stepping thread owns MjModel/MjData and the renderers (GL contexts are thread-bound). Other
threads submit work through a queue and wait for its result; the thread publishes the latest
state and observation into lock-protected slots. Clocks: "paused" (physics advances only while
a step executes) and "realtime" (paper appendix F, `sim/clock.py`: one 50 ms control step is
owed per 0.05 s of wall time; while idle the thread runs the owed steps, after a hold-up in
bounded bursts so that calls are served between them, and a running step is paced to wall-clock
time; `clock_stats()` says how far the simulation is behind).

Control hooks (`add_control_hook`) run on the stepping thread after every control period that
advances physics: each 50 ms step of a running RobotStep, and each idle tick in realtime mode
(never while idle in paused mode, where the world is frozen). While a step runs, the thread also
re-renders the cameras into the `latest_observation()` slot when its `FramePublisher`
(`sim/publisher.py`: `publish_hz`, `publish_demand_s`) says a frame is due.

The dashboard's frames are not those: `live_stream(sink)` makes a `sim.live_stream.LiveStream`,
which renders small frames on a thread of its own, only while watched, from state the stepping
thread copies after each control period (the model's observations stay as they are).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import NDArray

from harness.events import BodyPose, SceneDescriptionPayload, ScenePosesPayload
from harness.robot import ActionOutcome, CancelToken, RobotStep
from harness.state import CameraFrame, CameraModel, Observation, RobotState
from sim import scene_stream
from sim.armsim import ArmSim, ControlHookError
from sim.cameras import DEPTH_CAMERAS, camera_model, observed_cameras
from sim.cameras import image_size as image_size_setting
from sim.clock import ClockStats, RealtimeClock
from sim.errors import SimClosed, SimError, UnknownObject
from sim.hooks import ControlHook, ControlHooks
from sim.live_stream import LiveStream, StreamSink
from sim.motion import MotionExecutor, SpeedLimits
from sim.profile import ProfileSnapshot
from sim.publisher import FramePublisher
from sim.recorder import FrameListener, FrameRecorder
from sim.scene import Placement, Scene, build_scene
from sim.world import WorldSnapshot, build_snapshot, set_object_pose

T = TypeVar("T")
Clock = Literal["paused", "realtime"]

__all__ = ["Clock", "ControlHook", "ControlHookError", "SimRobot"]


class SimRobot:
    """A simulated xArm6 with gripper and cameras that implements `harness.robot.Robot`."""

    def __init__(
        self,
        scene: Scene | Sequence[Placement | tuple[str, str, float, float, float]],
        *,
        name: str = "sim-xarm6",
        clock: Clock = "paused",
        speeds: SpeedLimits | None = None,
        image_size: tuple[int, int] | None = None,
        depth: bool = False,
        cameras: Sequence[str] | None = None,
        publish_hz: float = 5.0,
        publish_demand_s: float | None = 2.0,
    ) -> None:
        if clock not in ("paused", "realtime"):
            raise ValueError(f"clock must be 'paused' or 'realtime', not {clock!r}")
        self.publisher = FramePublisher(publish_hz, publish_demand_s)
        self.name = name
        self.clock: Clock = clock
        self.scene = scene if isinstance(scene, Scene) else build_scene(list(scene))
        self.speeds = speeds or SpeedLimits()
        # Unset: sim.cameras.image_size() (640x480, or $MOTORMIND_SIM_IMAGE_SIZE: the tests' 320x240)
        # and observed_cameras() (front, side, wrist, or $MOTORMIND_SIM_CAMERAS); see docs/cameras.md.
        self.image_size = image_size or image_size_setting()
        self.depth = depth  # depth frames for the cameras that have it (sim.cameras.DEPTH_CAMERAS)
        self.camera_names = tuple(observed_cameras() if cameras is None else cameras)
        self._halt = threading.Event()
        self._stop = threading.Event()
        self._jobs: queue.Queue[tuple[Callable[[ArmSim], object], Future[object]] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._state: RobotState | None = None
        self._obs: Observation | None = None
        self._cams: list[CameraModel] = []
        self._t_sim = 0.0
        self._error: BaseException | None = None
        self._hooks = ControlHooks(name)
        self._idle_fault: ControlHookError | None = None  # a hook failed while idle: the next step reports it
        self._executing = False  # stepping-thread only
        self._recorder: FrameRecorder | None = None  # set and read on the stepping thread only
        self._live: LiveStream | None = None  # the dashboard's stream (`live_stream`), set on the stepping thread
        self._clock: RealtimeClock | None = RealtimeClock() if clock == "realtime" else None
        ready: Future[None] = Future()
        self._thread = threading.Thread(target=self._main, args=(ready,), name=f"{name}-sim", daemon=True)
        self._thread.start()
        ready.result(timeout=60)

    # ---- the stepping thread -----------------------------------------------------------------
    def _main(self, ready: Future[None]) -> None:
        try:
            self._sim = ArmSim(self.scene)
            self._exec = MotionExecutor(self._sim, self.speeds, self._halt)
            if self._clock is not None:
                self._sim.pace = self._pace
            self._sim.after_tick = self._after_tick
            self._publish()
            if self._clock is not None:
                self._clock.start(float(self._sim.data.time))
        except BaseException as exc:  # noqa: BLE001 - handed to the constructor
            ready.set_exception(exc)
            return
        ready.set_result(None)
        try:
            while not self._stop.is_set():
                timeout = None
                if self._clock is not None:
                    self._catch_up(self._clock)
                    timeout = self._clock.until_due_s(float(self._sim.data.time))
                try:
                    job = self._jobs.get(timeout=timeout)
                except queue.Empty:
                    continue
                if job is None:
                    break
                fn, fut = job
                if not fut.set_running_or_notify_cancel():
                    continue
                try:
                    fut.set_result(fn(self._sim))
                except BaseException as exc:  # noqa: BLE001 - returned to the caller
                    fut.set_exception(exc)
                self._publish()
        except BaseException as exc:  # noqa: BLE001 - the thread died; callers get SimClosed
            self._error = exc
        finally:
            self._sim.rig.close()
            self._fail_pending()

    def _catch_up(self, clock: RealtimeClock) -> None:
        """Idle, realtime: run the control steps owed to wall time, at most one burst (the rest
        carries over: the loop serves waiting calls first, then comes back)."""
        for _ in range(clock.burst(float(self._sim.data.time))):
            self._sim.physics_step()
            try:
                self._after_tick()
            except ControlHookError as exc:
                self._idle_fault = exc

    def _pace(self) -> None:
        assert self._clock is not None
        self._clock.pace(float(self._sim.data.time))

    def _publish(self) -> None:
        state = self._sim.robot_state()
        with self._lock:
            self._state = state
            self._t_sim = float(self._sim.data.time)
        live = self._live
        if live is not None:
            live.on_tick(self._sim.data)  # a copy of the state while watched, nothing otherwise

    def _after_tick(self) -> None:
        """After each control period that advanced physics: hooks, then state (and, while a step
        runs, a camera render every 1/publish_hz s of sim time). Raises ControlHookError after
        publishing if a hook failed; the failed hook is removed so it cannot fail every tick."""
        sim = self._sim
        with self._lock:  # events the hooks emit (poses, interventions) carry this period's sim time
            self._t_sim = float(sim.data.time)
        failure = self._hooks.run(sim)
        self._publish()
        recorder = self._recorder
        if recorder is not None and recorder.due(float(sim.data.time)):
            recorder.listener(self._render(sim, mark=False, background=True))
        elif self._executing and self.publisher.due_during_step(float(sim.data.time)):
            self._publish_frame()
        if failure is not None:
            raise failure

    def _publish_frame(self) -> None:
        self._render(self._sim, mark=False, background=True)

    def _run_step(self, step: RobotStep, cancel: CancelToken) -> ActionOutcome:
        if self._idle_fault is not None:
            fault, self._idle_fault = self._idle_fault, None
            st = self._sim.robot_state()
            return ActionOutcome("fault", (0.0, 0.0, 0.0), 0.0, st.gripper_width_mm, st.holding, 0.0,
                                 f"{fault} (while idle, before this step)",
                                 gripper_commanded_mm=st.gripper_commanded_mm, gripper_stalled=st.gripper_stalled)
        self._executing = True
        try:
            return self._exec.execute(step, cancel)
        finally:
            self._executing = False
            self._publish_step_end()

    def _publish_step_end(self) -> None:
        """Publish the scene as the step left it, when the publisher says so (see `FramePublisher`)."""
        if self.publisher.due_at_step_end(float(self._sim.data.time)):
            self._publish_frame()

    def _fail_pending(self) -> None:
        while True:
            try:
                job = self._jobs.get_nowait()
            except queue.Empty:
                return
            if job is not None:
                job[1].set_exception(SimClosed(f"{self.name}: simulation thread stopped"))

    def _render(self, sim: ArmSim, mark: bool = True, background: bool = False) -> Observation:
        """Render every camera and publish the observation; `mark` resets the moved/rotated
        baseline of RobotState (observe() does; background publishing does not)."""
        t_sim, t_wall = float(sim.data.time), time.time()
        t0 = time.perf_counter()
        frames: dict[str, CameraFrame] = {}
        cams = []
        for cam in self.camera_names:
            model = camera_model(sim.model, sim.data, cam, self.image_size)
            cams.append(model)
            rgb = sim.rig.rgb(sim.data, cam, self.image_size)
            depth = sim.rig.depth(sim.data, cam, self.image_size) if self.depth and cam in DEPTH_CAMERAS else None
            frames[cam] = CameraFrame(camera=model, rgb=rgb, t_sim=t_sim, t_wall=t_wall, depth=depth)
        state = sim.robot_state()
        if mark:
            sim.mark_observed()
        obs = Observation(frames=frames, state=state, t_wall=t_wall, t_sim=t_sim)
        with self._lock:
            self._obs, self._cams = obs, cams
            self.publisher.rendered(t_sim, background)
        sim.profile.add("render", time.perf_counter() - t0)
        return obs

    # ---- public API --------------------------------------------------------------------------
    def run_on_sim_thread(self, fn: Callable[[ArmSim], T], timeout: float | None = 120.0) -> T:
        """Run `fn(sim)` on the stepping thread and return its result (its exception re-raised)."""
        if threading.current_thread() is self._thread:
            return fn(self._sim)
        if self._stop.is_set() or not self._thread.is_alive():
            raise SimClosed(f"{self.name}: simulation is closed" + (f" ({self._error!r})" if self._error else ""))
        fut: Future[object] = Future()
        self._jobs.put((fn, fut))  # type: ignore[arg-type]
        return fut.result(timeout=timeout)  # type: ignore[return-value]

    def observe(self) -> Observation:
        return self.run_on_sim_thread(self._render)

    def warm_up(self) -> None:
        """Render every camera once without publishing, before an episode starts. The first render
        builds the GL context and uploads the textures, holding the GIL for ~150 ms here: inside
        the episode it delayed an operator command arriving in its first moments past 100 ms."""
        def render_all(sim: ArmSim) -> None:
            for cam in self.camera_names:
                sim.rig.rgb(sim.data, cam, self.image_size)

        self.run_on_sim_thread(render_all)

    def latest_observation(self) -> Observation | None:
        """The last published observation, without rendering (for monitors and dashboards).
        While a step runs it is at most 1/publish_hz s (sim time) old once readers keep asking
        (see `publish_demand_s`; the first read after a quiet spell may be older)."""
        with self._lock:
            self.publisher.read()
            return self._obs

    def observe_latest(self, max_age_s: float) -> Observation:
        """The latest published observation if it is at most `max_age_s` of sim time old, else a
        fresh render (which waits for a running step to finish). Unlike observe(), it never
        resets the moved/rotated baseline of RobotState: watching does not change what the
        Executor's next observe() reports as its motion."""
        with self._lock:
            obs, now = self._obs, self._t_sim
            self.publisher.read()
        if obs is not None and now - obs.t_sim <= max_age_s:
            return obs
        return self.run_on_sim_thread(lambda sim: self._render(sim, mark=False))

    @property
    def published_frames(self) -> int:
        """How many observations the stepping thread rendered in the background so far."""
        return self.publisher.background_frames

    def record_frames(self, hz: float | None, listener: FrameListener | None = None) -> None:
        """Record camera frames at `hz` of sim time from now on (`sim.recorder`): the stepping thread
        renders them after control periods and calls `listener(obs)` on its own thread, so the
        listener must be quick and must not call this SimRobot's blocking methods. `hz` None stops."""
        if hz is not None and listener is None:
            raise ValueError("record_frames needs a listener")

        def arm(sim: ArmSim) -> None:
            self._recorder = None if hz is None or listener is None else \
                FrameRecorder(hz, listener, float(sim.data.time))

        self.run_on_sim_thread(arm)

    def live_stream(self, sink: StreamSink) -> LiveStream:
        """The dashboard's stream of this robot (`sim.live_stream`): frames at the stream's own size
        and rate, rendered on the stream's own thread, and poses, handed to `sink` while someone
        `watch()`es it. One per robot; closed with it. Nothing is rendered until the first watch."""
        def make(sim: ArmSim) -> LiveStream:
            if self._live is not None:
                raise SimError(f"{self.name} already has a live stream")
            bodies = scene_stream.moving_bodies(sim)
            self._live = LiveStream(sim.model, self.camera_names, bodies, scene_stream.body_names(sim, bodies),
                                    sim.tcp_site, sink, paused=self.clock == "paused", lag_s=self._lag_s,
                                    name=f"{self.name}-stream")
            return self._live

        return self.run_on_sim_thread(make)

    def _lag_s(self) -> float:
        stats = self.clock_stats()
        return 0.0 if stats is None else stats.lag_s

    def add_control_hook(self, fn: ControlHook) -> None:
        """Run `fn(sim)` on the stepping thread after every control period (50 ms) that advances
        physics: during a running step, and on idle ticks in realtime mode; never while idle in
        paused mode. Hooks run in registration order before the state is published and may mutate
        the world directly (e.g. `sim.world.set_object_pose(sim_arg, ...)`). They must be quick and
        must not call this SimRobot's blocking methods. If a hook raises, it is removed, the error
        is recorded (`hook_errors()`), and the running step ends as a "fault" outcome whose message
        names the hook (an idle failure is reported by the next step)."""
        self._hooks.add(fn)

    def remove_control_hook(self, fn: ControlHook) -> None:
        self._hooks.remove(fn)

    def hook_errors(self) -> list[ControlHookError]:
        """Every control hook failure so far (each also ended a step as a "fault")."""
        return self._hooks.errors()

    def state(self) -> RobotState:
        with self._lock:
            assert self._state is not None
            return self._state

    def sim_time(self) -> float:
        with self._lock:
            return self._t_sim

    def profile(self) -> ProfileSnapshot:
        """The stepping thread's wall seconds so far in physics, control hooks and renders
        (`sim.profile`); any thread."""
        return self._sim.profile.snapshot()

    def clock_stats(self) -> ClockStats | None:
        """Realtime clock: how far sim time is behind wall time now, and the largest backlog since
        the clock started or `reset_clock_stats()`; None with the paused clock."""
        if self._clock is None:
            return None
        return self._clock.stats(self.sim_time())

    def reset_clock_stats(self) -> None:
        """Start a new record of the largest backlog (an episode's start)."""
        if self._clock is not None:
            clock = self._clock
            self.run_on_sim_thread(lambda sim: clock.reset_stats(float(sim.data.time)))

    def execute(self, step: RobotStep, cancel: CancelToken) -> ActionOutcome:
        self._halt.clear()
        return self.run_on_sim_thread(lambda sim: self._run_step(step, cancel), timeout=None)

    def halt(self) -> None:
        """Freeze the arm at once: the running step stops at its next control period."""
        self._halt.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._jobs.put((lambda sim: sim.freeze(), Future()))

    def cameras(self) -> list[CameraModel]:
        with self._lock:
            if self._cams:
                return list(self._cams)
        return self.run_on_sim_thread(
            lambda sim: [camera_model(sim.model, sim.data, c, self.image_size) for c in self.camera_names])

    def segmentation(self, camera: str) -> tuple[NDArray[np.int32], tuple[str, ...]]:
        """A segmentation render of `camera`: per-pixel index into the returned names (-1: none,
        -2: robot, -3: table), at the observation image size. Privileged (oracle/tasks)."""
        return self.run_on_sim_thread(lambda sim: (sim.segmentation(camera, self.image_size), sim.seg_names))

    def describe_scene(self) -> SceneDescriptionPayload:
        """Geometry and cameras for viewers (the `scene_description` event)."""
        return self.run_on_sim_thread(lambda sim: scene_stream.describe(sim, self.image_size, self.camera_names))

    def scene_poses(self) -> ScenePosesPayload:
        """World poses of every movable body and the tool (the `scene_poses` event)."""
        return self.run_on_sim_thread(
            lambda sim: ScenePosesPayload(bodies=scene_stream.poses(sim, scene_stream.moving_bodies(sim))))

    def pose_streamer(self, emit: Callable[[dict[str, BodyPose]], None],
                      period_s: float = 0.1) -> Callable[[ArmSim], None]:
        """A control hook that calls `emit(bodies)` every `period_s` of sim time while anything moves."""
        bodies = self.run_on_sim_thread(scene_stream.moving_bodies)
        return scene_stream.PoseStreamer(bodies, emit, period_s)

    def snapshot(self) -> WorldSnapshot:
        """Privileged world state for tasks and the oracle (read-only)."""
        return self.run_on_sim_thread(build_snapshot)

    def set_object_pose(self, name: str, x_mm: float, y_mm: float, z_mm: float | None = None,
                        yaw_deg: float | None = None) -> None:
        """Environment intervention (tasks only): teleport a scene item; the oracle never calls it."""
        if name not in self.scene.items:
            raise UnknownObject(f"unknown scene object {name!r}; valid: {', '.join(sorted(self.scene.items))}")
        self.run_on_sim_thread(lambda sim: set_object_pose(sim, name, x_mm, y_mm, z_mm, yaw_deg))

    def close(self) -> None:
        if self._stop.is_set():
            return
        self._halt.set()
        self._stop.set()
        self._jobs.put(None)
        self._thread.join(timeout=10)
        if self._live is not None:
            self._live.close()

    def __enter__(self) -> SimRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
