"""Where an oracle episode's time goes at zero model latency, per executor cycle.

Splits wall time into rendering (camera frames), physics (mj_step), IK (mink), the oracle
backend itself (privileged snapshot + policy), and harness work (prompt building, parsing,
validation, events): the remainder. Run: `.venv/bin/python bench/episode_overhead.py`.
"""

from __future__ import annotations

import argparse
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from harness.config import EpisodeConfig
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
            beside = main_thread_only and threading.current_thread() is not threading.main_thread()
            (BESIDE if beside else TOTALS)[bucket] += time.perf_counter() - t0

    setattr(owner, attr, wrapper)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="put_ketchup_in_basket")
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()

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


if __name__ == "__main__":
    main()
