"""The `motormind` CLI: task listing, run output contract, and one-line errors for bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from server.cli import main
from sim.tasks import TASKS


def test_tasks_json_lists_every_task(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tasks", "--json"]) == 0
    tasks = json.loads(capsys.readouterr().out)
    assert {t["id"] for t in tasks} == set(TASKS)
    assert all(t["instruction"] for t in tasks)


def test_tasks_plain_lists_ids(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tasks"]) == 0
    out = capsys.readouterr().out
    assert all(task_id in out for task_id in TASKS)


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["run", "make_coffee"], "unknown task 'make_coffee'"),
        (["run", "put_ketchup_in_basket", "--seed", "banana"], "invalid int value"),
        (["run", "put_ketchup_in_basket", "--seed", "-3"], "non-negative"),
        (["run", "put_ketchup_in_basket", "--backend", "gpt"], "invalid choice"),
        (["run", "put_ketchup_in_basket", "--ablate", "no-brain"], "invalid choice"),
        (["run", "put_ketchup_in_basket", "--frobnicate"], "unrecognized arguments"),
        (["tasks", "--suite", "nope"], "unknown suite"),
        ([], "required"),
    ],
)
def test_bad_input_is_one_line_and_nonzero(argv: list[str], fragment: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) != 0
    err = capsys.readouterr().err.strip()
    assert fragment in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_installed_console_script_reports_bad_task_without_traceback() -> None:
    proc = subprocess.run([sys.executable, "-m", "server.cli", "run", "nope"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and "unknown task 'nope'" in proc.stderr


def test_run_prints_progress_per_cycle_and_a_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "put_cream_cheese_in_bowl", "--seed", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    cycle_lines = [line for line in out if line.startswith("cycle ")]
    assert len(cycle_lines) >= 3
    assert out[-1].startswith("SUCCESS") and "ORACLE" in out[-1]
