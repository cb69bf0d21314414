"""One evaluated episode as a flat record: its outcome, cost per role and diagnosis, from the
episode's summary and event log. The CLI (from a finished worker) and the service (from the
store) build records with the same function, so their summaries agree.

A record is left out of the success figures (`left_out`) when its perturbation evidence is
missing (`evidence_missing`, see `server.evaluation.integrity`: never counted) or when an operator
assisted it (a prompt change, stop, takeover or marked outcome: counted only when the
specification includes assisted episodes). An episode that crashed or never started is never left
out for its evidence: it is a failure in the denominator."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from harness.event_payloads import PromptChangePayload, VLMCallPayload
from harness.events import Event
from server.evaluation.integrity import evidence_missing, manifest_fields
from server.evaluation.spec import EpisodeJob

KEPT_OUT_KINDS = frozenset({"scene_poses", "frame", "scene_description"})
"""Event kinds an evaluation does not keep on disk (the 3D mirror's stream); the rest is enough
to recompute every figure and the taxonomy."""
CSV_FIELDS = ("key", "config", "condition", "suite", "task", "seed", "success", "counted", "status", "failure",
              "taxonomy", "outcome", "verifier_disagrees", "assisted", "evidence_missing", "reached", "wall_time_s",
              "sim_time_s",
              "cycles", "vlm_calls", "replans", "prompt_tokens", "completion_tokens", "episode_id", "instruction",
              "failure_detail")


def role_costs(events: Sequence[Event]) -> dict[str, dict[str, float]]:
    """Per role: calls, failed calls, total latency (s), prompt and completion tokens."""
    out: dict[str, dict[str, float]] = {}
    for e in events:
        p = e.payload
        if not isinstance(p, VLMCallPayload):
            continue
        r = out.setdefault(p.role, {"calls": 0, "failed": 0, "latency_s": 0.0, "prompt_tokens": 0,
                                    "completion_tokens": 0})
        r["calls"] += 1
        r["failed"] += 0 if p.ok else 1
        r["latency_s"] = round(r["latency_s"] + (p.latency_s or 0.0), 6)
        r["prompt_tokens"] += p.prompt_tokens or 0
        r["completion_tokens"] += p.completion_tokens or 0
    return out


def reached(summary: Mapping[str, Any]) -> bool | None:
    """Whether the task's online event happened (an intervention fired; a target was grasped off
    the belt); None for a task without one. Episodes that end before it stay in the denominator."""
    interventions = summary.get("interventions") or {}
    if interventions.get("interventions"):
        return bool(interventions.get("triggered"))
    conveyor = summary.get("conveyor")
    if conveyor:
        return any(v.get("handed_at_s") is not None for v in conveyor.get("riders", {}).values())
    return None


def make_record(job: EpisodeJob, summary: Mapping[str, Any], events: Sequence[Event], *,
                operator_outcome: bool = False) -> dict[str, Any]:
    """The record of a finished episode. `operator_outcome`: an operator marked its outcome."""
    from harness.taxonomy import diagnose

    success = bool(summary.get("success"))
    diagnosis = diagnose(events, summary.get("success"))
    assisted = list(diagnosis.assisted) + (["outcome_marked"] if operator_outcome else [])
    costs = role_costs(events)
    crashed = summary.get("failure") == "worker_error"
    changed = [e.payload.new for e in events if isinstance(e.payload, PromptChangePayload)]
    return {
        "key": job.key, "config": job.config, "condition": job.condition, "suite": job.suite, "task": job.task,
        "seed": job.seed, "episode_id": summary.get("episode_id"), "instruction": summary.get("instruction", ""),
        "success": success, "status": summary.get("status"), "failure": summary.get("failure"),
        "failure_detail": str(summary.get("failure_detail") or "")[:500],
        "wall_time_s": float(summary.get("wall_time_s") or 0.0), "sim_time_s": float(summary.get("sim_time_s") or 0.0),
        "cycles": int(summary.get("cycles") or 0), "vlm_calls": int(summary.get("vlm_calls") or 0),
        "replans": int(summary.get("replans") or 0), "oracle": bool(summary.get("oracle")),
        "roles": costs,
        "prompt_tokens": int(sum(r["prompt_tokens"] for r in costs.values())),
        "completion_tokens": int(sum(r["completion_tokens"] for r in costs.values())),
        "taxonomy": diagnosis.category, "outcome": diagnosis.outcome,
        "marks": [{"category": m.category, "seq": m.seq, "detail": m.detail[:300], "recovered": m.recovered}
                  for m in diagnosis.marks],
        "verifier_disagrees": diagnosis.verifier_disagrees, "assisted": assisted, "prompt_changes": changed,
        "reached": reached(summary), "perturbation": summary.get("perturbation"),
        "crashed": crashed,
        "evidence_missing": None if crashed else evidence_missing(job, events),
        "manifest": manifest_fields(events),
    }


def crash_record(job: EpisodeJob, detail: str) -> dict[str, Any]:
    """An episode whose worker failed: a failure in the denominator, with its reason."""
    return make_record(job, {"success": False, "status": "failed", "failure": "worker_error",
                             "failure_detail": detail}, [])


def left_out(record: Mapping[str, Any], include_assisted: bool) -> str | None:
    """Why a record is left out of the success figures: "evidence" (its perturbation evidence is
    missing, whatever the specification says), "assisted" (unless assisted ones are included), or
    None: it counts."""
    if record.get("evidence_missing"):
        return "evidence"
    if record.get("assisted") and not include_assisted:
        return "assisted"
    return None


def counted(record: Mapping[str, Any], include_assisted: bool) -> bool:
    """Whether a record counts in the success figures (`left_out`)."""
    return left_out(record, include_assisted) is None


def csv_row(record: Mapping[str, Any]) -> dict[str, Any]:
    row = {k: record.get(k) for k in CSV_FIELDS}
    row["assisted"] = ";".join(record.get("assisted") or [])
    return row
