"""The `motormind` command line: builds the parser from the command modules and dispatches.

Each module in `COMMANDS` registers its own subparser and handler (`register(sub)`, which sets
`handler`); command modules import `server.commands.errors`, never this module.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from harness.errors import HarnessError
from server.commands import calibrate, diagnose, evaluate, export, fork, hw, run, serve, tasks
from server.commands.errors import CLIError, Parser

COMMANDS = (tasks, run, fork, evaluate, calibrate, hw, diagnose, export, serve)
"""The command modules, in the order `motormind --help` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="motormind", description="MotorMind: a VLM harness for zero-shot robot-arm control.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.handler(args))
    except (CLIError, HarnessError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
