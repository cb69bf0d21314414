"""`motormind eval --paired`: the baseline runs whole with a snapshot per cycle, the other
configuration forks it at each subgoal attempt's first cycle, and each fork's outcome is paired
with the baseline's (per-decision win/loss, McNemar's exact test)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harness.metrics import mcnemar_exact
from server.cli import main as cli_main
from server.evaluation.outdir import EvalDir
from server.evaluation.paired import decision_points, summarize_pairs
from server.evaluation.paired_files import PairedFiles
from server.evaluation.spec import Configuration, EvalSpec
from sim.episode_snapshot import decode


def test_a_paired_evaluation_of_one_episode_forks_it_at_its_attempts(tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "paired"
    assert cli_main(["eval", "put_ketchup_in_basket", "--configs", "full,no-verifier", "--paired", "--seeds", "0",
                     "--backend", "oracle", "--oracle-noise", "premature_done=0.1", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "paired no-verifier vs full:" in printed and "McNemar exact p =" in printed
    folder, files = EvalDir(out), PairedFiles(out)
    [baseline] = folder.records()
    assert baseline["config"] == "full"  # only the baseline ran whole
    blobs = files.snapshots(baseline["key"])
    assert sorted(blobs) == list(range(1, baseline["cycles"] + 1))
    starts = decision_points(blobs, "attempts")
    assert starts[0] == 1 and all(decode(blobs[c]).harness.attempt.first_cycle == c for c in starts)
    assert decision_points(blobs, "cycles") == sorted(blobs)
    forks = sorted(files.fork_records(), key=lambda r: r["cycle"])
    assert [f["cycle"] for f in forks] == starts and {f["config"] for f in forks} == {"no-verifier"}
    assert all(f["baseline"] == baseline["key"] and f["origin"] == baseline["episode_id"] for f in forks)
    assert all((out / "events" / f"{f['key'].replace('/', '__')}.jsonl.gz").exists() for f in forks)
    doc = json.loads((out / "paired.json").read_text())
    [c] = doc["comparisons"]
    assert c["decisions"] == len(starts) and c["config"] == "no-verifier" and c["baseline"] == "full"
    assert c["mcnemar_p"] == round(mcnemar_exact(c["baseline_wins"], c["fork_wins"]), 6)
    assert c["per_episode"]["decisions"] == 1
    assert [(p["cycle"], p["fork_success"]) for p in doc["pairs"]] == [(f["cycle"], f["success"]) for f in forks]
    assert "not VLM results" in (out / "paired.md").read_text()
    assert cli_main(["eval", "report", str(out)]) == 0  # the files are rebuilt from the folder alone
    assert json.loads((out / "paired.json").read_text())["comparisons"] == doc["comparisons"]


def _record(key: str, success: bool, **extra: object) -> dict[str, object]:
    config, condition, task, seed = key.split("@")[0].split("/")
    return {"key": key, "config": config, "condition": condition, "task": task, "seed": int(seed),
            "suite": "pick_place", "success": success, **extra}


def test_pairs_are_counted_per_decision_and_per_episode() -> None:
    spec = EvalSpec(targets=["put_ketchup_in_basket"], seeds=[0, 1, 2], paired=True,
                    configs=[Configuration.preset("full"), Configuration.preset("no-verifier")])
    base = [_record("full/base/t/0", True), _record("full/base/t/1", True), _record("full/base/t/2", False)]
    forks = [_record(f"no-verifier/base/t/{s}@{c}", ok, baseline=f"full/base/t/{s}", cycle=c)
             for s, c, ok in ((0, 1, False), (0, 4, False), (1, 1, True), (1, 3, False), (2, 1, True),
                              (2, 5, False))]
    [c] = summarize_pairs(spec, base, forks)["comparisons"]
    # seed 0: two wins for full; seed 1: a tie then a win; seed 2: a loss then a tie (both failed)
    assert (c["decisions"], c["baseline_wins"], c["fork_wins"], c["both_succeed"], c["both_fail"]) == (6, 3, 1, 1, 1)
    assert c["mcnemar_p"] == round(mcnemar_exact(3, 1), 6) == 0.625
    e = c["per_episode"]  # the first decision of each episode: seeds 0 (win), 1 (tie), 2 (loss)
    assert (e["decisions"], e["baseline_wins"], e["fork_wins"]) == (3, 1, 1) and e["mcnemar_p"] == 1.0


def test_a_paired_specification_needs_two_configurations_and_the_command_line(tmp_path: Path,
                                                                              capsys: pytest.CaptureFixture[str]) -> None:
    from tests.server.live import in_process

    assert cli_main(["eval", "put_ketchup_in_basket", "--paired", "--out", str(tmp_path / "x")]) == 2
    assert "needs a baseline and at least one other configuration" in capsys.readouterr().err
    assert cli_main(["eval", "put_ketchup_in_basket", "--paired-control", "--out", str(tmp_path / "x")]) == 2
    assert "--paired-control goes with --paired" in capsys.readouterr().err
    with pytest.raises(ValueError, match="no-planner changes how the plan is made"):
        EvalSpec(targets=["put_ketchup_in_basket"], paired=True,
                 configs=[Configuration.preset("full"), Configuration.preset("no-planner")])
    with in_process(tmp_path / "svc") as client:
        r = client.post("/evaluations", json={"targets": ["put_ketchup_in_basket"], "paired": True,
                                              "configs": [{"name": "full"}, {"ablations": ["no-verifier"]}]})
    assert r.status_code == 422 and "motormind eval --paired" in r.text
