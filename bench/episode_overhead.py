"""Where an oracle episode's time goes at zero model latency, per executor cycle.

Splits wall time into rendering (camera frames), physics (mj_step), IK (mink), the oracle
backend itself (privileged snapshot + policy), and harness work (prompt building, parsing,
validation, events): the remainder. Run: `.venv/bin/python bench/episode_overhead.py`.

Then the harness's own work per cycle, measured alone: the same loop (prompts, parsing,
validation, the Controller, events, the Monitor and Memory threads) on `harness.testing`'s
FakeRobot (motion takes no time) with a ScriptedVLM answering at once, so neither model calls,
physics nor rendering are in it. The goal is at most 5 ms per cycle.
"""

from __future__ import annotations

import argparse
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from harness.config import EpisodeConfig
from harness.episode import Episode
from harness.testing import FakeRobot, ScriptedVLM, default_camera, quiet_monitor
from harness.vlm.protocol import VLMRequest
from sim.armsim import ArmSim
from sim.cameras import CameraRig
from sim.env import TaskEnv
from sim.ik import DiffIK
from sim.oracle.backend import OracleVLM
from sim.tasks import get_task

TOTALS: dict[str, float] = defaultdict(float)
BESIDE: dict[str, float] = defaultdict(float)  # time spent on threads that run beside the main loop


def timed(owner: Any, attr: str, bucket: str, main_thread_only: bool = False) -> None:
    """Add the time of every `owner.attr` call to `bucket`. With `main_thread_only`, calls from
    other threads (the Monitor's and the Memory writer's) go to BESIDE instead: they overlap the
    main loop, so counting them in the split would count wall time twice."""
    original: Callable[..., Any] = getattr(owner, attr)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            here = threading.current_thread()
            # The main loop's model calls run on a "vlm-<role>" thread it waits on (so a stop can
            # abandon them): they are the main loop's time; the monitor's and memory's are not.
            beside = main_thread_only and here is not threading.main_thread() and not here.name.startswith("vlm-")
            (BESIDE if beside else TOTALS)[bucket] += time.perf_counter() - t0

    setattr(owner, attr, wrapper)


def harness_own_work(episodes: int, cycles_per_episode: int = 10) -> tuple[float, int]:
    """Wall ms per executor cycle of the harness alone (FakeRobot, instant ScriptedVLM), and the
    number of cycles measured. Each episode: one subgoal, `cycles_per_episode` cycles of three
    small moves, done on the last."""

    def executor(request: VLMRequest[Any]) -> dict[str, Any]:
        inputs = request.inputs
        done = inputs is not None and len(getattr(inputs, "history", ())) >= cycles_per_episode - 1
        moves = [{"type": "move", "direction": d, "distance_mm": 2} for d in ("left", "forward", "right")]
        return {"assessment": "moving", "done": done, "command": {"actions": moves}}

    total_cycles, wall = 0, 0.0
    for _ in range(episodes):
        robot = FakeRobot(cameras=[default_camera("front", 320, 240), default_camera("side", 320, 240)])
        vlm = ScriptedVLM({
            "planner": [{"subgoals": [{"description": "wiggle", "success_criterion": "moved"}]}],
            "executor": executor,
            "verifier": lambda r: {"success": True, "reason": "moved"},
            "motion_supervisor": quiet_monitor, "scene_monitor": quiet_monitor,
            "memory": lambda r: {"note": "moving"},
        })
        config = EpisodeConfig(keyframe_every_cycle=False)
        episode = Episode(robot, vlm, "wiggle", config, sim_clock=robot.sim_time)
        t0 = time.perf_counter()
        result = episode.run()
        wall += time.perf_counter() - t0
        total_cycles += result.cycles
    return 1000.0 * wall / max(1, total_cycles), total_cycles


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="put_ketchup_in_basket")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--harness-episodes", type=int, default=20)
    args = parser.parse_args()

    own_ms, own_cycles = harness_own_work(args.harness_episodes)

    timed(CameraRig, "rgb", "rendering")
    timed(CameraRig, "depth", "rendering")
    timed(ArmSim, "physics_step", "physics")
    timed(DiffIK, "solve", "ik")
    timed(DiffIK, "fk", "ik")
    timed(OracleVLM, "call", "oracle backend", main_thread_only=True)

    task = get_task(args.task)
    cycles = 0
    wall = 0.0
    successes = 0
    for seed in range(args.seeds):
        with TaskEnv(task, seed) as env:
            t0 = time.perf_counter()
            summary = env.run_episode(EpisodeConfig())
            wall += time.perf_counter() - t0
            cycles += summary["cycles"]
            successes += bool(summary["success"])
    accounted = sum(TOTALS.values())
    TOTALS["harness + glue (prompts, parsing, validation, events, motion-loop Python)"] = max(0.0, wall - accounted)
    print(f"task {task.id}, {args.seeds} oracle episodes (ORACLE backend, zero model latency), "
          f"{successes}/{args.seeds} succeeded, {cycles} executor cycles, {wall:.2f} s wall")
    print(f"{'bucket':<58} {'ms/cycle':>9} {'share':>7}")
    for bucket, total in sorted(TOTALS.items(), key=lambda kv: -kv[1]):
        print(f"{bucket:<58} {1000 * total / cycles:9.1f} {100 * total / wall:6.1f}%")
    print(f"{'total':<58} {1000 * wall / cycles:9.1f}")
    for bucket, total in BESIDE.items():
        print(f"beside the loop, not in the total: {bucket} on the monitor and memory threads "
              f"{1000 * total / cycles:.1f} ms/cycle")
    print("note: physics and IK include the simulated motion itself (the paused clock runs it as fast as it can);\n"
          "the oracle bucket includes its privileged snapshot round-trips to the sim thread.")
    verdict = "within" if own_ms <= 5.0 else "over"
    print(f"harness's own work (FakeRobot, instant ScriptedVLM, no physics/rendering/model): "
          f"{own_ms:.2f} ms/cycle over {own_cycles} cycles ({verdict} the 5 ms goal)")


if __name__ == "__main__":
    main()
