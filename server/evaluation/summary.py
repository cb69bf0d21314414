"""The evaluation summary: figures per task, suite, condition and overall, for each configuration.

`summarize(spec, records, skipped)` is the one function behind `summary.json`, the REST
evaluation's stored summary and every table and plot. Success counts only the records that are
`counted` (operator-assisted episodes are flagged and left out unless the specification
includes them; a perturbed episode whose evidence that the perturbation reached the model is
missing is never counted, and the summary lists it in `evidence_missing`); crashed episodes are
failures in the denominator. `manifest` is the run's software and hashes over its episodes
(`server.evaluation.integrity.run_manifest`), which `compare` checks between runs.
"""

from __future__ import annotations

import statistics
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from harness.metrics import difference_interval, time_score, wilson_interval
from server.evaluation.integrity import run_manifest
from server.evaluation.records import counted, left_out
from server.evaluation.spec import EvalSpec

SUMMARY_VERSION = 1
LEVELS = ("task", "suite", "condition", "overall")


def stats(records: Sequence[Mapping[str, Any]], include_assisted: bool) -> dict[str, Any]:
    """The figures of one group of records."""
    rows = [r for r in records if counted(r, include_assisted)]
    n = len(rows)
    ok = sum(1 for r in rows if r["success"])
    low, high = wilson_interval(ok, n)
    walls = [float(r["wall_time_s"]) for r in rows]
    mean_wall = sum(walls) / n if n else 0.0
    rate = ok / n if n else 0.0
    roles: dict[str, dict[str, float]] = {}
    for r in rows:
        for role, c in (r.get("roles") or {}).items():
            acc = roles.setdefault(role, {"calls": 0, "failed": 0, "latency_s": 0.0, "prompt_tokens": 0,
                                          "completion_tokens": 0})
            for k in acc:
                acc[k] += c.get(k, 0)
    per_role = {role: {"calls_per_episode": round(a["calls"] / n, 3) if n else 0.0, "calls": int(a["calls"]),
                       "failed_calls": int(a["failed"]),
                       "mean_latency_s": round(a["latency_s"] / a["calls"], 4) if a["calls"] else None,
                       "prompt_tokens": int(a["prompt_tokens"]), "completion_tokens": int(a["completion_tokens"])}
                for role, a in sorted(roles.items())}
    failed = Counter(str(r.get("taxonomy") or "unknown") for r in rows if not r["success"])
    return {
        "episodes": n, "successes": ok, "success_rate": round(rate, 6),
        "interval": [round(low, 6), round(high, 6)],
        "mean_wall_s": round(mean_wall, 3), "median_wall_s": round(statistics.median(walls), 3) if walls else 0.0,
        "time_score": round(time_score(100.0 * rate, mean_wall), 3),
        "mean_cycles": round(sum(r["cycles"] for r in rows) / n, 3) if n else 0.0,
        "mean_vlm_calls": round(sum(r["vlm_calls"] for r in rows) / n, 3) if n else 0.0,
        "roles": per_role,
        "outcomes": {"success": sum(1 for r in rows if r.get("outcome") == "success"),
                     "recovered": sum(1 for r in rows if r.get("outcome") == "recovered"),
                     "failed": n - ok},
        "failures": dict(sorted(failed.items())),
        "verifier_disagreements": sum(1 for r in rows if r.get("verifier_disagrees")),
        "crashed": sum(1 for r in rows if r.get("crashed")),
        "reached": _reached(rows),
        "assisted": sum(1 for r in records if r.get("assisted")),
        "assisted_left_out": sum(1 for r in records if left_out(r, include_assisted) == "assisted"),
        "evidence_missing": sum(1 for r in records if left_out(r, include_assisted) == "evidence"),
    }


def _reached(rows: Iterable[Mapping[str, Any]]) -> dict[str, int] | None:
    flags = [r.get("reached") for r in rows if r.get("reached") is not None]
    return {"reached": sum(1 for f in flags if f), "of": len(flags)} if flags else None


def _group(records: Sequence[Mapping[str, Any]], level: str, include_assisted: bool) -> list[dict[str, Any]]:
    keys: dict[tuple[str, ...], list[Mapping[str, Any]]] = {}
    for r in records:
        if level == "task":
            k: tuple[str, ...] = (r["config"], r["condition"], r["suite"], r["task"])
        elif level == "suite":
            k = (r["config"], r["condition"], r["suite"])
        elif level == "condition":
            k = (r["config"], r["condition"])
        else:
            k = (r["config"],)
        keys.setdefault(k, []).append(r)
    names = ("config", "condition", "suite", "task")
    return [{"level": level, **dict(zip(names, k, strict=False)), **stats(rs, include_assisted)}
            for k, rs in keys.items()]


def control_differences(records: Sequence[Mapping[str, Any]], include_assisted: bool) -> list[dict[str, Any]]:
    """Each perturbed condition against its unperturbed twin (`base`) on the same tasks and seeds,
    per configuration and suite and overall: success difference with Newcombe's interval."""
    out: list[dict[str, Any]] = []
    by: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in records:
        by.setdefault((r["config"], r["condition"]), []).append(r)
    for (config, condition), rows in by.items():
        base = by.get((config, "base"))
        if condition == "base" or not base:
            continue
        pairs = {(r["task"], r["seed"]) for r in rows}
        twins = [r for r in base if (r["task"], r["seed"]) in pairs]
        for suite in sorted({r["suite"] for r in rows}) + [None]:
            p = [r for r in rows if suite is None or r["suite"] == suite]
            c = [r for r in twins if suite is None or r["suite"] == suite]
            sp, sc = stats(p, include_assisted), stats(c, include_assisted)
            d, low, high = difference_interval(sp["successes"], sp["episodes"], sc["successes"], sc["episodes"])
            out.append({"config": config, "condition": condition, "suite": suite or "all",
                        "perturbed": {"episodes": sp["episodes"], "success_rate": sp["success_rate"]},
                        "control": {"episodes": sc["episodes"], "success_rate": sc["success_rate"]},
                        "difference": round(d, 6), "interval": [round(low, 6), round(high, 6)]})
    return out


def summarize(spec: EvalSpec, records: Sequence[Mapping[str, Any]], skipped: Sequence[Mapping[str, str]] = (),
              expected: int | None = None) -> dict[str, Any]:
    """The summary object (`summary.json`). `expected`: how many episodes the specification has
    (to show an incomplete evaluation as such)."""
    include = spec.include_assisted
    records = sorted(records, key=lambda r: r["key"])
    groups = [g for level in LEVELS for g in _group(records, level, include)]
    return {
        "version": SUMMARY_VERSION,
        "spec": spec.model_dump(mode="json"),
        "backend_label": spec.backend.label(),
        "oracle": spec.backend.name == "oracle",
        "episodes": len(records),
        "expected_episodes": expected if expected is not None else len(records),
        "complete": expected is None or len(records) >= expected,
        "skipped": list(skipped),
        "include_assisted": include,
        "evidence_missing": [{"key": r["key"], "task": r["task"], "condition": r["condition"], "seed": r["seed"],
                              "reason": r["evidence_missing"]} for r in records if r.get("evidence_missing")],
        "manifest": run_manifest(records),
        "groups": groups,
        "control": control_differences(records, include) if spec.control else [],
    }


def group(summary: Mapping[str, Any], level: str, **match: str) -> dict[str, Any] | None:
    """The one group of `summary` at `level` whose fields equal `match` (None if absent)."""
    for g in summary["groups"]:
        if g["level"] == level and all(g.get(k) == v for k, v in match.items()):
            return dict(g)
    return None
