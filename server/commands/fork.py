"""`motormind fork EPISODE_ID --at CYCLE`: a new episode from a stored episode's cycle snapshot.

The fork runs here, in a worker process of its own, and is stored like a service job's episode
(events, keyframes, snapshots: it can be replayed in the dashboard and forked again). Unset
options are the origin's. `--backend replay` without `--replay-from` replays the origin's own
answers from the snapshot on, and then the command also says whether the fork reproduced the
origin (`harness.reproduction`; `--compare` says it for any fork).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any

from pydantic import ValidationError

from harness.config import ABLATIONS
from server.commands.errors import CLIError
from server.commands.run import add_backend_arguments, backend_spec

BACKEND_OPTIONS = ("base_url", "model", "oracle_noise", "oracle_latency_ms", "replay_from", "record")


def register(sub: Any) -> None:
    p = sub.add_parser("fork", help="start a new episode from a stored episode's cycle snapshot",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("episode", metavar="EPISODE_ID", help="a stored episode (GET /episodes, the dashboard's replay)")
    p.add_argument("--at", type=int, required=True, metavar="CYCLE",
                   help="the executor cycle (1-based) to start at: it runs again, from the state before it")
    add_backend_arguments(p)
    p.set_defaults(backend=None, oracle_mode=None)
    h = p.add_argument_group("harness")
    h.add_argument("--ablate", action="append", default=None, choices=ABLATIONS, metavar="NAME",
                   help=f"the fork's ablations (repeatable; default the origin's): {', '.join(ABLATIONS)}")
    h.add_argument("--no-ablations", action="store_true", help="the full harness, whatever the origin's ablations")
    h.add_argument("--schedule", choices=("concurrent", "sync"), default=None, help="default: the origin's")
    h.add_argument("--prompt", default=None, metavar="TEXT",
                   help="a new instruction from the fork point on (an operator's prompt change at once)")
    o = p.add_argument_group("output")
    o.add_argument("--compare", action="store_true", help="say whether the fork reproduced the origin")
    o.add_argument("--json", action="store_true", help="print one JSON summary object as the last line")
    o.add_argument("--quiet", action="store_true", help="no per-cycle lines")
    o.add_argument("--data-dir", help="data directory (default ./.motormind)")
    o.add_argument("--db", help="database URL (default: SQLite in the data directory)")
    p.set_defaults(handler=cmd_fork)


def _backend(args: argparse.Namespace) -> Any:
    """The fork's BackendSpec, or None for the origin's."""
    from server.backend_spec import BackendSpec

    if args.backend is None:
        given = [o for o in BACKEND_OPTIONS if getattr(args, o, None)] + (["oracle_mode"] if args.oracle_mode else [])
        if given:
            raise CLIError(f"--{given[0].replace('_', '-')} needs --backend (the fork's backend is otherwise the origin's)")
        return None
    if args.backend == "replay" and not args.replay_from:
        return BackendSpec(name="replay")  # the origin's own answers
    args.oracle_mode = args.oracle_mode or "perception"
    return backend_spec(args)


def _body(args: argparse.Namespace) -> Any:
    from server.schemas import ForkIn

    if args.at < 1:
        raise CLIError(f"--at {args.at}: executor cycles are numbered from 1")
    if args.ablate is not None and args.no_ablations:
        raise CLIError("give --ablate or --no-ablations, not both")
    ablations = [] if args.no_ablations else args.ablate
    try:
        return ForkIn(cycle=args.at, backend=_backend(args), ablations=ablations, schedule=args.schedule,
                      instruction=args.prompt)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise CLIError(f"{where + ': ' if where else ''}{first['msg'].removeprefix('Value error, ')}") from None


def cmd_fork(args: argparse.Namespace) -> int:
    from server import fork
    from server.commands.serve import cli_store, settings_from
    from server.errors import Conflict, NotFound
    from server.runner.fork_data import replays_origin, worker_fork
    from server.runner.pool import episode_worker_spec
    from server.runner.single import run_one
    from server.service import BadField

    body = _body(args)
    settings = settings_from(args)
    with cli_store(settings) as store:
        try:
            plan = fork.plan(store, args.episode, body)
            job = fork.create_job(store, plan, running_pid=os.getpid())
            row = store.list_episodes(job=job.id)[0]
            spec = episode_worker_spec(row, plan.spec, str(settings.data_dir.resolve()))
            spec["fork"] = worker_fork(store, spec["fork"], spec["backend"])
        except (NotFound, Conflict, BadField) as err:
            raise CLIError(str(err)) from None
        out = sys.stderr if args.json else sys.stdout
        print(f"fork of {args.episode} at cycle {args.at}: episode {row.id} (job {job.id}), {plan.task} seed "
              f"{plan.seed}, backend {plan.spec['backend'].get('name')}, ablations "
              f"{','.join(plan.spec['ablations']) or 'none'}", file=out, flush=True)
        summary = run_one(store, row.id, job.id, spec, None if args.quiet else _progress(out))
        ended = store.get_episode(row.id)
        assert ended is not None
        result: dict[str, Any] = {"episode_id": row.id, "job_id": job.id, "forked_from": args.episode,
                                  "cycle": args.at, "status": ended.status, "success": ended.success,
                                  "failure": ended.failure, "failure_detail": ended.failure_detail}
        if summary is not None:
            result.update({k: summary.get(k) for k in ("cycles", "vlm_calls", "wall_time_s", "predicate", "oracle")})
        if args.compare or replays_origin(plan.spec["backend"]):
            result["reproduction"] = _reproduction(store, args.episode, args.at, row.id)
    if args.json:
        print(json.dumps(result))
        return 0
    verdict = "SUCCESS" if result["success"] else f"FAILURE ({result['failure']}: {result['failure_detail']})"
    print(f"{verdict}: fork {row.id} of {args.episode} at cycle {args.at} ({result['status']})", file=out)
    if "reproduction" in result:
        print(result["reproduction"]["line"], file=out)
    return 0


def _progress(out: Any) -> Any:
    def show(record: dict[str, Any]) -> None:
        payload = record.get("payload") or {}
        if record.get("kind") == "proposal":
            proposal = payload.get("proposal") or {}
            print(f"cycle {payload.get('cycle')}: {proposal.get('assessment', '')}", file=out, flush=True)
        elif record.get("kind") == "verdict":
            print(f"verdict ({payload.get('scope')}): {'ok' if payload.get('success') else 'failed'} - "
                  f"{payload.get('reason', '')}", file=out, flush=True)

    return show


def _reproduction(store: Any, origin: str, cycle: int, fork_id: str) -> dict[str, Any]:
    from harness.reproduction import compare
    from server.runner.fork_data import SKIPPED_KINDS

    seq = store.snapshot_seq(origin, cycle)
    r = compare(store.all_events(origin, skip_kinds=SKIPPED_KINDS), seq, store.all_events(fork_id, SKIPPED_KINDS))
    return {"reproduced": r.reproduced, "compared": r.compared, "first_difference": r.first_difference,
            "max_deviation": r.max_deviation, "line": r.line()}
