"""The Markdown report of an evaluation, laid out like the paper's main results table.

One row per configuration: base success per suite and pooled, success under each perturbed
condition and pooled, and wall time and time score on the base and the perturbed episodes;
then success with Wilson intervals per suite and condition, per task, the failure taxonomy,
the perturbed-vs-control differences, the model cost per role, and the run's integrity: the
software and hashes its episodes recorded and the episodes not counted because their
perturbation evidence is missing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from harness.metrics import time_score
from server.evaluation.spec import PAPER_CONDITION_NAMES

SUITE_NAMES = {"libero_goal": "Goal", "libero_spatial": "Spatial", "libero_object": "Object",
               "scene_shift": "Scene Shift", "prompt_shift": "Prompt Shift",
               "dynamic_manipulation": "Dynamic Manipulation", "dynamic_reasoning": "Dynamic Reasoning"}
SUITE_ORDER = tuple(SUITE_NAMES)


def condition_name(condition: str) -> str:
    kind, _, n = condition.partition(":")
    name = PAPER_CONDITION_NAMES.get(kind, kind)
    return f"{name} {n}" if n else name


def pct(rate: float | None) -> str:
    return "–" if rate is None else f"{100.0 * rate:.1f}"


def interval(g: Mapping[str, Any]) -> str:
    low, high = g["interval"]
    return f"{100 * g['success_rate']:.1f} [{100 * low:.1f}, {100 * high:.1f}] ({g['successes']}/{g['episodes']})"


def pooled(groups: Sequence[Mapping[str, Any]]) -> dict[str, float] | None:
    """Success and wall time over several groups' episodes together (None when they hold none)."""
    n = sum(g["episodes"] for g in groups)
    if not n:
        return None
    ok = sum(g["successes"] for g in groups)
    wall = sum(g["mean_wall_s"] * g["episodes"] for g in groups) / n
    return {"success_rate": ok / n, "mean_wall_s": wall, "time_score": time_score(100.0 * ok / n, wall)}


def _groups(summary: Mapping[str, Any], level: str) -> list[dict[str, Any]]:
    return [g for g in summary["groups"] if g["level"] == level]


