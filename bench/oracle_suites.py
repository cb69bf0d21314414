"""Per-task success of the ORACLE backend (simulator state, not a VLM) over seeded episodes.

Every registered task (or `--tasks`), seeds 0..N-1, in `--mode perception` (default: the Locator
boxes segmentation renders, the Executor acts on the harness's triangulated estimate) or
`privileged` (the Executor reads true poses). Prints one line per task: successes, mean wall
time and cycles, and the failure reasons; with `--why`, the last target estimates and verdicts of
each failed episode (from its event log).
Run: `.venv/bin/python bench/oracle_suites.py [--seeds 5] [--workers 2] [--mode perception]`.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any


def run_one(job: tuple[str, int, str, str]) -> dict[str, Any]:
    task_id, seed, mode, noise = job
    from harness.config import EpisodeConfig
    from harness.events import Event
    from sim.env import TaskEnv
    from sim.oracle.noise import OracleNoise
    from sim.tasks import get_task

    events: list[Event] = []
    with TaskEnv(get_task(task_id), seed=seed) as env:
        summary = env.run_episode(EpisodeConfig(), backend=env.oracle(OracleNoise.parse(noise), mode=mode),  # type: ignore[arg-type]
                                  sinks=[events.append])
    why: list[str] = []
    if not summary["success"]:
        for e in events:
            if e.kind in ("target_estimate", "verdict", "alert", "intervention"):
                payload = e.payload.model_dump(mode="json", exclude={"rays", "boxes"})
                payload.pop("kind", None)
                why.append(f"{e.kind} {json.dumps(payload)[:240]}")
    summary["why"] = why[-8:]
    return summary


def main(argv: list[str] | None = None) -> None:
    from sim.tasks import TASKS

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--mode", choices=("perception", "privileged"), default="perception")
    p.add_argument("--noise", default="", help="oracle noise, e.g. locator_wrong_box=0.1 (default none)")
    p.add_argument("--tasks", default="", help="comma-separated task ids (default: every registered task)")
    p.add_argument("--why", action="store_true", help="print the event-log tail of each failed episode")
    args = p.parse_args(argv)
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()] or sorted(TASKS)
    jobs = [(t, s, args.mode, args.noise) for t in tasks for s in range(args.seeds)]
    t0 = time.time()
    results: dict[str, list[dict[str, Any]]] = defaultdict(list)
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(run_one, job) for job in jobs]
        for done, fut in enumerate(as_completed(futures), start=1):
            r = fut.result()
            results[r["task"]].append(r)
            outcome = "success" if r["success"] else f"failure ({r['failure']})"
            print(f"[{done}/{len(jobs)} {time.time() - t0:5.0f} s] {r['task']} seed {r['seed']}: {outcome}",
                  file=sys.stderr, flush=True)
    print(f"ORACLE backend ({args.mode} mode; simulator state, not a VLM), noise {args.noise or 'none'}, "
          f"seeds 0-{args.seeds - 1} ({time.time() - t0:.0f} s, {args.workers} workers)")
    print(f"{'task':<40} {'success':>8} {'wall s':>7} {'cycles':>7}  failures")
    total = 0
    for task in tasks:
        rs = sorted(results[task], key=lambda r: r["seed"])
        ok = sum(r["success"] for r in rs)
        total += ok
        fails = Counter(r["failure"] for r in rs if not r["success"])
        seeds = ",".join(str(r["seed"]) for r in rs if not r["success"])
        failures = ", ".join(f"{k}={v}" for k, v in sorted(fails.items())) + (f" (seeds {seeds})" if seeds else "")
        print(f"{task:<40} {ok:>4}/{len(rs):<3} {sum(r['wall_time_s'] for r in rs) / len(rs):7.1f} "
              f"{sum(r['cycles'] for r in rs) / len(rs):7.1f}  {failures or '-'}")
        if args.why:
            for r in rs:
                if not r["success"]:
                    print(f"  seed {r['seed']}: {r['failure']}: {r['failure_detail']}")
                    for line in r["why"]:
                        print(f"    {line}")
    print(f"all tasks: {total}/{len(jobs)} ({100.0 * total / max(1, len(jobs)):.1f} %)")


if __name__ == "__main__":
    main()
