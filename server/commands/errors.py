"""The command line's one error: bad input, printed as one line with exit code 2."""

from __future__ import annotations

import argparse


class CLIError(Exception):
    """Bad input at the command line: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser that raises `CLIError` instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise CLIError(f"{self.prog}: {message}")
