"""`motormind run TASK`: one episode headless, a progress line per cycle, a summary at the end."""

from __future__ import annotations

import argparse
import json
import sys

from harness.config import ABLATIONS, EpisodeConfig

BACKENDS = ("oracle",)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("task", help="task id (see `motormind tasks`)")
    p.add_argument("--backend", default="oracle", choices=BACKENDS,
                   help="model backend; 'oracle' reads privileged simulator state (a test/demo backend)")
    p.add_argument("--seed", type=int, default=0, help="layout seed (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON summary object as the last line")
    p.add_argument("--ablate", action="append", default=[], choices=ABLATIONS, metavar="NAME",
                   help=f"switch a component off (repeatable): {', '.join(ABLATIONS)}")
    p.add_argument("--wall-budget", type=float, default=None, help="episode wall-clock budget in seconds (default 450)")
    p.add_argument("--quiet", action="store_true", help="no per-cycle progress lines")


def cmd_run(args: argparse.Namespace) -> int:
    from sim.env import TaskEnv
    from sim.tasks import get_task
    from server.cli import CLIError

    if args.seed < 0:
        raise CLIError("--seed must be a non-negative integer")
    task = get_task(args.task)
    budgets = {} if args.wall_budget is None else {"wall_clock_s": args.wall_budget}
    config = EpisodeConfig.model_validate({"ablations": frozenset(args.ablate), "budgets": budgets})
    progress = None if args.quiet else (lambda line: print(line, file=sys.stderr if args.json else sys.stdout, flush=True))
    label = "ORACLE (privileged simulator state, not a VLM)" if args.backend == "oracle" else args.backend
    if progress:
        progress(f"task {task.id} seed {args.seed}: {task.instruction!r} with backend {label}")
    with TaskEnv(task, seed=args.seed) as env:
        summary = env.run_episode(config, progress=progress)
    if args.json:
        print(json.dumps(summary))
    else:
        verdict = "SUCCESS" if summary["success"] else f"FAILURE ({summary['failure']})"
        print(f"{verdict}: {task.id} seed {args.seed} in {summary['cycles']} cycles, {summary['vlm_calls']} calls "
              f"to {label}; wall {summary['wall_time_s']:.1f} s, sim {summary['sim_time_s']:.1f} s")
    return 0
