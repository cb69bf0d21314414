"""Evaluation throughput at zero model latency: the local worker pool against Ray tasks.

Runs the same fixed set of oracle episodes (ORACLE backend: simulator state, not a VLM; no
injected latency, so simulation, rendering and the harness are all the cost) three times: the
local pool with 1 worker, with 2 workers, and as Ray tasks on a local Ray with 2 workers. Prints
episodes per minute for each and as a ratio to 1 local worker. Each run's time counts from the
first submission to the last result, worker start-up (spawn or Ray worker, imports) included;
Ray's own start-up (`ray.init` of a local Ray) and shut-down are timed and printed apart.
Every run must give the same per-episode outcomes; a difference is reported.

Run: `MUJOCO_GL=egl .venv/bin/python bench/eval_throughput.py [--episodes 8] [--tasks a,b]`
(needs the `ray` extra). On a 2-core machine, 2 workers can at best double the rate.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from server.backend_spec import BackendSpec
from server.evaluation import ray_pool
from server.evaluation.local import run_local
from server.evaluation.spec import EpisodeJob, EvalSpec

DEFAULT_TASKS = "put_ketchup_in_basket,put_cream_cheese_in_bowl"


def episodes(tasks: list[str], n: int) -> tuple[dict[str, Any], list[EpisodeJob]]:
    """The specification and its first `n` episodes, seeds interleaved across the tasks."""
    spec = EvalSpec(targets=tasks, seeds=list(range(math.ceil(n / len(tasks)))), backend=BackendSpec(name="oracle"))
    jobs, _ = spec.jobs()
    return spec.model_dump(mode="json"), sorted(jobs, key=lambda j: (j.seed, tasks.index(j.task)))[:n]


def timed(run: Callable[[Callable[[dict[str, Any]], None]], None]) -> tuple[float, dict[str, tuple[Any, ...]]]:
    """Wall seconds of `run(on_result)` and the outcomes it gave, by episode key."""
    out: dict[str, tuple[Any, ...]] = {}

    def on_result(result: dict[str, Any]) -> None:
        r = result["record"]
        out[r["key"]] = (r["success"], r["failure"], r["cycles"])
        print(f"  {r['key']}: {'success' if r['success'] else r['failure']}, {r['cycles']} cycles, "
              f"{r['wall_time_s']:.1f} s", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    run(on_result)
    return time.perf_counter() - t0, out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--tasks", default=DEFAULT_TASKS, help="comma-separated task ids")
    args = p.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    spec_json, jobs = episodes([t.strip() for t in args.tasks.split(",") if t.strip()], args.episodes)
    print(f"{len(jobs)} oracle episodes at zero model latency on {os.cpu_count()} CPUs, "
          f"image size {os.environ.get('MOTORMIND_SIM_IMAGE_SIZE', 'default')}", flush=True)

    runs: dict[str, tuple[float, dict[str, tuple[Any, ...]]]] = {}
    for workers in (1, 2):
        print(f"local pool, {workers} worker(s):", file=sys.stderr, flush=True)

        def local(on_result: Callable[[dict[str, Any]], None], w: int = workers) -> None:
            run_local(spec_json, jobs, on_result, workers=w)

        runs[f"local x{workers}"] = timed(local)

    print("Ray (local), 2 workers:", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    ray, _, connected_here = ray_pool.start("local", 2)
    startup_s = time.perf_counter() - t0
    try:
        task = ray_pool.episode_task(ray, env_per_task=not connected_here)

        def on_ray(on_result: Callable[[dict[str, Any]], None]) -> None:
            ray_pool.stream(ray, task, spec_json, jobs, on_result, workers=2)

        runs["ray x2"] = timed(on_ray)
    finally:
        t0 = time.perf_counter()
        ray.shutdown()
        shutdown_s = time.perf_counter() - t0

    base_s = runs["local x1"][0]
    print(f"{'run':<10} {'wall s':>8} {'episodes/min':>13} {'ratio to 1 worker':>18}")
    for name, (wall_s, _) in runs.items():
        print(f"{name:<10} {wall_s:8.1f} {60 * len(jobs) / wall_s:13.2f} {base_s / wall_s:18.2f}")
    print(f"Ray start-up (ray.init, local) {startup_s:.1f} s, shut-down {shutdown_s:.1f} s (not in the figures above)")
    reference = runs["local x1"][1]
    for name, (_, outcomes) in runs.items():
        if outcomes != reference:
            diff = sorted(k for k in reference.keys() | outcomes.keys() if reference.get(k) != outcomes.get(k))
            print(f"outcomes differ from local x1 in {name}: {diff}")
    load = os.getloadavg()
    print(f"load average at the end {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} (other work on the machine skews this)")


if __name__ == "__main__":
    main()
