"""An evaluation's figures as PNG files, drawn from its summary (`summarize`).

- `success_by_condition.png`: success rate with its Wilson 95 % interval per condition and configuration.
- `success_vs_time.png`: success rate against mean wall time, with iso-time-score guide lines.
- `failure_flow.png`: episodes -> success / recovered / failed -> last unrecovered failure's category,
  unperturbed and perturbed conditions side by side (the paper's error-analysis figure).

Every title carries the backend label, so an ORACLE run is never mistaken for a VLM result.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import PathPatch, Rectangle  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402

from server.evaluation.spec import PAPER_CONDITION_NAMES  # noqa: E402

DPI = 120
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "*")
CATEGORY_COLOURS = {"grounding": "#d62728", "false_done": "#ff7f0e", "planning": "#9467bd",
                    "progress_checking": "#8c564b", "failure_monitoring": "#e377c2", "malformed_output": "#bcbd22",
                    "budget": "#7f7f7f", "robot_fault": "#17becf", "operator": "#1f77b4", "crash": "#000000"}
OUTCOME_COLOURS = {"success": "#2ca02c", "recovered": "#98df8a", "failed": "#d62728"}


def condition_label(condition: str) -> str:
    """'lan:2' -> 'Semantic:2', 'base' -> 'Base' (the paper's names; unknown kinds as given)."""
    kind, _, variant = condition.partition(":")
    name = PAPER_CONDITION_NAMES.get(kind, kind)
    return f"{name}:{variant}" if variant else name


def _title(summary: Mapping[str, Any], what: str) -> str:
    label = str(summary.get("backend_label") or "unknown backend")
    lines = [what, *textwrap.wrap(f"backend: {label}", 90)]
    if not summary.get("complete", True):
        lines.append(f"INCOMPLETE: {summary.get('episodes')} of {summary.get('expected_episodes')} episodes")
    return "\n".join(lines)


def _suptitle(fig: Figure, summary: Mapping[str, Any], what: str) -> None:
    text = _title(summary, what)
    fig.suptitle(text, fontsize=10, color="darkred" if summary.get("oracle") else "black", y=0.995, va="top")


def _layout(fig: Figure) -> None:
    """tight_layout, then lower the panels if the (several-line) title still overlaps them."""
    fig.tight_layout()
    title = fig._suptitle  # type: ignore[attr-defined]
    if title is None or not fig.axes:
        return
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    height = fig.bbox.height
    bottom = title.get_window_extent(renderer).y0 / height
    boxes = [b for b in (ax.get_tightbbox(renderer) for ax in fig.axes) if b is not None]
    if not boxes:
        return
    top = max(b.y1 for b in boxes) / height
    if top > bottom - 0.005:
        fig.subplots_adjust(top=fig.subplotpars.top - (top - bottom) - 0.01)


def _groups(summary: Mapping[str, Any], level: str) -> list[dict[str, Any]]:
    return [g for g in summary.get("groups", []) if g.get("level") == level]


def _order(summary: Mapping[str, Any]) -> tuple[list[str], list[str]]:
    """Configurations and conditions in the specification's order (then any others seen)."""
    spec = summary.get("spec") or {}
    configs = [c["name"] for c in spec.get("configs", []) if c.get("name")]
    conditions = list(spec.get("conditions", []))
    if spec.get("control") and "base" not in conditions and any(c != "base" for c in conditions):
        conditions.insert(0, "base")
    for g in _groups(summary, "condition"):
        if g["config"] not in configs:
            configs.append(g["config"])
        if g["condition"] not in conditions:
            conditions.append(g["condition"])
    present = {(g["config"], g["condition"]) for g in _groups(summary, "condition")}
    return ([c for c in configs if any(p[0] == c for p in present)],
            [c for c in conditions if any(p[1] == c for p in present)])


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_success_by_condition(summary: Mapping[str, Any], folder: Path) -> Path:
    """Grouped bars: per condition (x) one bar per configuration, Wilson interval as error bars."""
    configs, conditions = _order(summary)
    by = {(g["config"], g["condition"]): g for g in _groups(summary, "condition")}
    fig, ax = plt.subplots(figsize=(max(7.0, 2.5 + 0.45 * len(conditions) * max(2, len(configs))), 4.8))
    width = 0.8 / max(1, len(configs))
    for i, config in enumerate(configs):
        xs, ys, lo, hi, counts = [], [], [], [], []
        for j, condition in enumerate(conditions):
            g = by.get((config, condition))
            if g is None:
                continue
            rate = 100.0 * g["success_rate"]
            xs.append(j - 0.4 + width * (i + 0.5))
            ys.append(rate)
            lo.append(max(0.0, rate - 100.0 * g["interval"][0]))
            hi.append(max(0.0, 100.0 * g["interval"][1] - rate))
            counts.append(f"{g['successes']}/{g['episodes']}")
        ax.bar(xs, ys, width * 0.9, yerr=[lo, hi], capsize=3, label=config, color=f"C{i % 10}",
               error_kw={"elinewidth": 1, "ecolor": "black"})
        for x, y, h, text in zip(xs, ys, hi, counts, strict=True):
            ax.text(x, min(y + h + 1.5, 101.0), text, ha="center", va="bottom", fontsize=7)
    ax.set_xticks(range(len(conditions)), [condition_label(c) for c in conditions])
    ax.set_ylim(0, 108)
    ax.set_yticks(range(0, 101, 20))
    ax.set_ylabel("success rate (%), Wilson 95 % interval")
    ax.set_xlabel("condition")
    ax.grid(axis="y", alpha=0.3)
    if configs:
        ax.legend(title="configuration", fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _suptitle(fig, summary, "Success by condition")
    _layout(fig)
    return _save(fig, folder / "success_by_condition.png")


def _nice_levels(scores: Sequence[float]) -> list[float]:
    """A few round time-score values spanning the points' scores (pp/min)."""
    top = max([s for s in scores if math.isfinite(s)] + [1.0])
    step = 10 ** math.floor(math.log10(top / 2)) if top >= 2 else 1.0
    for mult in (1, 2, 5, 10):
        if top / (step * mult) <= 5:
            step *= mult
            break
    return [step * k for k in range(1, int(top / step) + 2)]


def plot_success_vs_time(summary: Mapping[str, Any], folder: Path) -> Path:
    """Success rate against mean wall time: colour per configuration, marker per condition."""
    configs, conditions = _order(summary)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    groups = _groups(summary, "condition")
    walls = [g["mean_wall_s"] for g in groups] or [1.0]
    x_max = max(walls) * 1.15 or 1.0
    for level in _nice_levels([g["time_score"] for g in groups]):
        t = [x_max * k / 50 for k in range(0, 51)]
        s = [level * v / 60.0 for v in t]
        ax.plot(t, s, color="grey", lw=0.7, ls="--", alpha=0.6, zorder=1)
        t_edge = min(x_max, 100.0 * 60.0 / level)
        ax.text(t_edge, level * t_edge / 60.0, f" {level:g} pp/min", fontsize=7, color="grey",
                ha="right", va="bottom")
    for g in groups:
        i, j = configs.index(g["config"]), conditions.index(g["condition"])
        rate = 100.0 * g["success_rate"]
        err = [[max(0.0, rate - 100.0 * g["interval"][0])], [max(0.0, 100.0 * g["interval"][1] - rate)]]
        ax.errorbar([g["mean_wall_s"]], [rate], yerr=err, fmt=MARKERS[j % len(MARKERS)], color=f"C{i % 10}",
                    ms=7, capsize=3, mec="black", mew=0.5, zorder=3)
    for i, config in enumerate(configs):
        ax.plot([], [], "o", color=f"C{i % 10}", label=f"config: {config}")
    for j, condition in enumerate(conditions):
        ax.plot([], [], MARKERS[j % len(MARKERS)], color="white", mec="black", label=condition_label(condition))
    ax.set_xlim(0, x_max)
    ax.set_ylim(0, 105)
    ax.set_xlabel("mean wall time per episode (s)")
    ax.set_ylabel("success rate (%), Wilson 95 % interval")
    ax.grid(alpha=0.3)
    if groups:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _suptitle(fig, summary, "Success vs. time (dashed: time score = 60·s/T)")
    _layout(fig)
    return _save(fig, folder / "success_vs_time.png")


def flow_counts(summary: Mapping[str, Any], config: str, perturbed: bool) -> dict[str, Any]:
    """Outcomes and failure categories of one configuration, pooled over its unperturbed (`base`)
    or its perturbed conditions: {episodes, success, recovered, failed, failures {category: n}}."""
    out: dict[str, Any] = {"episodes": 0, "success": 0, "recovered": 0, "failed": 0, "failures": {}}
    for g in _groups(summary, "condition"):
        if g["config"] != config or (g["condition"].partition(":")[0] != "base") != perturbed:
            continue
        recovered = min(int(g["outcomes"].get("recovered", 0)), int(g["successes"]))
        out["episodes"] += g["episodes"]
        out["recovered"] += recovered
        out["success"] += g["successes"] - recovered
        out["failed"] += g["episodes"] - g["successes"]
        for cat, n in g.get("failures", {}).items():
            out["failures"][cat] = out["failures"].get(cat, 0) + n
    return out


def _band(ax: Axes, x0: float, a: tuple[float, float], x1: float, b: tuple[float, float], colour: str) -> None:
    """A curved band from span `a` at x0 to span `b` at x1."""
    xm = (x0 + x1) / 2
    verts = [(x0, a[0]), (xm, a[0]), (xm, b[0]), (x1, b[0]), (x1, b[1]), (xm, b[1]), (xm, a[1]), (x0, a[1]),
             (x0, a[0])]
    codes = [MplPath.MOVETO] + [MplPath.CURVE4] * 3 + [MplPath.LINETO] + [MplPath.CURVE4] * 3 + [MplPath.CLOSEPOLY]
    ax.add_patch(PathPatch(MplPath(verts, codes), facecolor=colour, edgecolor="none", alpha=0.45))


def _stack(items: Sequence[tuple[str, float]], start: float, gap: float) -> dict[str, tuple[float, float]]:
    spans, y = {}, start
    for name, h in items:
        spans[name] = (y, y + h)
        y += h + gap
    return spans


def _draw_flow(ax: Axes, counts: Mapping[str, Any], title: str) -> None:
    n = counts["episodes"]
    ax.set_title(f"{title}: {n} episodes", fontsize=9)
    ax.axis("off")
    if n == 0:
        ax.text(0.5, 0.5, "no episodes", ha="center", va="center", transform=ax.transAxes)
        return
    gap, w = 0.05, 0.05
    outcomes = [(k, counts[k] / n) for k in ("success", "recovered", "failed") if counts[k]]
    mid = _stack(outcomes, 0.0, gap)
    total_mid = sum(h for _, h in outcomes) + gap * (len(outcomes) - 1)
    left = _stack(outcomes, (total_mid - 1.0) / 2, 0.0)
    ax.add_patch(Rectangle((-w, left[outcomes[0][0]][0]), w, 1.0, color="#444444"))
    ax.text(-w - 0.03, (total_mid) / 2, f"Episodes\n{n}", ha="right", va="center", fontsize=8)
    names = {"success": "Success", "recovered": "Recovered", "failed": "Failed"}
    for key, _ in outcomes:
        _band(ax, 0.0, left[key], 1.0, mid[key], OUTCOME_COLOURS[key])
        ax.add_patch(Rectangle((1.0, mid[key][0]), w, mid[key][1] - mid[key][0], color=OUTCOME_COLOURS[key]))
        ax.text(1.0 + w + 0.03, sum(mid[key]) / 2, f"{names[key]} {counts[key]} ({100 * counts[key] / n:.0f} %)",
                ha="left", va="center", fontsize=8, bbox={"fc": "white", "ec": "none", "pad": 1})
    cats = sorted(counts["failures"].items(), key=lambda kv: (-kv[1], kv[0]))
    if counts["failed"] and cats:
        items = [(c, v / n) for c, v in cats]
        height = sum(h for _, h in items) + gap * (len(items) - 1)
        centre = sum(mid["failed"]) / 2
        right = _stack(items, centre - height / 2, gap)
        source = _stack(items, mid["failed"][0], 0.0)
        for cat, v in cats:
            colour = CATEGORY_COLOURS.get(cat, "#aaaaaa")
            _band(ax, 1.0 + w, source[cat], 2.2, right[cat], colour)
            ax.add_patch(Rectangle((2.2, right[cat][0]), w, right[cat][1] - right[cat][0], color=colour))
            ax.text(2.2 + w + 0.03, sum(right[cat]) / 2, f"{cat.replace('_', ' ')} {v} ({100 * v / n:.0f} %)",
                    ha="left", va="center", fontsize=8)
        bottom = max(total_mid, right[cats[-1][0]][1])
        top = min(0.0, right[cats[0][0]][0])
    else:
        bottom, top = total_mid, 0.0
    ax.set_xlim(-0.45, 3.2)
    ax.set_ylim(bottom + 0.05, top - 0.05)


def plot_failure_flow(summary: Mapping[str, Any], folder: Path) -> Path:
    """One row per configuration; columns: unperturbed and perturbed conditions (where run)."""
    configs, conditions = _order(summary)
    columns = [p for p in (False, True) if any((c.partition(":")[0] != "base") == p for c in conditions)] or [False]
    rows = configs or [""]
    fig, axes = plt.subplots(len(rows), len(columns), figsize=(6.2 * len(columns), 0.8 + 3.2 * len(rows)),
                             squeeze=False)
    perturbed_names = ", ".join(condition_label(c) for c in conditions if c.partition(":")[0] != "base")
    for r, config in enumerate(rows):
        for c, perturbed in enumerate(columns):
            what = f"perturbed ({perturbed_names})" if perturbed else "unperturbed (Base)"
            _draw_flow(axes[r][c], flow_counts(summary, config, perturbed), f"{config}, {what}")
    _suptitle(fig, summary, "Failure flow: outcome, then the last unrecovered failure of each failed episode")
    _layout(fig)
    return _save(fig, folder / "failure_flow.png")


def write_plots(summary: Mapping[str, Any], records: Sequence[Mapping[str, Any]] | None, folder: Path | str) -> list[Path]:
    """Write the three figures into `folder` (created if needed) and return their paths. The
    figures read the summary only (`records` is accepted for callers that hold them and unused),
    so a stored `summary.json` redraws without its episodes."""
    del records
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_success_by_condition(summary, out), plot_success_vs_time(summary, out),
            plot_failure_flow(summary, out)]
