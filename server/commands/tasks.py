"""`motormind tasks`: list the registered simulation tasks."""

from __future__ import annotations

import argparse
import json
from typing import Any

from server.commands.errors import CLIError


def register(sub: Any) -> None:
    tasks = sub.add_parser("tasks", help="list the registered simulation tasks")
    tasks.add_argument("--json", action="store_true", help="print a JSON list of task objects")
    tasks.add_argument("--suite", help="only tasks of this suite")
    tasks.set_defaults(handler=cmd_tasks)
    from server.commands import tasks_bddl

    tasks_bddl.register(tasks.add_subparsers(dest="tasks_command", metavar="{import-bddl}"))


def cmd_tasks(args: argparse.Namespace) -> int:
    from sim.tasks import list_tasks, suites

    if args.suite and args.suite not in suites():
        raise CLIError(f"unknown suite {args.suite!r}; suites: {', '.join(suites())}")
    tasks = list_tasks(args.suite)
    if args.json:
        print(json.dumps([t.describe() for t in tasks]))
        return 0
    width = max(len(t.id) for t in tasks)
    for t in tasks:
        print(f"{t.id:<{width}}  [{t.suite}]  {t.instruction}")
    return 0
