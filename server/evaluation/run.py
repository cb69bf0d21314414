"""Run an evaluation into its folder, and (re)build its summary, tables and plots from the files."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from server.evaluation.outdir import EvalDir
from server.evaluation.progress import Progress
from server.evaluation.report import markdown
from server.evaluation.spec import EvalSpec, stem_of
from server.evaluation.summary import summarize


def evaluate(spec: EvalSpec, out: EvalDir, *, resume: bool = False, workers: int = 2, ray: str | None = None,
             progress: Progress | None = None, announce: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every episode of `spec` not yet in `out` (all of them unless `resume`), then build the
    files. Returns the summary. A paired specification runs its baseline configuration with a
    snapshot per cycle, then the other configurations as forks of it (`server.evaluation.paired`)."""
    if spec.paired and ray:
        raise ValueError("a paired evaluation runs in local workers (--workers), not on Ray")
    jobs, skipped = (spec.baseline() if spec.paired else spec).jobs()
    out.start(spec, skipped, resume)
    by_key = {j.key: j for j in jobs}
    have = [r for r in out.records() if r["key"] in by_key]
    done = {r["key"] for r in have}
    todo = [j for j in jobs if j.key not in done]
    if announce:
        announce(f"{len(jobs)} episodes ({len(done)} already in {out.path}, {len(todo)} to run, "
                 f"{len(skipped)} condition-task pairs skipped) with {spec.backend.label()}"
                 + (f" on Ray ({ray})" if ray else f" in {workers} local worker(s)"))
    progress = progress or Progress(len(jobs))
    progress.seed(have)

    def on_result(result: dict[str, Any]) -> None:
        if spec.paired:  # the baseline's snapshots, before its record says it is done
            from server.evaluation.paired_files import PairedFiles

            PairedFiles(out.path).write_snapshots(result["record"]["key"], result.get("snapshots") or [])
        out.append(result, by_key[result["record"]["key"]])
        progress.update(result["record"])

    spec_json = spec.model_dump(mode="json")
    try:
        if todo and ray:
            from server.evaluation.ray_pool import run_ray

            run_ray(spec_json, todo, on_result, address=ray, workers=workers)
        elif todo:
            from server.evaluation.episode import run_job, run_job_with_snapshots
            from server.evaluation.local import run_local

            run_local(spec_json, todo, on_result, workers=workers, fn=run_job_with_snapshots if spec.paired else run_job)
    finally:
        progress.close()
    if spec.paired:
        from server.evaluation.paired import run_forks

        run_forks(spec, out, workers, announce, progress.live)
    return build(out)


def rediagnosed(out: EvalDir, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records with their taxonomy recomputed from the stored event logs (so a report made
    after a change of the rules uses the current rules); records without a log keep theirs."""
    from harness.taxonomy import diagnose

    fresh = []
    for r in records:
        events = out.events(stem_of(r["key"]))
        if events:
            d = diagnose(events, r["success"])
            r = {**r, "taxonomy": d.category, "outcome": d.outcome, "verifier_disagrees": d.verifier_disagrees,
                 "marks": [{"category": m.category, "seq": m.seq, "detail": m.detail[:300], "recovered": m.recovered}
                           for m in d.marks]}
        fresh.append(r)
    return fresh


def build(out: EvalDir, rediagnose: bool = False) -> dict[str, Any]:
    """summary.json, episodes.csv, report.md and the plots, from the folder's files (a paired
    evaluation's of its baseline, and paired.json and paired.md)."""
    paired = out.load_spec()
    spec = paired.baseline() if paired.paired else paired
    jobs, _ = spec.jobs()
    keys = {j.key for j in jobs}
    records = [r for r in out.records() if r["key"] in keys]
    if rediagnose:
        records = rediagnosed(out, records)
    summary = summarize(spec, records, out.skipped(), expected=len(jobs))
    out.write_json("summary.json", summary)
    out.write_csv(records, spec.include_assisted)
    (out.path / "report.md").write_text(markdown(summary))
    from server.evaluation.plots import write_plots

    write_plots(summary, records, out.path / "plots")
    if paired.paired:
        from server.evaluation.paired import build as build_paired

        summary["paired"] = build_paired(paired, out)
    return summary
