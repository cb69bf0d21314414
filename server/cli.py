"""The `motormind` command line: list tasks, run one episode headless."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from harness.errors import HarnessError


class CLIError(Exception):
    """Bad input at the command line: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise CLIError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="motormind", description="MotorMind: a VLM harness for zero-shot robot-arm control.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    tasks = sub.add_parser("tasks", help="list the registered simulation tasks")
    tasks.add_argument("--json", action="store_true", help="print a JSON list of task objects")
    tasks.add_argument("--suite", help="only tasks of this suite")

    from server.commands.run import add_run_arguments

    run = sub.add_parser("run", help="run one episode headless and print a summary")
    add_run_arguments(run)

    from server.commands.serve import add_serve_commands

    add_serve_commands(sub)
    return parser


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


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        if args.command == "tasks":
            return cmd_tasks(args)
        handler = getattr(args, "handler", None)
        if handler is not None:
            return int(handler(args))
        from server.commands.run import cmd_run

        return cmd_run(args)
    except CLIError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except (HarnessError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
