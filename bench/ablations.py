"""Ablation table with the noisy oracle (ORACLE backend: privileged simulator state, not a VLM).

50 seeded episodes across the pick-and-place tasks (seed i runs task i mod N) per configuration,
with injected errors `wrong_target=0.2,premature_done=0.1` by default. Prints success, mean wall
time and the paper's time score (60 * success% / mean wall s, pp/min), and the failure reasons.
Run: `.venv/bin/python bench/ablations.py [--episodes 50] [--workers 2]`.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from harness.config import EpisodeConfig
from harness.metrics import aggregate

CONFIGS: dict[str, dict[str, Any]] = {
    "full": {},
    "no-replan": {"ablations": frozenset({"no-replan"})},
    "no-verifier": {"ablations": frozenset({"no-verifier"})},
    "no-planner": {"ablations": frozenset({"no-planner"})},
    "no-monitor": {"ablations": frozenset({"no-monitor"})},
    "sync schedule": {"schedule": "sync"},
}


def run_one(job: tuple[str, int, str, float]) -> dict[str, Any]:
    config_name, seed, noise, latency_ms = job
    from server.backend_spec import BackendSpec
    from sim.env import TaskEnv
    from sim.tasks import list_tasks

    tasks = list_tasks("pick_place")
    task = tasks[seed % len(tasks)]
    spec = BackendSpec(name="oracle", oracle_noise=noise, oracle_latency_ms=latency_ms)
    with TaskEnv(task, seed=seed) as env:
        summary = env.run_episode(EpisodeConfig(**CONFIGS[config_name]), backend=spec.build(env))
    summary["config"] = config_name
    return summary


def run_table(episodes: int, noise: str, latency_ms: float, workers: int, configs: list[str]) -> dict[str, Any]:
    jobs = [(c, seed, noise, latency_ms) for c in configs for seed in range(episodes)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(run_one, jobs))
    return {c: aggregate(r for r in results if r["config"] == c) for c in configs}


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--noise", default="wrong_target=0.2,premature_done=0.1")
    p.add_argument("--latency-ms", type=float, default=0.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--configs", default=",".join(CONFIGS), help="comma-separated subset of " + ", ".join(CONFIGS))
    args = p.parse_args(argv)
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown:
        sys.exit(f"unknown config(s) {unknown}; valid: {list(CONFIGS)}")
    t0 = time.time()
    table = run_table(args.episodes, args.noise, args.latency_ms, args.workers, configs)
    print(f"ORACLE backend (privileged simulator state, not a VLM), noise {args.noise}, latency {args.latency_ms:g} ms, "
          f"{args.episodes} episodes per configuration ({time.time() - t0:.0f} s)")
    print(f"{'configuration':<15} {'success':>8} {'wall s':>8} {'time score':>11} {'cycles':>7} {'calls':>6}  failures")
    for name, agg in table.items():
        fails = ", ".join(f"{k}={v}" for k, v in sorted(agg.failures.items())) or "-"
        print(f"{name:<15} {agg.success_pct:7.1f}% {agg.mean_wall_s:8.2f} {agg.time_score:11.1f} "
              f"{agg.mean_cycles:7.1f} {agg.mean_vlm_calls:6.1f}  {fails}")


if __name__ == "__main__":
    main()
