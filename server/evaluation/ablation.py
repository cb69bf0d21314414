"""Batch evaluation helpers: run seeded episode sets per configuration and aggregate them."""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from harness.config import EpisodeConfig
from harness.metrics import Aggregate, aggregate

ABLATION_CONFIGS: dict[str, dict[str, Any]] = {
    "full": {},
    "no-replan": {"ablations": frozenset({"no-replan"})},
    "no-verifier": {"ablations": frozenset({"no-verifier"})},
    "no-planner": {"ablations": frozenset({"no-planner"})},
    "no-monitor": {"ablations": frozenset({"no-monitor"})},
    "sync schedule": {"schedule": "sync"},
}


def run_seeded(job: tuple[str, int, str, float, str]) -> dict[str, Any]:
    """One episode: (config name, seed, oracle noise, oracle latency ms, suite). Seed i runs task i mod N."""
    config_name, seed, noise, latency_ms, suite = job
    from server.backend_spec import BackendSpec
    from sim.env import TaskEnv
    from sim.tasks import list_tasks

    tasks = list_tasks(suite)
    task = tasks[seed % len(tasks)]
    spec = BackendSpec(name="oracle", oracle_noise=noise, oracle_latency_ms=latency_ms)
    with TaskEnv(task, seed=seed) as env:
        summary = env.run_episode(EpisodeConfig(**ABLATION_CONFIGS[config_name]), backend=spec.build(env))
    summary["config"] = config_name
    return summary


def ablation_table(seeds: list[int], configs: list[str], noise: str, latency_ms: float = 0.0,
                   workers: int = 2, suite: str = "pick_place",
                   progress: Callable[[int, int, dict[str, Any]], None] | None = None,
                   ) -> tuple[dict[str, Aggregate], list[dict[str, Any]]]:
    """Run every (configuration, seed) pair in `workers` processes and aggregate per configuration.
    `progress(done, total, summary)` is called as each episode finishes (in completion order)."""
    unknown = [c for c in configs if c not in ABLATION_CONFIGS]
    if unknown:
        raise ValueError(f"unknown configuration(s) {unknown}; valid: {list(ABLATION_CONFIGS)}")
    jobs = [(c, seed, noise, latency_ms, suite) for c in configs for seed in seeds]
    # spawn, not fork: forking a process that runs simulator, monitor and server threads can
    # copy a held lock into the child and deadlock it.
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(run_seeded, job) for job in jobs]
        for done, fut in enumerate(as_completed(futures), start=1):
            if progress is not None:
                progress(done, len(jobs), fut.result())
        results = [f.result() for f in futures]  # in submission order, whatever order they finished in
    return {c: aggregate(r for r in results if r["config"] == c) for c in configs}, results
