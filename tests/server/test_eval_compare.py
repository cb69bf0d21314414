"""Two evaluation runs side by side: differences with Newcombe's interval, missing groups, spec differences."""

from __future__ import annotations

import math
from typing import Any

import pytest

from server.evaluation.compare import compare, compare_markdown, spec_differences
from server.evaluation.summary import summarize
from tests.server.test_eval_plots import record, spec

Z = 1.959963984540054


def wilson(s: int, n: int) -> tuple[float, float]:
    """The Wilson score interval, written out here independently of harness.metrics."""
    p = s / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    half = Z / (1 + Z * Z / n) * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n))
    return centre - half, centre + half


def run(successes: int, n: int, wall: float, conditions: list[str] | None = None, **backend: Any) -> dict[str, Any]:
    conditions = conditions or ["base"]
    recs = [record("full", c, seed, "success" if seed < successes else "failed",
                   None if seed < successes else "grounding", wall=wall)
            for c in conditions for seed in range(n)]
    return summarize(spec(conditions, list(range(n)), **backend), recs)


def row(c: dict[str, Any], level: str, condition: str | None = None) -> dict[str, Any]:
    rows = [r for r in c["rows"] if r["level"] == level and r["condition"] == condition]
    assert len(rows) == 1, rows
    return rows[0]


def test_difference_and_newcombe_interval_by_hand() -> None:
    a, b = run(7, 10, wall=100.0), run(9, 10, wall=120.0)
    c = compare(a, b)
    overall = row(c, "overall")
    assert overall["a"]["successes"] == 7 and overall["b"]["successes"] == 9
    assert overall["difference"] == pytest.approx(0.2)
    (la, ua), (lb, ub) = wilson(7, 10), wilson(9, 10)
    assert (la, ua) == pytest.approx((0.3968, 0.8922), abs=1e-4)
    assert (lb, ub) == pytest.approx((0.5958, 0.9821), abs=1e-4)
    low = 0.2 - math.sqrt((0.9 - lb) ** 2 + (ua - 0.7) ** 2)
    high = 0.2 + math.sqrt((ub - 0.9) ** 2 + (0.7 - la) ** 2)
    assert overall["interval"] == pytest.approx([low, high], abs=1e-6)
    assert overall["interval"] == pytest.approx([-0.1598, 0.5141], abs=1e-3)
    assert overall["a"]["time_score"] == pytest.approx(42.0)  # 60 * 70 / 100
    assert overall["b"]["time_score"] == pytest.approx(45.0)  # 60 * 90 / 120
    assert overall["a"]["mean_wall_s"] == 100.0 and overall["b"]["mean_wall_s"] == 120.0
    swapped = row(compare(b, a), "overall")
    assert swapped["difference"] == pytest.approx(-0.2)
    assert swapped["interval"] == pytest.approx([-high, -low], abs=1e-6)
    levels = [r["level"] for r in c["rows"]]
    assert levels == ["task", "suite", "condition", "overall"]
    assert c["spec_differences"] == [] and c["comparable"]


def test_groups_missing_on_one_side_are_missing_not_zero() -> None:
    a = run(7, 10, wall=100.0)
    b = run(9, 10, wall=100.0, conditions=["base", "lan"])
    c = compare(a, b)
    lan = row(c, "condition", "lan")
    assert lan["a"] is None and lan["b"]["successes"] == 9
    assert lan["difference"] is None and lan["interval"] is None
    assert row(c, "condition", "base")["difference"] == pytest.approx(0.2)
    overall = row(c, "overall")
    assert overall["b"]["episodes"] == 20
    md = compare_markdown(a, b, "run-1", "run-2")
    lan_line = next(line for line in md.splitlines() if line.startswith("| full / lan |"))
    cells = [cell.strip() for cell in lan_line.strip("|").split("|")]
    assert cells[1] == "missing" and cells[2].startswith("90.0 % (9/10)") and cells[3] == "—", cells
    assert cells[4] == "missing" and cells[6] == "missing", cells


def test_spec_differences_are_listed() -> None:
    a = run(7, 10, wall=100.0)
    b = run(7, 8, wall=100.0, conditions=["base", "lan"], oracle_noise="wrong_target=0.2")
    diffs = {d["field"]: d for d in spec_differences(a, b)}
    assert set(diffs) == {"backend_label", "backend", "seeds", "conditions"}
    assert "noise none" in diffs["backend_label"]["a"] and "wrong_target" in diffs["backend_label"]["b"]
    assert diffs["backend"]["a"] == {"oracle_noise": ""} and diffs["backend"]["b"] == {"oracle_noise": "wrong_target=0.2"}
    assert diffs["seeds"]["a"] == list(range(10)) and diffs["seeds"]["b"] == list(range(8))
    assert diffs["conditions"] == {"field": "conditions", "a": ["base"], "b": ["base", "lan"]}
    c = compare(a, b)
    assert not c["comparable"]
    md = compare_markdown(a, b)
    assert "Warning" in md and "| seeds |" in md and "| backend_label |" in md


def test_backend_only_difference_is_comparable_and_incomplete_is_not() -> None:
    a = run(7, 10, wall=100.0)
    b = run(9, 10, wall=100.0, oracle_noise="premature_done=0.1")
    c = compare(a, b)
    assert [d["field"] for d in c["spec_differences"]] == ["backend_label", "backend"]
    assert c["comparable"]
    partial = {**b, "complete": False, "expected_episodes": 20}
    c = compare(a, partial)
    assert not c["comparable"]
    assert {"field": "complete", "a": "10 of 10", "b": "10 of 20"} in c["spec_differences"]


def test_markdown_prints_the_difference_with_its_interval() -> None:
    md = compare_markdown(run(7, 10, wall=100.0), run(9, 10, wall=120.0), "old", "new")
    assert md.startswith("# Comparison: old vs new")
    line = next(line for line in md.splitlines() if line.startswith("| full |"))
    assert "+20.0 pp [-16.0, +51.4]" in line, line
    assert "| 100.0 | 120.0 | 42.00 | 45.00 |" in line, line
    assert "## Overall" in md and "## Task" in md
