"""`motormind eval`: run suites under conditions and seeds into a folder of results, and
`motormind eval report DIR` / `motormind eval compare DIR DIR` from those files."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from harness.config import ABLATIONS
from server.commands.errors import CLIError
from server.commands.run import add_backend_arguments, backend_spec

EPILOG = """\
examples:
  motormind eval libero_goal --condition base,lan --seeds 0-4 --backend oracle --out runs/goal
  motormind eval libero_goal libero_spatial --configs full,no-verifier,no-monitor --seeds 0-2 --out runs/abl
  motormind eval libero_object --condition lan --control --seeds 0-9 --workers 2 --out runs/obj --resume
  motormind eval report runs/goal          rebuild summary.json, episodes.csv, report.md and plots/
  motormind eval compare runs/a runs/b     two runs side by side (differences with 95% intervals)
  motormind eval pick_place --configs full,no-verifier --paired --seeds 0-4 --out runs/paired
                                           no-verifier forked from full's states (McNemar's exact test)

files in --out: spec.json, episodes.jsonl (one record per finished episode, appended as each ends),
events/*.jsonl.gz, episodes.csv, summary.json, report.md, plots/*.png. The oracle backend reads
simulator state: its figures are a test of the harness, never VLM results.
"""


def register(sub: Any) -> None:
    from server.evaluation.spec import PRESETS

    p = sub.add_parser("eval", help="evaluate suites x conditions x seeds; report and compare runs",
                       description=__doc__, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("targets", nargs="*", metavar="SUITE|TASK",
                   help="suites or task ids (`motormind tasks`); or `report DIR` / `compare DIR DIR`")
    p.add_argument("--condition", default="base", metavar="C[,C...]",
                   help="LIBERO-PRO conditions: base, lan, object, swap, task, environment (each KIND[:N]); "
                        "default base")
    p.add_argument("--seeds", default=None, help="seeds, e.g. 0-9 or 0,3,5-7 (default 0)")
    p.add_argument("--episodes", type=int, default=None, help="N episodes per task, seeds S..S+N-1 (with --seed)")
    p.add_argument("--seed", type=int, default=0, help="the first seed with --episodes (default 0)")
    p.add_argument("--control", action="store_true", help="also run each perturbed condition's unperturbed twin")
    p.add_argument("--include-assisted", action="store_true",
                   help="count operator-assisted episodes in success (default: flagged and left out)")
    add_backend_arguments(p)
    h = p.add_argument_group("harness")
    h.add_argument("--ablate", action="append", default=[], choices=ABLATIONS, metavar="NAME",
                   help=f"switch a component off (repeatable; one configuration): {', '.join(ABLATIONS)}")
    h.add_argument("--schedule", choices=("concurrent", "sync"), default="concurrent")
    h.add_argument("--configs", default=None, metavar="NAME[,NAME...]",
                   help=f"several configurations in one run, from the presets: {', '.join(PRESETS)}")
    h.add_argument("--paired", action="store_true",
                   help="paired comparison: the first of --configs is the baseline, run with a snapshot per cycle; "
                        "the others fork each baseline episode at its decision points (per-decision win/loss, "
                        "McNemar's exact test; paired.md, paired.json; docs/fork.md)")
    h.add_argument("--paired-control", action="store_true",
                   help="--paired: also fork the baseline configuration itself at the same points (a check: its "
                        "forks should end as the baseline did)")
    h.add_argument("--decision-points", choices=("attempts", "cycles"), default="attempts",
                   help="--paired: fork at the first cycle of every subgoal attempt (default) or at every cycle")
    h.add_argument("--clock", choices=("paused", "realtime"), default=None,
                   help="default: each task's own (realtime for the online suites, paused for the base suites)")
    h.add_argument("--wall-budget", type=float, default=None, help="episode wall-clock budget in seconds")
    r = p.add_argument_group("running")
    r.add_argument("--out", default=None, help="the evaluation's folder (required to run)")
    r.add_argument("--resume", action="store_true", help="continue the evaluation in --out, skipping finished episodes")
    r.add_argument("--workers", type=int, default=2, help="episodes at once (default 2)")
    r.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run episodes as Ray tasks on the cluster at ADDRESS, or `local` to start a local Ray")
    r.add_argument("--quiet", action="store_true", help="one line per finished episode instead of a live line")
    r.add_argument("--json", action="store_true", help="print the summary as JSON at the end")
    r.add_argument("--rediagnose", action="store_true",
                   help="report: recompute each episode's failure taxonomy from its stored events")
    p.set_defaults(handler=cmd_eval)


def _seeds(args: argparse.Namespace) -> list[int]:
    from server.evaluation.spec import parse_seeds

    if args.episodes is not None:
        if args.seeds is not None:
            raise CLIError("give --seeds or --episodes N [--seed S], not both")
        if args.episodes < 1 or args.seed < 0:
            raise CLIError("--episodes must be at least 1 and --seed non-negative")
        return list(range(args.seed, args.seed + args.episodes))
    try:
        return parse_seeds(args.seeds or "0")
    except ValueError as err:
        raise CLIError(f"--seeds: {err}") from None


def spec_from_args(args: argparse.Namespace) -> Any:
    from harness.config import Budgets
    from server.evaluation.spec import Configuration, EvalSpec

    if args.paired_control and not args.paired:
        raise CLIError("--paired-control goes with --paired")
    if args.configs and (args.ablate or args.schedule != "concurrent"):
        raise CLIError("give --configs or --ablate/--schedule, not both")
    try:
        if args.configs:
            configs = [Configuration.preset(c.strip()) for c in args.configs.split(",") if c.strip()]
        else:
            configs = [Configuration(ablations=args.ablate, schedule=args.schedule)]
        budgets = None if args.wall_budget is None else Budgets(wall_clock_s=args.wall_budget)
        return EvalSpec(targets=args.targets, conditions=[c.strip() for c in args.condition.split(",") if c.strip()],
                        seeds=_seeds(args), backend=backend_spec(args), configs=configs, clock=args.clock,
                        budgets=budgets, control=args.control, include_assisted=args.include_assisted,
                        paired=args.paired, paired_control=args.paired_control,
                        decision_points=args.decision_points)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise CLIError(f"{where + ': ' if where else ''}{first['msg'].removeprefix('Value error, ')}") from None


def cmd_eval(args: argparse.Namespace) -> int:
    from server.evaluation.outdir import EvalDir, EvalDirError
    from server.evaluation.progress import Progress
    from server.evaluation.run import build, evaluate

    head = args.targets[0] if args.targets else None
    try:
        if head == "report":
            if len(args.targets) != 2:
                raise CLIError("usage: motormind eval report DIR")
            summary = build(EvalDir(_existing(args.targets[1])), rediagnose=args.rediagnose)
            return _finish(summary, Path(args.targets[1]), args.json)
        if head == "compare":
            return _compare(args)
        if not args.out:
            raise CLIError("--out DIR is required: the folder the evaluation's files go to")
        out = EvalDir(args.out)
        if not args.targets:
            if not args.resume:
                raise CLIError("name suites or tasks to evaluate (or --resume --out DIR to continue one)")
            spec = out.load_spec()
        else:
            spec = spec_from_args(args)
        if args.workers < 1:
            raise CLIError("--workers must be at least 1")
        if spec.paired and args.ray:
            raise CLIError("--paired runs in local workers (--workers), not on Ray")
        jobs, _ = (spec.baseline() if spec.paired else spec).jobs()
        if not jobs:
            raise CLIError("no episode to run: every condition was skipped for every task (see spec.json)")
        progress = Progress(len(jobs), live=False if args.quiet else None)

        def announce(line: str) -> None:
            print(line, file=sys.stderr, flush=True)

        summary = evaluate(spec, out, resume=args.resume, workers=args.workers, ray=args.ray, progress=progress,
                           announce=announce)
    except EvalDirError as err:
        raise CLIError(str(err)) from None
    return _finish(summary, Path(args.out), args.json)


def _existing(path: str) -> str:
    if not (Path(path) / "spec.json").is_file():
        raise CLIError(f"{path} holds no evaluation (no spec.json)")
    return path


def _finish(summary: dict[str, Any], folder: Path, as_json: bool) -> int:
    if as_json:
        print(json.dumps(summary))
        return 0
    for g in summary["groups"]:
        if g["level"] in ("condition", "overall"):
            low, high = g["interval"]
            where = g.get("condition", "all conditions")
            print(f"{g['config']:<16} {where:<14} {g['successes']:>4}/{g['episodes']:<4} "
                  f"{100 * g['success_rate']:5.1f}% [{100 * low:.1f}, {100 * high:.1f}]  wall {g['mean_wall_s']:.1f} s  "
                  f"time score {g['time_score']:.2f}")
    for c in (summary.get("paired") or {}).get("comparisons", []):
        e = c["per_episode"]
        what = "control (the baseline forked)" if c["config"] == c["baseline"] else c["config"]
        print(f"paired {what} vs {c['baseline']}: {c['decisions']} decisions, {c['baseline']} wins "
              f"{c['baseline_wins']}, {'its forks' if c['config'] == c['baseline'] else c['config']} wins {c['fork_wins']}, ties {c['both_succeed']}+{c['both_fail']}; "
              f"McNemar exact p = {c['mcnemar_p']:.4g} (one decision per episode: {e['baseline_wins']}:{e['fork_wins']}, "
              f"p = {e['mcnemar_p']:.4g})")
    print(f"{summary['backend_label']}; files in {folder}: report.md, summary.json, episodes.csv, plots/"
          + (", paired.md, paired.json" if summary.get("paired") else "")
          + ("" if summary["complete"] else f" (incomplete: {summary['episodes']}/{summary['expected_episodes']})"))
    return 0


def _compare(args: argparse.Namespace) -> int:
    from server.evaluation.compare import compare, compare_markdown

    if len(args.targets) != 3:
        raise CLIError("usage: motormind eval compare DIR DIR")
    docs = []
    for path in args.targets[1:]:
        f = Path(_existing(path)) / "summary.json"
        if not f.is_file():
            raise CLIError(f"{path} has no summary.json yet: run `motormind eval report {path}`")
        docs.append(json.loads(f.read_text()))
    a, b = args.targets[1:]
    if args.json:
        print(json.dumps(compare(docs[0], docs[1], a, b)))
    else:
        print(compare_markdown(docs[0], docs[1], a, b), end="")
    return 0
