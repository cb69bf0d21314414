"""Integrity checks of an evaluation from its episodes' manifests (`harness.manifest`).

- `evidence_missing(job, events)`: why a perturbed episode that ran cannot count (no manifest, no
  evidence, evidence for another condition, a perturbation that reached none of its channels, an
  instruction the harness sent that is not the perturbed one); None when the evidence is there,
  and for an episode that never started (no `episode_start`: crashed, cancelled or interrupted
  before it ran), which stays a failure in the denominator.
- `manifest_fields(events)`: what an episode record keeps of its manifest (software, hashes).
- `run_manifest(records)`: one run's software and hashes over all its episodes (summary.json).
- `manifest_differences(a, b)`: between two runs' summaries, every hash (and software version)
  that differs, for `motormind eval compare` to warn about.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from harness.events import EpisodeStartPayload, Event, ManifestPayload
from harness.manifest import comparable_hashes
from server.evaluation.spec import EpisodeJob

SOFTWARE_FIELDS = ("motormind", "commit", "python", "mujoco", "mink", "numpy")


def manifest_of(events: Sequence[Event]) -> ManifestPayload | None:
    return next((e.payload for e in events if isinstance(e.payload, ManifestPayload)), None)


def _kind(condition: str) -> str:
    return condition.partition(":")[0]


def evidence_missing(job: EpisodeJob, events: Sequence[Event]) -> str | None:
    """Why the perturbed episode `job` has no valid evidence that its perturbation reached the
    model; None when it has (and always for the base condition)."""
    start = next((e.payload for e in events if isinstance(e.payload, EpisodeStartPayload)), None)
    if _kind(job.condition) == "base" or start is None:
        return None  # the base condition needs none; an episode that never started is a failure, counted
    manifest = manifest_of(events)
    if manifest is None:
        return "the episode recorded no manifest, so no evidence that its perturbation reached the model"
    ev = manifest.perturbation
    if ev is None:
        return "the episode's manifest holds no perturbation evidence"
    wanted = job.condition if ":" in job.condition else f"{job.condition}:0"  # "lan" is "lan:0"
    if ev.condition != wanted:
        return f"the evidence is for {ev.condition}, the episode is {job.condition}"
    if not ev.reached:
        return f"the perturbation did not reach the model: {'; '.join(ev.missing) or 'no channel changed'}"
    if start.instruction != ev.instruction_sent:
        return (f"the harness sent {start.instruction!r}, not the perturbed instruction {ev.instruction_sent!r} "
                "the evidence was measured for")
    return None


def manifest_fields(events: Sequence[Event]) -> dict[str, Any] | None:
    """{software: {...}, hashes: {name: digest}} of the episode's manifest (None without one)."""
    m = manifest_of(events)
    if m is None:
        return None
    software = {"motormind": m.software.motormind, "commit": m.software.commit, "python": m.software.python,
                **m.software.packages}
    return {"software": software, "hashes": comparable_hashes(m)}


def run_manifest(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """One run's manifest: per software field and per hash, the distinct values its episodes
    recorded (sorted; more than one means the run mixes them, e.g. a resumed run after a change).
    The initial state is kept per task, condition and seed; `without_manifest` counts the records
    with none (crashed episodes, runs from before manifests)."""
    software: dict[str, set[str]] = {}
    hashes: dict[str, set[str]] = {}
    initial: dict[str, set[str]] = {}
    missing = 0
    for r in records:
        m = r.get("manifest")
        if not m:
            missing += 1
            continue
        for k, v in (m.get("software") or {}).items():
            software.setdefault(k, set()).add(str(v))
        for k, v in (m.get("hashes") or {}).items():
            if k == "initial_state":
                initial.setdefault(f"{r['task']} {r['condition']} seed {r['seed']}", set()).add(str(v))
            else:
                hashes.setdefault(k, set()).add(str(v))
    return {"software": {k: sorted(v) for k, v in sorted(software.items())},
            "hashes": {k: sorted(v) for k, v in sorted(hashes.items())},
            "initial_state": {k: sorted(v) for k, v in sorted(initial.items())},
            "without_manifest": missing, "episodes": len(records)}


def manifest_differences(summary_a: Mapping[str, Any], summary_b: Mapping[str, Any]) -> dict[str, Any]:
    """{hashes: [{field, a, b}], software: [{field, a, b}], initial_state: [{field, a, b}],
    notes: [...]}: every hash and version in which the two runs differ (a field one run lacks
    counts as a difference), initial states over the task-condition-seed triples both ran."""
    ma, mb = summary_a.get("manifest") or {}, summary_b.get("manifest") or {}
    notes = [f"run {name} has {m.get('without_manifest', '?')} of {m.get('episodes', '?')} episodes without a manifest"
             for name, m in (("A", ma), ("B", mb)) if not m or m.get("without_manifest")]
    out: dict[str, Any] = {"hashes": [], "software": [], "initial_state": [], "notes": notes}
    for group in ("hashes", "software"):
        a, b = ma.get(group) or {}, mb.get(group) or {}
        for name in sorted(set(a) | set(b)):
            if a.get(name) != b.get(name):
                out[group].append({"field": name, "a": a.get(name), "b": b.get(name)})
    ia, ib = ma.get("initial_state") or {}, mb.get("initial_state") or {}
    for name in sorted(set(ia) & set(ib)):
        if ia[name] != ib[name]:
            out["initial_state"].append({"field": name, "a": ia[name], "b": ib[name]})
    return out


def any_difference(diff: Mapping[str, Any]) -> bool:
    return bool(diff["hashes"] or diff["software"] or diff["initial_state"])
