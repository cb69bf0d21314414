"""Two evaluation runs side by side, from their summaries (`summarize`).

For every group (configuration x condition at task, suite, condition and overall level) present
in either run: both success rates, the difference b - a with Newcombe's 95 % interval, wall time
and time score. A group that one run lacks is shown as missing, never as 0 %. The specifications'
differences (backend, seeds, conditions, configurations, clock, budgets...) come first, so a
user sees when two runs are not comparable; then a warning for every hash (prompts, assets, task
definitions and BDDL, perturbation data, initial states) and software version in which the runs'
episode manifests differ (`server.evaluation.integrity.manifest_differences`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from harness.metrics import difference_interval
from server.evaluation.integrity import any_difference, manifest_differences
from server.evaluation.summary import LEVELS

KEY_FIELDS = ("level", "config", "condition", "suite", "task")
PROTOCOL_FIELDS = ("targets", "seeds", "conditions", "control", "clock", "budgets", "include_assisted")
"""Specification fields that must agree for the two runs' success figures to measure the same thing."""
SIDE_FIELDS = ("episodes", "successes", "success_rate", "interval", "mean_wall_s", "median_wall_s", "time_score")


def _key(group: Mapping[str, Any]) -> tuple[str, ...]:
    return tuple(str(group.get(k) or "") for k in KEY_FIELDS)


def spec_differences(summary_a: Mapping[str, Any], summary_b: Mapping[str, Any]) -> list[dict[str, Any]]:
    """What differs between the two runs' specifications: [{field, a, b}], the backend label first.
    `backend` lists only the backend settings that differ; `configs` compares names and switches."""
    spec_a, spec_b = summary_a.get("spec") or {}, summary_b.get("spec") or {}
    out: list[dict[str, Any]] = []
    if summary_a.get("backend_label") != summary_b.get("backend_label"):
        out.append({"field": "backend_label", "a": summary_a.get("backend_label"), "b": summary_b.get("backend_label")})
    back_a, back_b = spec_a.get("backend") or {}, spec_b.get("backend") or {}
    changed = sorted(k for k in set(back_a) | set(back_b) if back_a.get(k) != back_b.get(k))
    if changed:
        out.append({"field": "backend", "a": {k: back_a.get(k) for k in changed},
                    "b": {k: back_b.get(k) for k in changed}})
    for name in ("targets", "seeds", "conditions", "control", "configs", "clock", "budgets", "include_assisted"):
        if spec_a.get(name) != spec_b.get(name):
            out.append({"field": name, "a": spec_a.get(name), "b": spec_b.get(name)})
    if summary_a.get("complete", True) != summary_b.get("complete", True) or not (
            summary_a.get("complete", True) and summary_b.get("complete", True)):
        out.append({"field": "complete",
                    "a": f"{summary_a.get('episodes')} of {summary_a.get('expected_episodes')}",
                    "b": f"{summary_b.get('episodes')} of {summary_b.get('expected_episodes')}"})
    return out


def _side(group: Mapping[str, Any] | None) -> dict[str, Any] | None:
    return None if group is None else {k: group.get(k) for k in SIDE_FIELDS}


def compare(summary_a: Mapping[str, Any], summary_b: Mapping[str, Any], label_a: str = "A",
            label_b: str = "B") -> dict[str, Any]:
    """The comparison object: labels, backends, spec differences, `comparable` (the protocol
    fields agree and both runs are complete) and one row per group present in either run:
    {level, config, condition, suite, task, a, b, difference, interval}; `a`/`b` is None where
    that run lacks the group, and then so are the difference and its interval."""
    by_a = {_key(g): g for g in summary_a.get("groups", [])}
    by_b = {_key(g): g for g in summary_b.get("groups", [])}
    keys = list(dict.fromkeys([*by_a, *by_b]))
    order = {level: i for i, level in enumerate(LEVELS)}
    keys.sort(key=lambda k: order.get(k[0], len(order)))
    rows: list[dict[str, Any]] = []
    for k in keys:
        a, b = by_a.get(k), by_b.get(k)
        row: dict[str, Any] = {**{f: (v or None) for f, v in zip(KEY_FIELDS, k, strict=True)},
                               "a": _side(a), "b": _side(b), "difference": None, "interval": None}
        if a is not None and b is not None and a["episodes"] and b["episodes"]:
            d, low, high = difference_interval(b["successes"], b["episodes"], a["successes"], a["episodes"])
            row["difference"], row["interval"] = round(d, 6), [round(low, 6), round(high, 6)]
        rows.append(row)
    differences = spec_differences(summary_a, summary_b)
    comparable = not any(d["field"] in (*PROTOCOL_FIELDS, "complete") for d in differences)
    integrity = manifest_differences(summary_a, summary_b)
    warnings = integrity_warnings(integrity, label_a, label_b)
    return {"a": {"label": label_a, "backend_label": summary_a.get("backend_label"),
                  "episodes": summary_a.get("episodes")},
            "b": {"label": label_b, "backend_label": summary_b.get("backend_label"),
                  "episodes": summary_b.get("episodes")},
            "spec_differences": differences, "comparable": comparable, "manifest_differences": integrity,
            "warnings": warnings, "rows": rows}


