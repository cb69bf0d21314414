"""TaskEnv: one task, one seeded scene, one SimRobot, and the judge of the task's predicate.

`robot_factory` puts another `Robot` over the SimRobot for the harness to drive (`--robot
xarm-sim`: the xArm adapter on a fake controller that this simulation moves); the predicate,
interventions and the oracle keep reading the simulation.

This is what `motormind run` and the service's worker processes use to run an episode.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import asdict
from types import TracebackType
from typing import Any

from harness.config import EpisodeConfig
from harness.controller import Controller
from harness.episode import Episode, FrameSink
from harness.events import BodyPose, EventSink, InterventionPayload, ScenePosesPayload
from harness.geometry import rpy_to_matrix
from harness.operator import OperatorChannel
from harness.robot import CancelToken, Robot, WaitStep
from harness.snapshot import HarnessSnapshot
from harness.vlm.protocol import VLM
from sim.armsim import CONTROL_DT
from sim.cameras import CAMERAS_ENV
from sim.catalog import get_entry
from sim.conveyor import Conveyor
from sim.errors import SimError
from sim.fork import ForkStart, SnapshotSink, cycle_top
from sim.oracle import Goal, ObjectView, OracleMode, OracleScene, OracleVLM
from sim.oracle.goal_parse import parse_goal
from sim.oracle.noise import OracleNoise
from sim.robot import Clock, SimRobot
from sim.scene import build_scene
from sim.tasks.grasp_line import with_grasp_line
from sim.tasks.interventions import Fired, InterventionTracker, ReplaceInstruction, make_tracker
from sim.tasks.judge import GoalCheck, judge_tree, simple_goal
from sim.tasks.predicates import on_table
from sim.tasks.spec import TaskSpec
from sim.tasks.stages import StageWatch
from sim.world import WorldSnapshot


def oracle_scene(snap: WorldSnapshot, judged: GoalCheck | None = None) -> OracleScene:
    """Privileged snapshot -> the oracle's view of it (`judged`: the task's predicate on it)."""
    objects = {
        name: ObjectView(name, get_entry(o.catalog), o.position_mm, o.yaw_deg, o.speed_mm_s,
                         o.touches_left_pad or o.touches_right_pad)
        for name, o in snap.objects.items()
    }
    axis = rpy_to_matrix(snap.tcp_rpy_deg)[:, 1]
    return OracleScene(objects, snap.tcp_pos_mm, (float(axis[0]), float(axis[1]), float(axis[2])),
                       snap.gripper_gap_mm, snap.holding, snap.t_sim, world=snap, judged=judged)


LIBERO_CAMERAS = ("front", "side", "wrist", "agentview")


def task_cameras(task: TaskSpec) -> tuple[str, ...] | None:
    """The cameras an episode of `task` observes: a LIBERO task adds LIBERO's own agentview to the
    default views (its tall fixtures, the wine rack and the cabinet, hide parts of the table from
    the side view; the agentview sees them from above the table's far end), unless
    $MOTORMIND_SIM_CAMERAS says otherwise; None (the SimRobot default) for the other tasks."""
    if task.libero is None or os.environ.get(CAMERAS_ENV, "").strip():
        return None
    return LIBERO_CAMERAS


def episode_config(config: EpisodeConfig, task: TaskSpec) -> EpisodeConfig:
    """`config` with the task's wall-clock budget (`TaskSpec.wall_clock_s`: 600 s for the online
    suites) unless the config sets one itself."""
    if "wall_clock_s" in config.budgets.model_fields_set:
        return config
    budgets = config.budgets.model_copy(update={"wall_clock_s": task.wall_clock_s})
    return config.model_copy(update={"budgets": budgets})


def judge(snap: WorldSnapshot, goal: Goal) -> GoalCheck:
    """The task's success predicate over simulator state, for the goal in force: its placement,
    and every object it says to leave on the table still there."""
    check = judge_tree(snap, simple_goal(goal.target, goal.receiver, goal.relation, snap))
    kept = [on_table(snap.obj(name).body()) for name in goal.keep_on_table]
    lines = tuple(f"{name} left on the table: {k.explain()}" for name, k in zip(goal.keep_on_table, kept, strict=True))
    return GoalCheck(check.success and all(k.success for k in kept), check.lines + lines)


class TaskEnv:
    """Builds the task's scene for a seed; runs episodes; judges success by the predicate."""

    def __init__(self, task: TaskSpec, seed: int, clock: Clock = "paused", depth: bool = False,
                 robot_factory: Callable[[SimRobot], Robot] | None = None) -> None:
        if seed < 0:
            raise ValueError(f"seed must be non-negative, got {seed}")
        self.task = task
        self.seed = seed
        self.goal = Goal(task.instruction, task.target, task.receiver, task.relation)
        self._intervention_prompt = ""
        self._change: ReplaceInstruction | None = None  # the task's instruction change, once it fired
        self.stages = StageWatch()
        belt = task.belt(seed)
        scene = build_scene(task.layout(seed), arena=task.arena, initial_joints=task.initial_joints,
                            environment=task.environment, belt=belt)
        self.conveyor = Conveyor(belt) if belt is not None else None
        self.robot = SimRobot(scene, clock=clock, depth=depth, cameras=task_cameras(task))
        # The Robot the harness drives: the SimRobot itself, or what `robot_factory` builds over it
        # (e.g. the xArm adapter on a fake controller moved by this simulation). The predicate,
        # the interventions and the oracle read `self.robot`, the simulation, either way.
        try:
            self.actor: Robot = self.robot if robot_factory is None else robot_factory(self.robot)
        except BaseException:
            self.robot.close()
            raise
        home = self.actor.state()
        self.home_pos_mm, self.home_rpy_deg = home.tool_pos_mm, home.tool_rpy_deg

    def __enter__(self) -> TaskEnv:
        return self

    def __exit__(self, *exc: object | TracebackType) -> None:
        self.close()

    def close(self) -> None:
        if self.actor is not self.robot:
            self.actor.close()
        self.robot.close()

    def oracle(self, noise: OracleNoise | None = None, mode: OracleMode = "perception") -> OracleVLM:
        """The oracle backend for this scene (seeded by the episode seed). `mode` "perception":
        its Locator sees segmentation renders and its Executor only the request's inputs;
        "privileged": its Executor reads true poses (see `sim.oracle.backend`)."""
        def scene() -> OracleScene:
            snap = self.robot.snapshot()
            return oracle_scene(snap, self._judge(snap))

        return OracleVLM(scene, lambda: self.goal, self.robot.segmentation, noise=noise, seed=self.seed, mode=mode,
                         catalog={n: item.entry for n, item in self.robot.scene.items.items()})

    def success(self) -> GoalCheck:
        """The task's predicate: a LIBERO task's BDDL goal, unless an instruction change set
        another goal; otherwise the goal in force as target/receiver/relation. On a belt with a
        yellow line, the target must also have been grasped downstream of it (`sim.tasks.grasp_line`)."""
        return with_grasp_line(self._judge(self.robot.snapshot()), self.conveyor, self.goal.target)

    def _judge(self, snap: WorldSnapshot) -> GoalCheck:
        tree = self.task.goal_tree
        if tree is not None and self.goal.instruction == self.task.instruction:
            return judge_tree(snap, tree, self.task.workspace_regions)
        check = judge(snap, self.goal)
        change = self._change
        if change is None or not change.staged or self.goal.instruction != change.instruction:
            return check
        staged, lines = self.stages.check(change)
        return GoalCheck(check.success and staged, check.lines + lines)

    def run_episode(self, config: EpisodeConfig | None = None, *, backend: VLM | None = None,
                    progress: Callable[[str], None] | None = None, sinks: list[EventSink] | None = None,
                    operator: OperatorChannel | None = None, frame_sink: FrameSink | None = None,
                    episode_id: str | None = None, per_role: dict[str, VLM] | None = None,
                    monitor_period_s: float = 1.0, record_frames_hz: float | None = None,
                    snapshots: SnapshotSink | None = None, fork: ForkStart | None = None) -> dict[str, Any]:
        """`snapshots`: called with an `EpisodeSnapshot` at the top of every executor cycle (the
        SimRobot itself only, not an adapter over it); `fork`: start from another episode's
        snapshot instead of the beginning (`sim.fork`)."""
        config = episode_config(config or EpisodeConfig(), self.task)
        backend = backend or self.oracle()
        operator = operator or OperatorChannel()
        if (snapshots is not None or fork is not None) and self.actor is not self.robot:
            raise SimError("cycle snapshots and forks need the simulated robot itself (--robot sim)")
        resume = fork.resume_point(self) if fork is not None else None

        def checkpoint(harness: HarnessSnapshot) -> None:  # tracker: made below, before the loop runs
            cycle_top(self, tracker, backend, snapshots)(harness)

        self.robot.warm_up()  # the first render's GL set-up, before an operator can send a command
        controller = Controller(self.actor, config.envelope, self.home_pos_mm, self.home_rpy_deg)
        from sim.manifest import episode_manifest

        episode = Episode(self.actor, backend, self.goal.instruction, config, episode_id=episode_id, sinks=sinks,
                          operator=operator, controller=controller, frame_sink=frame_sink, progress=progress,
                          sim_clock=self.robot.sim_time, per_role=per_role, monitor_period_s=monitor_period_s,
                          manifest=episode_manifest(self), checkpoint=checkpoint if self.actor is self.robot else None,
                          resume=resume)
        tracker = make_tracker(self.task, self.seed, on_fire=lambda fired: self._on_fire(fired, episode, operator))
        if fork is not None:
            fork.restore_task(self, tracker, backend)
        operator.on_command(self._on_operator_command)
        def emit_poses(bodies: dict[str, BodyPose]) -> None:
            episode.log.emit(ScenePosesPayload(bodies=bodies))

        streamer = self.robot.pose_streamer(emit_poses)
        hooks = (tracker.control_hook, self.stages.control_hook, streamer) if self.conveyor is None else \
            (self.conveyor.control_hook, tracker.control_hook, streamer)
        for hook in hooks:
            self.robot.add_control_hook(hook)
        self.robot.reset_clock_stats()
        profile0 = self.robot.profile()
        if record_frames_hz and frame_sink is not None:  # dense keyframes for datasets (sim/recorder.py)
            self.robot.record_frames(record_frames_hz, episode.emit_frames)
        try:
            result = episode.run()
        finally:
            if record_frames_hz and frame_sink is not None:
                self.robot.record_frames(None)
            for hook in hooks:
                self.robot.remove_control_hook(hook)
        clock = self.robot.clock_stats()  # realtime: how far the simulation fell behind wall time
        profile = self.robot.profile().since(profile0)
        if result.failure != "emergency_stop":
            # let the scene come to rest before judging (the paper's settling steps)
            self.robot.execute(WaitStep(self.task.settle_steps * CONTROL_DT), CancelToken())
        check = self.success()
        failure = None if check.success else (result.failure or "predicate_failed")
        return {
            "task": self.task.id,
            "seed": self.seed,
            "instruction": self.task.instruction,
            "success": check.success,
            "predicate": check.explain(),
            "status": result.status,
            "failure": failure,
            "failure_detail": result.failure_detail,
            "wall_time_s": result.wall_time_s,
            "wall_clock_budget_s": config.budgets.wall_clock_s,
            "sim_time_s": round(self.robot.sim_time(), 3),
            "clock_lag_s": None if clock is None else round(clock.lag_s, 3),
            "max_backlog_s": None if clock is None else round(clock.max_backlog_s, 3),
            "sim_profile": profile,
            "cycles": result.cycles,
            "vlm_calls": result.vlm_calls,
            "replans": result.replans,
            "subgoals_done": result.subgoals_done,
            "subgoals_total": result.subgoals_total,
            "backend": result.backend,
            "oracle": result.oracle,
            "episode_id": result.episode_id,
            "final_instruction": self.goal.instruction,
            "interventions": tracker.summary(),
            "stages": None if self._change is None or not self._change.staged else vars(self.stages.record()),
            "conveyor": None if self.conveyor is None else self.conveyor.summary(),
            "perturbation": self.task.perturbation,
        }

    # ---- the task's side of a cycle snapshot (stepping thread) -----------------------------
    def task_state(self, tracker: InterventionTracker) -> dict[str, Any]:
        """The goal in force, the instruction change, the interventions, stages and belt."""
        return {"goal": asdict(self.goal), "change": None if self._change is None else asdict(self._change),
                "intervention_prompt": self._intervention_prompt, "interventions": tracker.state(),
                "stages": self.stages.state(),
                "conveyor": None if self.conveyor is None else self.conveyor.snapshot_state()}

    def restore_task_state(self, tracker: InterventionTracker, state: dict[str, Any]) -> None:
        g, change = state["goal"], state["change"]
        self.goal = Goal(**{**g, "keep_on_table": tuple(g["keep_on_table"])})
        self._change = None if change is None else \
            ReplaceInstruction(**{**change, "keep_on_table": tuple(change["keep_on_table"])})
        self._intervention_prompt = state["intervention_prompt"]
        tracker.restore(state["interventions"])
        self.stages.restore(state["stages"])
        if self.conveyor is not None and state["conveyor"] is not None:
            self.conveyor.restore(state["conveyor"])

    # ---- environment side of interventions and prompt changes --------------------------
    def _on_fire(self, fired: Fired, episode: Episode, operator: OperatorChannel) -> None:
        """Runs on the sim thread when a task intervention fires."""
        episode.log.emit(InterventionPayload(description=fired.describe(), trigger=fired.trigger, count=fired.count,
                                             effect=type(fired.effect).__name__))
        if isinstance(fired.effect, ReplaceInstruction):
            e = fired.effect
            self.goal = Goal(e.instruction, e.target, e.receiver, e.relation, e.keep_on_table, e.set_down_first,
                             e.turn_on_first, e.avoid)
            self._change = e
            self.stages.start(e, fired.t_sim)
            self._intervention_prompt = e.instruction
            operator.change_prompt(e.instruction)

    def _on_operator_command(self, kind: str, text: str) -> None:
        """An operator's new instruction: the oracle reads it against the scene's items."""
        if kind != "prompt" or text == self._intervention_prompt:
            return
        parsed = parse_goal(text, list(self.robot.scene.items))
        if parsed is not None:
            self.goal = Goal(text, *parsed)
