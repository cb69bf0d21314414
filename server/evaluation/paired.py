"""Paired evaluation (`motormind eval --paired`): configurations compared from the same states.

Success rates of a few episodes per task swing by tens of points between identical runs, so two
configurations run side by side differ by chance as much as by design. Here the first
configuration is the baseline: each of its episodes runs whole, with a snapshot per executor
cycle. Every other configuration then forks each baseline episode at its decision points (the
first cycle of every subgoal attempt, or every cycle) and runs on from there; the fork's outcome
is paired with the baseline episode's own outcome from that same state (the baseline simply went
on with its own configuration). The backend's memory, the oracle's error stream included, is
restored with the state, so both arms meet the same scene and the same chances from that point.

With `paired_control` the baseline configuration is forked at the same points too: those forks
continue as the baseline did (paused clock: to the last bit), so any win or loss among them
measures how far a fork falls short of reproducing its origin.

Per decision: win (only the baseline succeeded), loss (only the fork did), or a tie. McNemar's
exact test (`harness.metrics.mcnemar_exact`) on the wins and losses says whether the
configurations differ. The decisions of one episode share its baseline outcome and are not
independent, so the report also gives the test on one decision per episode (its first).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

from harness.metrics import mcnemar_exact, wilson_interval
from server.evaluation.fork_episode import ForkJob, run_fork_job
from server.evaluation.outdir import EvalDir
from server.evaluation.paired_files import PairedFiles
from server.evaluation.progress import Progress
from server.evaluation.spec import EvalSpec

PAIRED_VERSION = 1


def decision_points(blobs: Mapping[int, bytes], where: str) -> list[int]:
    """The cycles to fork a baseline episode at: `attempts` the first cycle of each subgoal attempt,
    `cycles` every cycle that has a snapshot."""
    from sim.episode_snapshot import decode

    if where == "cycles":
        return sorted(blobs)
    return sorted(c for c, b in blobs.items() if decode(b).harness.attempt.first_cycle == c)


def fork_jobs(spec: EvalSpec, baseline: Iterable[Mapping[str, Any]], files: PairedFiles) -> list[ForkJob]:
    """Every fork to run: each other configuration at each decision point of each baseline episode
    that has snapshots (a crashed one has none and is left out, as it has no states to fork)."""
    jobs: list[ForkJob] = []
    for rec in sorted(baseline, key=lambda r: r["key"]):
        blobs = files.snapshots(rec["key"])
        if not blobs:
            continue
        for cycle in decision_points(blobs, spec.decision_points):
            for config in spec.configs[0 if spec.paired_control else 1:]:
                jobs.append(ForkJob(config.name, rec["condition"], rec["task"], rec["suite"], int(rec["seed"]),
                                    cycle=cycle, baseline=rec["key"], origin=str(rec.get("episode_id") or "")))
    return jobs


def run_forks(spec: EvalSpec, out: EvalDir, workers: int, announce: Callable[[str], None] | None,
              live: bool | None) -> None:
    """Run the forks not yet in the folder, in `workers` local processes."""
    from server.evaluation.local import run_local

    files = PairedFiles(out.path)
    base = {r["key"] for r in out.records()}
    jobs = fork_jobs(spec, [r for r in out.records() if r["key"] in base], files)
    done = {r["key"] for r in files.fork_records()}
    todo = [j for j in jobs if j.key not in done]
    if announce:
        announce(f"{len(jobs)} forks at the baseline's decision points ({spec.decision_points}); "
                 f"{len(done & {j.key for j in jobs})} already in the folder, {len(todo)} to run")
    if not todo:
        return
    by_key = {j.key: j for j in todo}
    progress = Progress(len(jobs), live=live)
    progress.seed([r for r in files.fork_records() if r["key"] in {j.key for j in jobs}])

    def on_result(result: dict[str, Any]) -> None:
        record, job = result["record"], by_key[result["record"]["key"]]
        record.update(baseline=job.baseline, cycle=job.cycle, origin=job.origin)  # also on a crash record
        files.append_fork(result)
        progress.update(record)

    payload = {"spec": spec.model_dump(mode="json"), "folder": str(out.path)}
    try:
        run_local(payload, todo, on_result, workers=workers, fn=run_fork_job)
    finally:
        progress.close()


def _counts(pairs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    wins = sum(1 for p in pairs if p["baseline_success"] and not p["fork_success"])
    losses = sum(1 for p in pairs if p["fork_success"] and not p["baseline_success"])
    both = sum(1 for p in pairs if p["baseline_success"] and p["fork_success"])
    n = len(pairs)
    base_ok, fork_ok = both + wins, both + losses
    return {"decisions": n, "baseline_wins": wins, "fork_wins": losses, "both_succeed": both,
            "both_fail": n - wins - losses - both, "baseline_success_rate": round(base_ok / n, 4) if n else None,
            "fork_success_rate": round(fork_ok / n, 4) if n else None,
            "baseline_interval": [round(v, 4) for v in wilson_interval(base_ok, n)],
            "fork_interval": [round(v, 4) for v in wilson_interval(fork_ok, n)],
            "mcnemar_p": round(mcnemar_exact(wins, losses), 6)}


def summarize_pairs(spec: EvalSpec, baseline: Sequence[Mapping[str, Any]],
                    forks: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The pairs and, per other configuration, the per-decision counts with McNemar's exact test,
    overall and on one decision per episode (its first)."""
    base = {r["key"]: r for r in baseline}
    pairs = []
    for f in sorted(forks, key=lambda r: (r["config"], r["baseline"], int(r["cycle"]))):
        b = base.get(f["baseline"])
        if b is None:
            continue
        pairs.append({"config": f["config"], "baseline": f["baseline"], "cycle": int(f["cycle"]),
                      "task": f["task"], "seed": f["seed"], "baseline_success": bool(b["success"]),
                      "fork_success": bool(f["success"]), "fork_failure": f.get("failure"),
                      "fork_taxonomy": f.get("taxonomy"), "fork_episode_id": f.get("episode_id")})
    comparisons = []
    for config in spec.configs[0 if spec.paired_control else 1:]:
        mine = [p for p in pairs if p["config"] == config.name]
        first: dict[str, Mapping[str, Any]] = {}
        for p in mine:
            first.setdefault(p["baseline"], p)
        comparisons.append({"baseline": spec.configs[0].name, "config": config.name, **_counts(mine),
                            "per_episode": _counts(list(first.values()))})
    paired_keys = {p["baseline"] for p in pairs}
    return {"paired_version": PAIRED_VERSION, "baseline": spec.configs[0].name,
            "decision_points": spec.decision_points, "backend_label": spec.backend.label(),
            "oracle": spec.backend.name == "oracle", "baseline_episodes": len(baseline),
            "unforked": sorted(r["key"] for r in baseline if r["key"] not in paired_keys),
            "comparisons": comparisons, "pairs": pairs}