def main_table(summary: Mapping[str, Any]) -> list[str]:
    suites = sorted({g["suite"] for g in _groups(summary, "suite") if g["condition"] == "base"},
                    key=lambda s: (SUITE_ORDER.index(s) if s in SUITE_ORDER else 99, s))
    perturbed = list(dict.fromkeys(g["condition"] for g in _groups(summary, "condition") if g["condition"] != "base"))
    head = ["Configuration", *(f"Base {SUITE_NAMES.get(s, s)}" for s in suites), "Base avg.",
            *(condition_name(c) for c in perturbed), "Perturbed avg.",
            "Base time (s)", "Base time score", "Perturbed time (s)", "Perturbed time score"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    present = {g["config"] for g in summary["groups"]}
    for config in [c["name"] for c in summary["spec"]["configs"] if c["name"] in present]:  # the spec's order
        by_suite = {g["suite"]: g for g in _groups(summary, "suite") if g["config"] == config and g["condition"] == "base"}
        by_cond = {g["condition"]: g for g in _groups(summary, "condition") if g["config"] == config}
        base = pooled([by_cond["base"]] if "base" in by_cond else [])
        pert = pooled([by_cond[c] for c in perturbed if c in by_cond])
        cells = [config, *(pct(by_suite[s]["success_rate"]) if s in by_suite else "–" for s in suites),
                 pct(base["success_rate"] if base else None),
                 *(pct(by_cond[c]["success_rate"]) if c in by_cond else "–" for c in perturbed),
                 pct(pert["success_rate"] if pert else None),
                 f"{base['mean_wall_s']:.1f}" if base else "–", f"{base['time_score']:.2f}" if base else "–",
                 f"{pert['mean_wall_s']:.1f}" if pert else "–", f"{pert['time_score']:.2f}" if pert else "–"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def detail_tables(summary: Mapping[str, Any]) -> list[str]:
    out = ["", "## Success per suite and condition (Wilson 95% interval)", "",
           "| Configuration | Condition | Suite | Success % [95% CI] (n) | Mean / median wall (s) | Time score |"
           " Reached | Crashed | Assisted left out | No evidence |", "|---|---|---|---|---|---|---|---|---|---|"]
    for g in _groups(summary, "suite") + _groups(summary, "condition") + _groups(summary, "overall"):
        reached = f"{g['reached']['reached']}/{g['reached']['of']}" if g.get("reached") else "–"
        out.append(f"| {g['config']} | {condition_name(g['condition']) if 'condition' in g else 'all'} | "
                   f"{SUITE_NAMES.get(g.get('suite', ''), g.get('suite', 'all'))} | {interval(g)} | "
                   f"{g['mean_wall_s']:.1f} / {g['median_wall_s']:.1f} | {g['time_score']:.2f} | {reached} | "
                   f"{g['crashed']} | {g['assisted_left_out']} | {g.get('evidence_missing', 0)} |")
    out += ["", "## Per task", "", "| Configuration | Condition | Task | Success % [95% CI] (n) | Mean wall (s) | "
            "Failures (last unrecovered) |", "|---|---|---|---|---|---|"]
    for g in _groups(summary, "task"):
        fails = ", ".join(f"{k} {v}" for k, v in g["failures"].items()) or "–"
        out.append(f"| {g['config']} | {condition_name(g['condition'])} | {g['task']} | {interval(g)} | "
                   f"{g['mean_wall_s']:.1f} | {fails} |")
    return out


def taxonomy_table(summary: Mapping[str, Any]) -> list[str]:
    rows = _groups(summary, "condition")
    cats = sorted({k for g in rows for k in g["failures"]})
    head = ["Configuration", "Condition", "Episodes", "Success", "Recovered", *cats, "Verifier ≠ predicate"]
    out = ["", "## Failure taxonomy (each failed episode by its last unrecovered failure; docs/taxonomy.md)", "",
           "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in rows:
        o = g["outcomes"]
        out.append("| " + " | ".join([g["config"], condition_name(g["condition"]), str(g["episodes"]),
                                      str(o["success"]), str(o["recovered"]),
                                      *(str(g["failures"].get(c, 0)) for c in cats),
                                      str(g["verifier_disagreements"])]) + " |")
    return out


def control_table(summary: Mapping[str, Any]) -> list[str]:
    if not summary.get("control"):
        return []
    out = ["", "## Perturbed condition against its unperturbed control (same tasks and seeds)", "",
           "| Configuration | Condition | Suite | Perturbed % (n) | Control % (n) | Difference pp [95% CI] |",
           "|---|---|---|---|---|---|"]
    for c in summary["control"]:
        lo, hi = c["interval"]
        out.append(f"| {c['config']} | {condition_name(c['condition'])} | {SUITE_NAMES.get(c['suite'], c['suite'])} | "
                   f"{pct(c['perturbed']['success_rate'])} ({c['perturbed']['episodes']}) | "
                   f"{pct(c['control']['success_rate'])} ({c['control']['episodes']}) | "
                   f"{100 * c['difference']:+.1f} [{100 * lo:+.1f}, {100 * hi:+.1f}] |")
    return out


def cost_table(summary: Mapping[str, Any]) -> list[str]:
    out = ["", "## Model calls per role (all episodes of a configuration)", "",
           "| Configuration | Role | Calls / episode | Failed calls | Mean latency (s) | Prompt tokens | "
           "Completion tokens |", "|---|---|---|---|---|---|---|"]
    for g in _groups(summary, "overall"):
        for role, r in g["roles"].items():
            lat = "–" if r["mean_latency_s"] is None else f"{r['mean_latency_s']:.3f}"
            out.append(f"| {g['config']} | {role} | {r['calls_per_episode']:.1f} | {r['failed_calls']} | {lat} | "
                       f"{r['prompt_tokens']} | {r['completion_tokens']} |")
    return out


def _values(values: Sequence[str], digest: bool) -> str:
    shown = [f"`{v[:12]}`" if digest else f"`{v}`" for v in values]
    return ", ".join(shown) + (" (**mixed**)" if len(values) > 1 else "") if shown else "–"


def integrity_section(summary: Mapping[str, Any]) -> list[str]:
    """The software and hashes the run's episodes recorded, and the episodes left out for missing
    perturbation evidence (docs/evaluation.md, "Integrity manifest")."""
    m = summary.get("manifest") or {}
    out = ["", "## Integrity (each episode's manifest; docs/evaluation.md)", ""]
    if m.get("without_manifest"):
        out += [f"{m['without_manifest']} of {m.get('episodes')} episodes recorded no manifest.", ""]
    out += ["| Recorded | Value(s) |", "|---|---|"]
    out += [f"| {k} | {_values(v, False)} |" for k, v in (m.get("software") or {}).items()]
    hashes = {k: v for k, v in (m.get("hashes") or {}).items() if k.startswith("hash:")}
    out += [f"| {k.removeprefix('hash:')} hash | {_values(v, True)} |" for k, v in hashes.items()]
    mixed = [k for k, v in (m.get("initial_state") or {}).items() if len(v) > 1]
    out.append(f"| initial states | {len(m.get('initial_state') or {})} task-condition-seed triples"
               + (f", **{len(mixed)} with more than one state**" if mixed else "") + " |")
    missing = summary.get("evidence_missing") or []
    if missing:
        out += ["", f"**{len(missing)} perturbed episode(s) not counted: the evidence that the perturbation "
                "reached the model is missing.**", "", "| Episode | Why |", "|---|---|"]
        out += [f"| {e['key']} | {e['reason']} |" for e in missing]
    return out


def markdown(summary: Mapping[str, Any]) -> str:
    spec = summary["spec"]
    who = summary["backend_label"]
    lines = [f"# Evaluation: {', '.join(spec['targets'])}", "",
             f"Backend: **{who}**" + (" — an oracle reads simulator state: these are not VLM results." if
                                      summary["oracle"] else ""),
             f"Seeds {spec['seeds'][0]}–{spec['seeds'][-1]} ({len(spec['seeds'])}), clock "
             f"{spec['clock'] or 'each task’s own'}; {summary['episodes']} of {summary['expected_episodes']} episodes"
             + ("" if summary["complete"] else " (**incomplete**: resume it)") + ".",
             "Assisted episodes (operator prompt change, stop, takeover, outcome marked) are "
             + ("counted." if summary["include_assisted"] else "left out of success.")
             + (f" {len(summary['evidence_missing'])} perturbed episode(s) are not counted: their perturbation "
                "evidence is missing (see Integrity)." if summary.get("evidence_missing") else ""), "",
             "## Main results (success %, paper layout)", "", *main_table(summary),
             *detail_tables(summary), *taxonomy_table(summary), *control_table(summary), *cost_table(summary),
             *integrity_section(summary)]
    if summary["skipped"]:
        lines += ["", "## Skipped (condition does not apply)", ""]
        lines += [f"- {s['condition']} × {s['task']}: {s['reason']}" for s in summary["skipped"]]
    return "\n".join(lines) + "\n"
