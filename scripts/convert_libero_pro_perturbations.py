"""Convert LIBERO-PRO's perturbation definitions (five YAML files) into sim/perturb/data/*.json.

    python scripts/convert_libero_pro_perturbations.py [--reference DIR] [--check]

DIR is the LIBERO-PRO reference copy (default: ../shared/reference/libero-pro beside the repo),
holding `perturbations/ood_*.yaml` and `LICENSE`. The script writes one JSON file per condition
and LIBERO-PRO's LICENSE into sim/perturb/data/; `--check` only compares and exits 1 when the
shipped files differ. PyYAML is needed here only (it is no run-time dependency of the project).

What it changes, nothing else: every entry keeps LIBERO-PRO's order and words; a task goal whose
parentheses do not balance (LIBERO-PRO ships two as `(On a b))`) loses the closing parentheses
that close nothing and keeps the published text in `goal_as_published`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_REFERENCE = ROOT.parent / "shared" / "reference" / "libero-pro"
OUT = ROOT / "sim" / "perturb" / "data"
SUITES = ("libero_goal", "libero_spatial", "libero_object")
SOURCES = {  # condition -> LIBERO-PRO file
    "lan": "ood_language.yaml",
    "object": "ood_object.yaml",
    "swap": "ood_spatial_relation.yaml",
    "task": "ood_task.yaml",
    "environment": "ood_environment.yaml",
}


def repair_parentheses(text: str) -> str:
    """Drop every ')' that closes nothing; refuse a '(' that is never closed."""
    out, depth = [], 0
    for ch in text:
        if ch == ")":
            if depth == 0:
                continue
            depth -= 1
        elif ch == "(":
            depth += 1
        out.append(ch)
    if depth:
        raise SystemExit(f"goal {text!r}: {depth} '(' never closed; fix it by hand")
    return "".join(out).strip()


def _strings(value: Any, where: str) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v.strip() for v in value):
        raise SystemExit(f"{where}: expected a list of non-empty strings, found {value!r}")
    return [v.strip() for v in value]


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict) or not value:
        raise SystemExit(f"{where}: expected a non-empty mapping, found {value!r}")
    return value


def convert_task_entry(stem: str, raw: Any) -> list[dict[str, Any]]:
    out = []
    for instruction, spec in _mapping(raw, stem).items():
        spec = _mapping(spec, f"{stem}: {instruction}")
        goal = str(spec["goal"]).strip()
        entry: dict[str, Any] = {"language": str(instruction).strip(), "goal": repair_parentheses(goal),
                                 "obj_of_interest": _strings(spec.get("obj_of_interest") or [], f"{stem} interest")}
        if entry["goal"] != goal:
            entry["goal_as_published"] = goal
        out.append(entry)
    return out


def convert(kind: str, data: Any) -> dict[str, dict[str, Any]]:
    suites: dict[str, dict[str, Any]] = {}
    for suite in SUITES:
        tasks = _mapping(_mapping(data, kind).get(suite), f"{kind}: {suite}")
        conv: dict[str, Any] = {}
        for stem, raw in tasks.items():
            where = f"{SOURCES[kind]}: {suite}/{stem}"
            if kind in ("lan", "environment"):
                conv[stem] = _strings(raw, where)
            elif kind in ("object", "swap"):
                conv[stem] = {str(k): _strings(v, f"{where}/{k}") for k, v in _mapping(raw, where).items()}
            else:
                conv[stem] = convert_task_entry(where, raw)
        suites[suite] = conv
    return suites


def render(kind: str, suites: dict[str, dict[str, Any]]) -> str:
    doc = {"condition": kind, "source": f"LIBERO-PRO perturbations/{SOURCES[kind]}", "suites": suites}
    return json.dumps(doc, indent=1, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", type=Path, default=DEFAULT_REFERENCE)
    ap.add_argument("--check", action="store_true", help="compare with the shipped files, write nothing")
    args = ap.parse_args(argv)
    ref: Path = args.reference
    files = {OUT / f"{kind}.json": render(kind, convert(kind, yaml.safe_load(
        (ref / "perturbations" / src).read_text(encoding="utf-8")))) for kind, src in SOURCES.items()}
    stale = [p for p, text in files.items() if not p.is_file() or p.read_text(encoding="utf-8") != text]
    if args.check:
        for p in stale:
            print(f"differs: {p.relative_to(ROOT)}")
        return 1 if stale else 0
    OUT.mkdir(parents=True, exist_ok=True)
    for p, text in files.items():
        p.write_text(text, encoding="utf-8")
        print(f"wrote {p.relative_to(ROOT)}")
    shutil.copyfile(ref / "LICENSE", OUT / "LICENSE")
    return 0


if __name__ == "__main__":
    sys.exit(main())