def _short(values: Any) -> str:
    if not values:
        return "none"
    return ", ".join(str(v)[:12] for v in values)


def _hash_name(field: str) -> str:
    group, _, name = field.partition(":")
    return {"hash": f"the {name} hash", "prompt": f"the prompt file {name}'s hash"}.get(group, field)


def integrity_warnings(diff: Mapping[str, Any], label_a: str = "A", label_b: str = "B") -> list[str]:
    """One line per hash, version or initial state in which the runs differ, and per run with
    episodes that recorded no manifest."""
    lines = [f"{_hash_name(d['field'])} differs: {label_a} {_short(d['a'])} vs {label_b} {_short(d['b'])}"
             for d in diff["hashes"]]
    lines += [f"{d['field']} differs: {label_a} {', '.join(map(str, d['a'] or ['none']))} vs {label_b} "
              f"{', '.join(map(str, d['b'] or ['none']))}" for d in diff["software"]]
    if diff["initial_state"]:
        first = diff["initial_state"][0]["field"]
        lines.append(f"initial state differs for {len(diff['initial_state'])} task-condition-seed triple(s), "
                     f"e.g. {first}")
    notes = [n.replace("run A", f"run {label_a}", 1).replace("run B", f"run {label_b}", 1) for n in diff["notes"]]
    return lines + notes if any_difference(diff) or notes else []


def _pct(side: Mapping[str, Any] | None) -> str:
    if side is None:
        return "missing"
    low, high = side["interval"]
    return f"{100 * side['success_rate']:.1f} % ({side['successes']}/{side['episodes']}) [{100 * low:.1f}, {100 * high:.1f}]"


def _num(side: Mapping[str, Any] | None, field: str, fmt: str) -> str:
    return "missing" if side is None else format(float(side[field]), fmt)


def _group_name(row: Mapping[str, Any]) -> str:
    parts = [row["config"]]
    if row["level"] != "overall":
        parts.append(row["condition"])
    if row["level"] in ("suite", "task"):
        parts.append(row["suite"])
    if row["level"] == "task":
        parts.append(row["task"])
    return " / ".join(str(p) for p in parts)


def compare_markdown(summary_a: Mapping[str, Any], summary_b: Mapping[str, Any], label_a: str = "A",
                     label_b: str = "B") -> str:
    """The comparison as a Markdown report: the runs, their spec differences, one table per level."""
    c = compare(summary_a, summary_b, label_a, label_b)
    a, b = c["a"]["label"], c["b"]["label"]
    lines = [f"# Comparison: {a} vs {b}", "",
             f"- **{a}**: {c['a']['backend_label']} ({c['a']['episodes']} episodes)",
             f"- **{b}**: {c['b']['backend_label']} ({c['b']['episodes']} episodes)", ""]
    if c["spec_differences"]:
        if not c["comparable"]:
            lines += ["**Warning: the runs differ in their protocol; their success figures do not measure the "
                      "same thing.**", ""]
        lines += ["## Specification differences", "", f"| field | {a} | {b} |", "|---|---|---|"]
        lines += [f"| {d['field']} | `{d['a']}` | `{d['b']}` |" for d in c["spec_differences"]]
    else:
        lines += ["The specifications agree (backend included)."]
    lines.append("")
    if c["warnings"]:
        lines += ["**Warning: the runs' episode manifests differ; the same specification may not have run the same "
                  "code, prompts, assets or tasks.**", ""]
        lines += [f"- {w}" for w in c["warnings"]]
    else:
        lines += ["The episode manifests agree (every hash, the software versions and the shared initial states)."]
    lines.append("")
    header = (f"| group | success {a} | success {b} | difference {b} − {a} [95 % CI] | wall {a} (s) | wall {b} (s) "
              f"| time score {a} | time score {b} |")
    for level in LEVELS:
        rows = [r for r in c["rows"] if r["level"] == level]
        if not rows:
            continue
        lines += [f"## {level.capitalize()}", "", header, "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            diff = "—" if r["difference"] is None else (
                f"{100 * r['difference']:+.1f} pp [{100 * r['interval'][0]:+.1f}, {100 * r['interval'][1]:+.1f}]")
            lines.append(f"| {_group_name(r)} | {_pct(r['a'])} | {_pct(r['b'])} | {diff} "
                         f"| {_num(r['a'], 'mean_wall_s', '.1f')} | {_num(r['b'], 'mean_wall_s', '.1f')} "
                         f"| {_num(r['a'], 'time_score', '.2f')} | {_num(r['b'], 'time_score', '.2f')} |")
        lines.append("")
    return "\n".join(lines)
