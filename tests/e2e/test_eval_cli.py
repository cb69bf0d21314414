"""`motormind eval` end to end: real oracle episodes in worker processes, every file it writes,
its numbers checked against the episode records, resume, crashes and clear errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from harness.metrics import time_score, wilson_interval
from server.evaluation.outdir import EvalDir
from server.evaluation.spec import stem_of

TASKS = ["turn_on_the_stove"]  # libero_goal's shortest task, under base and lan: two episodes


def motormind(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "server.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("eval") / "goal"
    p = motormind("eval", *TASKS, "--condition", "base,lan", "--seeds", "0", "--backend", "oracle", "--out", str(out),
                  "--quiet", "--workers", "2")
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stderr.count("\n[") + p.stderr.startswith("[") >= 2, p.stderr  # one progress line per episode
    return out


def records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def test_every_file_is_written(run_dir: Path) -> None:
    for name in ("spec.json", "episodes.jsonl", "episodes.csv", "summary.json", "report.md",
                 "plots/success_by_condition.png", "plots/success_vs_time.png", "plots/failure_flow.png"):
        assert (run_dir / name).is_file() and (run_dir / name).stat().st_size > 0, name
    rs = records(run_dir)
    assert len(rs) == 2 and {r["condition"] for r in rs} == {"base", "lan"}
    for r in rs:
        events = EvalDir(run_dir).events(stem_of(r["key"]))
        assert events and events[-1].kind == "episode_end", r["key"]
        assert not any(e.kind == "scene_poses" for e in events)
        assert r["vlm_calls"] == sum(1 for e in events if e.kind == "vlm_call")
        if r["condition"] == "lan":
            assert r["perturbation"]["kind"] == "lan"


def test_summary_numbers_agree_with_the_records(run_dir: Path) -> None:
    rs = records(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["oracle"] and "ORACLE" in summary["backend_label"] and summary["complete"]
    for condition in ("base", "lan"):
        mine = [r for r in rs if r["condition"] == condition]
        g = next(g for g in summary["groups"] if g["level"] == "condition" and g["condition"] == condition)
        ok = sum(r["success"] for r in mine)
        wall = sum(r["wall_time_s"] for r in mine) / len(mine)
        assert (g["episodes"], g["successes"]) == (len(mine), ok)
        assert g["interval"] == pytest.approx(list(wilson_interval(ok, len(mine))), abs=1e-6)
        assert g["mean_wall_s"] == pytest.approx(wall, abs=1e-3)
        assert g["time_score"] == pytest.approx(time_score(100.0 * ok / len(mine), wall), abs=1e-2)
        assert g["outcomes"]["failed"] == len(mine) - ok
    with (run_dir / "episodes.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["key"] for r in rows) == sorted(r["key"] for r in rs)
    assert sum(r["success"] == "True" for r in rows) == sum(r["success"] for r in rs)
    report = (run_dir / "report.md").read_text()
    assert "not VLM results" in report and "Semantic" in report and "| full |" in report


def test_report_rebuilds_the_same_summary_and_resume_runs_only_what_is_missing(run_dir: Path, tmp_path: Path) -> None:
    before = json.loads((run_dir / "summary.json").read_text())
    (run_dir / "summary.json").unlink()
    p = motormind("eval", "report", str(run_dir), "--rediagnose")
    assert p.returncode == 0, p.stderr
    assert json.loads((run_dir / "summary.json").read_text())["groups"] == before["groups"]
    # an interrupted run: one record and a torn line
    partial = tmp_path / "partial"
    partial.mkdir()
    for name in ("spec.json",):
        (partial / name).write_text((run_dir / name).read_text())
    (partial / "events").mkdir()
    lines = (run_dir / "episodes.jsonl").read_text().splitlines()
    (partial / "episodes.jsonl").write_text(lines[0] + "\n" + lines[1][:40])
    kept = {json.loads(lines[0])["key"]}
    p = motormind("eval", *TASKS, "--condition", "base,lan", "--seeds", "0", "--out", str(partial), "--quiet")
    assert p.returncode == 2 and "--resume" in p.stderr  # a folder with episodes is never overwritten
    p = motormind("eval", "--resume", "--out", str(partial), "--quiet", "--json")
    assert p.returncode == 0, p.stderr[-3000:]
    assert "1 already in" in p.stderr and "1 to run" in p.stderr
    rs = {r["key"]: r for r in EvalDir(partial).records()}
    assert len(rs) == 2 and kept <= set(rs)
    assert json.loads(p.stdout.splitlines()[-1])["episodes"] == 2


def test_compare_two_runs(run_dir: Path) -> None:
    p = motormind("eval", "compare", str(run_dir), str(run_dir))
    assert p.returncode == 0, p.stderr
    assert "+0.0" in p.stdout


def test_a_crashing_episode_is_a_failure_in_the_denominator(tmp_path: Path) -> None:
    out = tmp_path / "crash"
    p = motormind("eval", "turn_on_the_stove", "--backend", "replay", "--replay-from", str(tmp_path / "missing.jsonl"),
                  "--out", str(out), "--quiet", "--workers", "1")
    assert p.returncode == 0, p.stderr[-2000:]
    (r,) = records(out)
    assert r["success"] is False and r["crashed"] and r["failure"] == "worker_error" and r["taxonomy"] == "crash"
    assert "missing.jsonl" in r["failure_detail"]
    g = next(g for g in json.loads((out / "summary.json").read_text())["groups"] if g["level"] == "overall")
    assert (g["episodes"], g["successes"], g["crashed"]) == (1, 0, 1)


@pytest.mark.parametrize("args, message", [
    (["libero_nowhere", "--out", "X"], "unknown task or suite"),
    (["libero_goal", "--condition", "rain", "--out", "X"], "unknown condition"),
    (["libero_goal", "--seeds", "5-2", "--out", "X"], "runs backwards"),
    (["libero_goal"], "--out DIR is required"),
    (["libero_goal", "--configs", "full,no-brain", "--out", "X"], "presets"),
    (["libero_goal", "--configs", "full", "--ablate", "no-monitor", "--out", "X"], "not both"),
    (["report", "/nonexistent"], "no spec.json"),
    (["put_ketchup_in_basket", "--condition", "lan", "--out", "X"], "no episode to run"),
])
def test_bad_input_is_a_clear_error(args: list[str], message: str, tmp_path: Path) -> None:
    args = [str(tmp_path / a) if a == "X" else a for a in args]
    p = motormind("eval", *args)
    assert p.returncode == 2, p.stdout + p.stderr
    assert message in p.stderr and "Traceback" not in p.stderr
