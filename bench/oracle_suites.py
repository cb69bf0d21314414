"""Per-task success of the ORACLE backend (simulator state, not a VLM) over seeded episodes.

Every registered task (or `--tasks`), seeds 0..N-1, in `--mode perception` (default: the Locator
boxes segmentation renders, the Executor acts on the harness's triangulated estimate) or
`privileged` (the Executor reads true poses), on the paused clock unless `--clock realtime` (the
online suites' own default; paused keeps a sweep fast: the oracle answers at once). Prints one line
per task: successes, mean wall time and cycles, how many episodes reached the task's online event
(an intervention fired; the target grasped off the belt), and the failure reasons; with `--why`,
the last target estimates and verdicts of each failed episode (from its event log).
With `--conditions base,lan,object,swap,task,environment` (LIBERO tasks), one table per LIBERO-PRO
condition (KIND[:N], variant 0 by default); a condition a task does not have is skipped.
Run: `.venv/bin/python bench/oracle_suites.py [--seeds 5] [--workers 2] [--mode perception]
[--tasks libero_object,...] [--conditions base,lan]`.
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


def run_one(job: tuple[str, int, str, str, str, str]) -> dict[str, Any]:
    task_id, seed, mode, noise, condition, clock = job
    from harness.config import EpisodeConfig
    from harness.events import Event
    from sim.env import TaskEnv
    from sim.oracle.noise import OracleNoise
    from sim.tasks import get_task
    from sim.tasks.perturbed import perturbed_task

    events: list[Event] = []
    task = get_task(task_id)
    if condition != "-":
        try:
            task = perturbed_task(task, condition)
        except ValueError as err:  # PerturbError: a condition the task does not have, or a no-op
            return {"task": task_id, "seed": seed, "condition": condition, "skipped": str(err)}
    try:
        with TaskEnv(task, seed=seed, clock=clock) as env:  # type: ignore[arg-type]
            summary = env.run_episode(EpisodeConfig(), backend=env.oracle(OracleNoise.parse(noise), mode=mode),  # type: ignore[arg-type]
                                      sinks=[events.append])
    except Exception as err:  # one episode's crash is that episode's failure, not the end of the sweep
        return {"task": task_id, "seed": seed, "condition": condition, "success": False, "failure": "worker_error",
                "wall_time_s": 0.0, "cycles": 0, "why": [f"{type(err).__name__}: {err}"[:240]]}
    why: list[str] = []
    if not summary["success"]:
        for e in events:
            if e.kind in ("target_estimate", "verdict", "alert", "intervention"):
                payload = e.payload.model_dump(mode="json", exclude={"rays", "boxes"})
                payload.pop("kind", None)
                why.append(f"{e.kind} {json.dumps(payload)[:240]}")
    summary["why"] = why[-8:]
    summary["condition"] = condition
    return summary


def main(argv: list[str] | None = None) -> None:
    from sim.tasks import TASKS

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--mode", choices=("perception", "privileged"), default="perception")
    p.add_argument("--noise", default="", help="oracle noise, e.g. locator_wrong_box=0.1 (default none)")
    p.add_argument("--tasks", default="", help="comma-separated task ids or suites (default: every registered task)")
    p.add_argument("--conditions", default="-", help="comma-separated LIBERO-PRO conditions KIND[:N] for the LIBERO "
                   "tasks, e.g. base,lan,object,swap,task,environment (default: the task as registered)")
    p.add_argument("--clock", choices=("paused", "realtime"), default="paused",
                   help="the episodes' clock (default paused; realtime runs each in wall time)")
    p.add_argument("--why", action="store_true", help="print the event-log tail of each failed episode")
    args = p.parse_args(argv)
    from sim.tasks import list_tasks, suites

    names = [t.strip() for t in args.tasks.split(",") if t.strip()]
    tasks = [x for n in names for x in ([t.id for t in list_tasks(n)] if n in suites() else [n])] or sorted(TASKS)
    conditions = [c.strip() for c in args.conditions.split(",") if c.strip()]
    jobs = [(t, s, args.mode, args.noise, c, args.clock) for c in conditions for t in tasks for s in range(args.seeds)]
    t0 = time.time()
    results: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(run_one, job) for job in jobs]
        for done, fut in enumerate(as_completed(futures), start=1):
            r = fut.result()
            if "skipped" in r:
                print(f"[{done}/{len(jobs)}] {r['task']} {r['condition']}: skipped ({r['skipped'][:120]})", file=sys.stderr)
                continue
            results[(r["condition"], r["task"])].append(r)
            outcome = "success" if r["success"] else f"failure ({r['failure']})"
            print(f"[{done}/{len(jobs)} {time.time() - t0:5.0f} s] {r['task']} {r['condition']} seed {r['seed']}: "
                  f"{outcome}", file=sys.stderr, flush=True)
    print(f"ORACLE backend ({args.mode} mode; simulator state, not a VLM), noise {args.noise or 'none'}, "
          f"seeds 0-{args.seeds - 1} ({time.time() - t0:.0f} s, {args.workers} workers)")
    total = ran = 0
    for condition in conditions:
        print(f"condition {condition if condition != '-' else 'as registered'}")
        print(f"{'task':<40} {'success':>8} {'wall s':>7} {'cycles':>7} {'reached':>8}  failures")
        for task in tasks:
            rs = sorted(results[(condition, task)], key=lambda r: r["seed"])
            ran += len(rs)
            total += report(task, rs, args.why)
    print(f"all tasks: {total}/{ran} ({100.0 * total / max(1, ran):.1f} %)")


def reached(rs: list[dict[str, Any]]) -> str:
    """How many episodes reached what makes the task online: an intervention fired (scene and
    prompt shift), or the target was grasped off the belt (the conveyor suites); "-" for others.
    Episodes that ended before it stay in the success denominator."""
    if any((r.get("interventions") or {}).get("interventions") for r in rs):
        n = sum(bool((r.get("interventions") or {}).get("triggered")) for r in rs)
    elif any(r.get("conveyor") for r in rs):
        n = sum(any(v["handed_at_s"] is not None for v in r["conveyor"]["riders"].values()) for r in rs if r.get("conveyor"))
    else:
        return "-"
    return f"{n}/{len(rs)}"


def report(task: str, rs: list[dict[str, Any]], why: bool) -> int:
    """Print one task's line (and with `why` its failures' event tails); return its successes."""
    if not rs:
        print(f"{task:<40}  (condition not applicable)")
        return 0
    ok = sum(r["success"] for r in rs)
    fails = Counter(r["failure"] for r in rs if not r["success"])
    seeds = ",".join(str(r["seed"]) for r in rs if not r["success"])
    failures = ", ".join(f"{k}={v}" for k, v in sorted(fails.items())) + (f" (seeds {seeds})" if seeds else "")
    print(f"{task:<40} {ok:>4}/{len(rs):<3} {sum(r['wall_time_s'] for r in rs) / len(rs):7.1f} "
          f"{sum(r['cycles'] for r in rs) / len(rs):7.1f} {reached(rs):>8}  {failures or '-'}")
    if why:
        for r in rs:
            if not r["success"]:
                print(f"  seed {r['seed']}: {r['failure']}: {r['failure_detail']}")
                for line in r["why"]:
                    print(f"    {line}")
    return ok

if __name__ == "__main__":
    main()
