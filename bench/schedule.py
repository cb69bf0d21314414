"""Episode wall time with the synchronous schedule vs the default concurrent one.

ORACLE backend (privileged simulator state, not a VLM) with a simulated model latency of 276 ms
per call (jittered), paused clock, the same tasks and seeds for both schedules.
Run: `.venv/bin/python bench/schedule.py [--episodes 6] [--latency-ms 276]`.
"""

from __future__ import annotations

import argparse
import statistics

from harness.config import EpisodeConfig
from harness.metrics import aggregate
from server.backend_spec import BackendSpec
from sim.env import TaskEnv
from sim.tasks import list_tasks


def run(schedule: str, episodes: int, latency_ms: float) -> list[dict]:
    tasks = list_tasks("pick_place")
    out = []
    for seed in range(episodes):
        task = tasks[seed % len(tasks)]
        spec = BackendSpec(name="oracle", oracle_latency_ms=latency_ms)
        with TaskEnv(task, seed=seed) as env:
            summary = env.run_episode(EpisodeConfig(schedule=schedule), backend=spec.build(env))  # type: ignore[arg-type]
        summary["schedule"] = schedule
        out.append(summary)
        print(f"  {schedule:<10} {task.id:<32} seed {seed}: {summary['wall_time_s']:6.2f} s, "
              f"{summary['vlm_calls']} calls, success={summary['success']}", flush=True)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--latency-ms", type=float, default=276.0)
    args = p.parse_args()
    results = {s: run(s, args.episodes, args.latency_ms) for s in ("sync", "concurrent")}
    aggs = {s: aggregate(r) for s, r in results.items()}
    ratios = [a["wall_time_s"] / b["wall_time_s"] for a, b in zip(results["sync"], results["concurrent"], strict=True)]
    print(f"\nORACLE backend, {args.latency_ms:g} ms per call, {args.episodes} episodes per schedule")
    for s, a in aggs.items():
        print(f"{s:<11} mean wall {a.mean_wall_s:6.2f} s, success {a.success_pct:5.1f}%, mean calls {a.mean_vlm_calls:5.1f}")
    print(f"sync / concurrent wall-time ratio: {aggs['sync'].mean_wall_s / aggs['concurrent'].mean_wall_s:.2f} "
          f"(per-episode median {statistics.median(ratios):.2f})")


if __name__ == "__main__":
    main()