def markdown(summary: Mapping[str, Any]) -> str:
    lines = [f"# Paired evaluation: {summary['baseline']} against each configuration, from the same states", "",
             f"Backend: {summary['backend_label']}."
             + (" The oracle reads simulator state: these figures test the harness, they are not VLM results."
                if summary["oracle"] else ""), "",
             f"Each of the {summary['baseline_episodes']} baseline episodes was forked at its decision points "
             f"({summary['decision_points']}); a decision is a win when only the baseline succeeded from that state, "
             "a loss when only the fork did. McNemar's exact test: the two-sided binomial test of wins against "
             "losses. The decisions of one episode share its baseline outcome; the last columns test one decision "
             "per episode (its first).", "",
             *([f"Not forked (no snapshots: the episode crashed, or its forks have not run): "
                f"{', '.join(summary['unforked'])}.", ""] if summary.get("unforked") else []),
             "| configuration | decisions | baseline wins | fork wins | both succeed | both fail | baseline success "
             "| fork success | McNemar p | episodes | wins | losses | p (one per episode) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in summary["comparisons"]:
        e = c["per_episode"]
        name = f"{c['config']} (control)" if c["config"] == summary["baseline"] else c["config"]
        lines.append(f"| {name} | {c['decisions']} | {c['baseline_wins']} | {c['fork_wins']} | "
                     f"{c['both_succeed']} | {c['both_fail']} | {_pct(c['baseline_success_rate'])} | "
                     f"{_pct(c['fork_success_rate'])} | {c['mcnemar_p']:.4g} | {e['decisions']} | {e['baseline_wins']} | "
                     f"{e['fork_wins']} | {e['mcnemar_p']:.4g} |")
    lines += ["", "## Decisions", "", "| configuration | baseline episode | cycle | baseline | fork | fork failure |",
              "|---|---|---|---|---|---|"]
    for p in summary["pairs"]:
        lines.append(f"| {p['config']} | {p['baseline']} | {p['cycle']} | {_ok(p['baseline_success'])} | "
                     f"{_ok(p['fork_success'])} | {p['fork_taxonomy'] or p['fork_failure'] or ''} |")
    return "\n".join(lines) + "\n"


def _pct(rate: float | None) -> str:
    return "-" if rate is None else f"{100 * rate:.1f}%"


def _ok(success: bool) -> str:
    return "success" if success else "failure"


def build(spec: EvalSpec, out: EvalDir) -> dict[str, Any]:
    """paired.json and paired.md from the folder's baseline records and forks."""
    keys = {j.key for j in spec.baseline().jobs()[0]}
    baseline = [r for r in out.records() if r["key"] in keys]
    summary = summarize_pairs(spec, baseline, PairedFiles(out.path).fork_records())
    out.write_json("paired.json", summary)
    (out.path / "paired.md").write_text(markdown(summary))
    return summary
