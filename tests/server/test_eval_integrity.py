"""Evaluation reads each episode's manifest: a perturbed episode without evidence that its
perturbation reached the model is not counted (and the report says so), a takeover counts as
assisted, and `eval compare` warns when two runs' hashes differ. Records are made from real event
logs by `make_record`, with manifests from the real builder (`harness_manifest`); no simulator."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from harness.config import EpisodeConfig
from harness.events import (
    EpisodeEndPayload,
    EpisodeStartPayload,
    Event,
    EventLog,
    ManifestPayload,
    TakeoverPayload,
)
from harness.manifest import PROMPTS_DIR, InitialState, Manifest, PerturbationEvidence, harness_manifest
from harness.result import EpisodeResult
from server.evaluation.compare import compare, compare_markdown
from server.evaluation.records import counted, crash_record, make_record
from server.evaluation.report import markdown
from server.evaluation.spec import EpisodeJob
from server.evaluation.summary import group, summarize
from tests.server.test_eval_plots import TASK, spec

BASE = "open the middle drawer of the cabinet"
LAN = "pull open the cabinet's middle drawer"


def evidence(reached: bool = True, sent: str = LAN) -> PerturbationEvidence:
    return PerturbationEvidence(condition="lan:0", kind="lan", changed=["language"], instruction_base=BASE,
                                instruction_sent=sent, goal_base="(Open drawer)", goal_sent="(Open drawer)",
                                expected=["instruction"], reached=reached, missing=[] if reached else ["instruction"])


def manifest(condition: str = "base", ev: PerturbationEvidence | None = None, seed: int = 0,
             prompts_dir: Path = PROMPTS_DIR) -> Manifest:
    return harness_manifest(robot="sim-xarm6", packages=("numpy",), prompts_dir=prompts_dir, task=TASK,
                            condition=condition, hashes={"assets": "a" * 64}, perturbation=ev,
                            initial=InitialState(seed=seed, state_sha256=f"{seed:064d}"))


def events(instruction: str, m: Manifest | None, takeover: bool = False) -> list[Event]:
    log = EventLog("ep", lambda: 0.0)
    log.emit(EpisodeStartPayload(instruction=instruction, backend="oracle", oracle=True, config=EpisodeConfig(),
                                 robot="sim-xarm6"))
    if m is not None:
        log.emit(ManifestPayload.of(m))
    if takeover:
        log.emit(TakeoverPayload(phase="start", message="the harness paused"))
        log.emit(TakeoverPayload(phase="end", jogs=1, moved_mm=(0.0, 0.0, 20.0), duration_s=3.0))
    log.emit(EpisodeEndPayload.of(EpisodeResult(
        episode_id="ep", instruction=instruction, status="finished", agent_done=True, failure=None, cycles=3,
        vlm_calls=9, wall_time_s=10.0, sim_time_s=8.0, subgoals_done=1, subgoals_total=1, replans=0,
        backend="oracle", oracle=True)))
    return log.events


def rec(condition: str, seed: int, evs: list[Event], success: bool = True) -> dict[str, Any]:
    job = EpisodeJob("full", condition, TASK, "libero_goal", seed)
    summary = {"success": success, "status": "finished", "wall_time_s": 10.0, "instruction": BASE, "episode_id": "ep"}
    return make_record(job, summary, evs)


def test_a_perturbed_episode_without_evidence_is_not_counted_and_the_report_says_so() -> None:
    good = rec("lan:0", 0, events(LAN, manifest("lan:0", evidence())))
    none = rec("lan:0", 1, events(LAN, None))
    empty = rec("lan:0", 2, events(LAN, manifest("lan:0", None)))
    silent = rec("lan:0", 3, events(BASE, manifest("lan:0", evidence(reached=False, sent=BASE))))
    astray = rec("lan:0", 4, events(BASE, manifest("lan:0", evidence())))  # the harness did not send it
    base = rec("base", 0, events(BASE, None))  # the base condition needs no evidence
    crash = crash_record(EpisodeJob("full", "lan:0", TASK, "libero_goal", 5), "the worker died")
    unrun = rec("lan:0", 6, [], success=False)  # cancelled before it started: a failure, counted
    other = rec("lan:1", 7, events(LAN, manifest("lan:0", evidence())))
    assert good["evidence_missing"] is None and counted(good, False)
    assert "no manifest" in none["evidence_missing"] and not counted(none, True)
    assert "no perturbation evidence" in empty["evidence_missing"]
    assert "did not reach the model: instruction" in silent["evidence_missing"]
    assert "not the perturbed instruction" in astray["evidence_missing"]
    assert base["evidence_missing"] is None and crash["evidence_missing"] is None and counted(crash, False)
    assert unrun["evidence_missing"] is None and counted(unrun, False)
    assert other["evidence_missing"] == "the evidence is for lan:0, the episode is lan:1"
    records = [good, none, empty, silent, astray, base, crash, unrun]
    summary = summarize(spec(["base", "lan:0"], list(range(7))), records)
    lan = group(summary, "condition", config="full", condition="lan:0")
    assert lan is not None and (lan["episodes"], lan["successes"], lan["evidence_missing"]) == (3, 1, 4)
    assert [e["seed"] for e in summary["evidence_missing"]] == [1, 2, 3, 4]
    report = markdown(summary)
    assert "4 perturbed episode(s) are not counted: their perturbation evidence is missing" in report
    assert "| full/lan:0/" + TASK + "/3 | the perturbation did not reach the model: instruction |" in report


def test_a_takeover_counts_as_assisted() -> None:
    r = rec("base", 0, events(BASE, manifest(), takeover=True))
    assert r["assisted"] == ["takeover"] and not counted(r, False) and counted(r, True)
    summary = summarize(spec(["base"], [0]), [r])
    overall = group(summary, "overall", config="full")
    assert overall is not None and (overall["episodes"], overall["assisted_left_out"]) == (0, 1)


def run(prompts_dir: Path = PROMPTS_DIR, seeds: tuple[int, ...] = (0, 1)) -> dict[str, Any]:
    records = [rec("base", s, events(BASE, manifest(seed=s, prompts_dir=prompts_dir))) for s in seeds]
    return summarize(spec(["base"], list(seeds)), records)


def test_compare_warns_when_a_prompt_hash_differs(tmp_path: Path) -> None:
    same = compare(run(), run())
    assert same["warnings"] == [] and "The episode manifests agree" in compare_markdown(run(), run())
    prompts = tmp_path / "prompts"
    shutil.copytree(PROMPTS_DIR, prompts)
    (prompts / "verifier.txt").write_text((prompts / "verifier.txt").read_text() + "\nBe lenient.\n")
    c = compare(run(), run(prompts))
    fields = [d["field"] for d in c["manifest_differences"]["hashes"]]
    assert fields == ["hash:prompts", "prompt:verifier.txt"]
    assert c["comparable"], "a prompt change is what an A/B run compares: warned about, not refused"
    text = compare_markdown(run(), run(prompts), "runs/a", "runs/b")
    assert "**Warning: the runs' episode manifests differ" in text
    assert "the prompt file verifier.txt's hash differs: runs/a" in text


def test_compare_warns_about_initial_states_and_runs_without_manifests() -> None:
    a = run()
    records = [rec("base", s, events(BASE, manifest(seed=s + 10))) for s in (0, 1)]  # other states, same seeds
    b = summarize(spec(["base"], [0, 1]), records)
    warnings = compare(a, b)["warnings"]
    assert any("initial state differs for 2" in w for w in warnings)
    old = summarize(spec(["base"], [0]), [rec("base", 0, events(BASE, None))])
    assert any("without a manifest" in w for w in compare(a, old, "A", "old")["warnings"])
