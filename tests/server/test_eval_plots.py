"""The evaluation's PNG figures, drawn from a summary of hand-made records (no simulator run)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib.image as mpimg
import numpy as np
import pytest

from server.evaluation import plots
from server.evaluation.plots import condition_label, flow_counts, write_plots
from server.evaluation.spec import EvalSpec
from server.evaluation.summary import summarize

TASK = "open_the_middle_drawer_of_the_cabinet"


def record(config: str, condition: str, seed: int, outcome: str, taxonomy: str | None = None,
           wall: float = 100.0, assisted: Sequence[str] = ()) -> dict[str, Any]:
    """A record with the fields `make_record` produces (the ones the summary reads filled in)."""
    return {"key": f"{config}/{condition}/{TASK}/{seed}", "config": config, "condition": condition,
            "suite": "libero_goal", "task": TASK, "seed": seed, "episode_id": f"ep-{config}-{condition}-{seed}",
            "instruction": "open the middle drawer of the cabinet", "success": outcome != "failed",
            "status": "succeeded" if outcome != "failed" else "failed",
            "failure": None if outcome != "failed" else taxonomy, "failure_detail": "", "wall_time_s": wall,
            "sim_time_s": wall, "cycles": 4, "vlm_calls": 12, "replans": 0, "oracle": True,
            "roles": {"executor": {"calls": 8, "failed": 0, "latency_s": 1.0, "prompt_tokens": 0,
                                   "completion_tokens": 0}},
            "prompt_tokens": 0, "completion_tokens": 0, "taxonomy": taxonomy if outcome == "failed" else None,
            "outcome": outcome, "marks": [], "verifier_disagrees": False, "assisted": list(assisted),
            "prompt_changes": [], "reached": None, "perturbation": None, "crashed": taxonomy == "crash"}


def spec(conditions: list[str], seeds: list[int], configs: list[str] | None = None, **backend: Any) -> EvalSpec:
    return EvalSpec.model_validate({"targets": ["libero_goal"], "conditions": conditions, "seeds": seeds,
                                    "backend": {"name": "oracle", **backend},
                                    "configs": [{"name": c} for c in configs or ["full"]]})


def two_by_two() -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Configs full / no-verifier x conditions base / lan, 10 seeds each, with known outcomes."""
    recs: list[dict[str, Any]] = []
    plan = {("full", "base"): ["success"] * 6 + ["recovered"] + [("failed", "grounding")] * 2 + [("failed", "budget")],
            ("full", "lan"): ["success"] * 4 + ["recovered"] * 2 + [("failed", "false_done")] * 3 + [("failed", "crash")],
            ("no-verifier", "base"): ["success"] * 5 + [("failed", "false_done")] * 5,
            ("no-verifier", "lan"): ["success"] * 2 + [("failed", "planning")] * 8}
    for (config, condition), outcomes in plan.items():
        for seed, o in enumerate(outcomes):
            outcome, cat = (o, None) if isinstance(o, str) else o
            recs.append(record(config, condition, seed, outcome, cat, wall=80.0 + 10 * seed))
    s = summarize(spec(["base", "lan"], list(range(10)), ["full", "no-verifier"]), recs)
    return s, recs


def _check_png(path: Path, min_w: int = 500, min_h: int = 350) -> None:
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] >= min_h and img.shape[1] >= min_w, (path, img.shape)
    grey = img[..., :3].mean(axis=2)
    assert float(np.var(grey)) > 1e-3, f"{path.name} looks blank"
    assert float((grey < 0.9).mean()) > 0.01, f"{path.name} has almost no ink"


def test_write_plots_writes_three_valid_pngs(tmp_path: Path) -> None:
    summary, recs = two_by_two()
    paths = write_plots(summary, recs, tmp_path / "plots")
    assert [p.name for p in paths] == ["success_by_condition.png", "success_vs_time.png", "failure_flow.png"]
    for p in paths:
        assert p.parent == tmp_path / "plots"
        _check_png(p)


def test_every_title_names_the_backend(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    summary, recs = two_by_two()
    titles: list[str] = []
    real_save = plots._save

    def save(fig: Any, path: Path) -> Path:
        titles.append(fig._suptitle.get_text())
        return real_save(fig, path)

    monkeypatch.setattr(plots, "_save", save)
    write_plots(summary, recs, tmp_path)
    assert len(titles) == 3
    assert summary["backend_label"].startswith("ORACLE")
    for t in titles:
        assert "ORACLE" in t and "not a VLM" in t, t


def test_incomplete_run_says_so_in_the_title() -> None:
    summary, _ = two_by_two()
    summary = {**summary, "complete": False, "expected_episodes": 60}
    assert "INCOMPLETE: 40 of 60" in plots._title(summary, "x")


def test_flow_counts_pool_base_and_perturbed_conditions() -> None:
    summary, _ = two_by_two()
    base = flow_counts(summary, "full", perturbed=False)
    assert base == {"episodes": 10, "success": 6, "recovered": 1, "failed": 3,
                    "failures": {"grounding": 2, "budget": 1}}
    pert = flow_counts(summary, "full", perturbed=True)
    assert pert == {"episodes": 10, "success": 4, "recovered": 2, "failed": 4,
                    "failures": {"false_done": 3, "crash": 1}}
    assert flow_counts(summary, "no-verifier", perturbed=True)["failures"] == {"planning": 8}


def test_condition_labels_are_the_papers() -> None:
    assert [condition_label(c) for c in ("base", "lan", "object", "swap:2", "task", "environment")] == [
        "Base", "Semantic", "Object", "Position:2", "Task", "Environment"]


def test_edge_cases_draw(tmp_path: Path) -> None:
    """One condition, all successes (no failure branch); and a group with no counted episode."""
    recs = [record("full", "base", s, "success", wall=50.0) for s in range(3)]
    paths = write_plots(summarize(spec(["base"], [0, 1, 2]), recs), None, tmp_path / "ok")
    for p in paths:
        _check_png(p, min_w=400, min_h=300)
    assisted = [record("full", "base", s, "success", assisted=["prompt_change"]) for s in range(2)]
    summary = summarize(spec(["base"], [0, 1]), assisted)
    assert summary["groups"][0]["episodes"] == 0
    for p in write_plots(summary, assisted, tmp_path / "none"):
        _check_png(p, min_w=400, min_h=300)
