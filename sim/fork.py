"""Cycle snapshots of a simulated episode, and a fork that starts from one (`TaskEnv.run_episode`).

Taking: at the top of every executor cycle the harness hands its state to the checkpoint sink
(`cycle_top`); `capture` adds, in one job on the stepping thread, the physics and the task's
state, and the oracle's memory when the backend is the oracle.

Forking (`ForkStart`): three snapshots of the origin, decoded: the cycle to start at, the first
cycle of the attempt in progress (whose state is that attempt's `before` observation) and cycle 1
(the episode's first observation, which the task-level check compares against). The fork renders
those two observations from their physics (their measured states replaced by the harness's
record of them), then puts the scene, the task and the oracle where the origin was at the cycle.

The snapshot's `before` and first observations are re-rendered from the state at the top of
their cycle; with the paused clock nothing moves between those observations and that point, so
they show the same scene (with the realtime clock, physics ran on while models thought: a fork is
then a fork of the state, not a replay of the timing).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from harness.snapshot import CheckpointSink, ForkOrigin, HarnessSnapshot, ResumePoint
from harness.state import Observation, RobotState
from harness.vlm.protocol import VLM
from sim import snapshot as physics
from sim.episode_snapshot import EpisodeSnapshot, decode
from sim.snapshot import SnapshotError

if TYPE_CHECKING:
    from sim.env import TaskEnv
    from sim.tasks.interventions import InterventionTracker

SnapshotSink = Callable[[EpisodeSnapshot], None]


@runtime_checkable
class StatefulBackend(Protocol):
    """A backend whose memory between calls a snapshot keeps (the oracle)."""

    def state(self) -> dict[str, Any]: ...
    def restore(self, state: dict[str, Any]) -> None: ...


def _stateful(backend: VLM) -> StatefulBackend | None:
    inner = getattr(backend, "inner", backend)  # a RecordingVLM records the backend it wraps
    return inner if isinstance(inner, StatefulBackend) else None


def cycle_top(env: TaskEnv, tracker: InterventionTracker, backend: VLM, sink: SnapshotSink | None) -> CheckpointSink:
    """The harness's checkpoint for `env`'s episode: `refresh` the physics' derived quantities at the
    top of every cycle (`sim.snapshot`), and with a `sink` hand it the cycle's snapshot."""
    def checkpoint(harness: HarnessSnapshot) -> None:
        if sink is None:
            env.robot.run_on_sim_thread(physics.refresh)
        else:
            sink(capture(env, tracker, backend, harness))

    return checkpoint


def capture(env: TaskEnv, tracker: InterventionTracker, backend: VLM, harness: HarnessSnapshot) -> EpisodeSnapshot:
    """The episode's snapshot at the top of cycle `harness.cycle` (called on the main loop's thread)."""
    def on_sim_thread(sim: Any) -> tuple[physics.PhysicsState, dict[str, Any]]:
        return physics.capture(sim), env.task_state(tracker)

    state, task = env.robot.run_on_sim_thread(on_sim_thread)
    stateful = _stateful(backend)
    return EpisodeSnapshot(harness, state, task, stateful.state() if stateful is not None else None)


@dataclass(frozen=True)
class ForkStart:
    """Where a fork starts: the snapshot of cycle `origin.cycle` and the two it refers to."""

    origin: ForkOrigin
    target: EpisodeSnapshot
    before: EpisodeSnapshot
    first: EpisodeSnapshot
    instruction: str | None = None
    """A new instruction from the fork point on (`harness.snapshot.ResumePoint.instruction`)."""

    @classmethod
    def from_blobs(cls, episode_id: str, cycle: int, blobs: Mapping[int, bytes],
                   instruction: str | None = None) -> ForkStart:
        """`blobs`: encoded snapshots by cycle, holding at least `needed_cycles`."""
        target = decode(blobs[cycle])
        if target.cycle != cycle:
            raise SnapshotError(f"the snapshot stored for cycle {cycle} is of cycle {target.cycle}")
        missing = sorted(c for c in needed_cycles(target) if c not in blobs)
        if missing:
            raise SnapshotError(f"episode {episode_id} lacks the snapshots of cycles {missing} that cycle {cycle} "
                                "refers to")
        return cls(ForkOrigin(episode_id, cycle), target, decode(blobs[target.harness.attempt.first_cycle]),
                   decode(blobs[1]), instruction)

    def resume_point(self, env: TaskEnv) -> ResumePoint:
        """Render the two observations, then put the scene where the origin was at the cycle."""
        first = self._observe_at(env, self.first, self.target.harness.first_state)
        before = self._observe_at(env, self.before, self.target.harness.attempt.before)
        env.robot.run_on_sim_thread(lambda sim: physics.restore(sim, self.target.physics))
        return ResumePoint(self.target.harness, first, before, self.origin, self.instruction)

    def restore_task(self, env: TaskEnv, tracker: InterventionTracker, backend: VLM) -> None:
        """The task's state (goal, interventions, stages, belt) and, when both the origin and the
        fork use the oracle, its memory."""
        env.robot.run_on_sim_thread(lambda sim: env.restore_task_state(tracker, self.target.task))
        stateful = _stateful(backend)
        if stateful is not None and self.target.backend is not None:
            stateful.restore(self.target.backend)

    @staticmethod
    def _observe_at(env: TaskEnv, snap: EpisodeSnapshot, state: RobotState) -> Observation:
        env.robot.run_on_sim_thread(lambda sim: physics.restore(sim, snap.physics))
        return dataclasses.replace(env.robot.observe(), state=state)


def needed_cycles(target: EpisodeSnapshot) -> set[int]:
    """The snapshots a fork at `target` reads: its own, its attempt's first cycle's and cycle 1's."""
    return {target.cycle, target.harness.attempt.first_cycle, 1}
