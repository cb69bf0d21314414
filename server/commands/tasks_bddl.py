"""`motormind tasks import-bddl FILE...`: read LIBERO BDDL files and print what MotorMind maps
them to (instruction, objects and fixtures with their models, placement regions in the xArm6
base frame, the goal). A file that cannot be read or mapped prints one line, exit code 2."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def register(tasks_sub: Any) -> None:
    p = tasks_sub.add_parser("import-bddl", help="read LIBERO BDDL files and print what they map to")
    p.add_argument("files", nargs="+", metavar="FILE", help="BDDL files (e.g. sim/tasks/bddl/libero_goal/*.bddl)")
    p.add_argument("--json", action="store_true", help="print a JSON list, one object per file")
    p.add_argument("--suite", dest="bddl_suite", default=None,
                   help="the LIBERO suite whose layout transform applies (default: the file's folder name)")
    p.set_defaults(handler=cmd_import_bddl)


def cmd_import_bddl(args: argparse.Namespace) -> int:
    from sim.bddl import BddlError, load_bddl
    from sim.bddl.mapping import map_problem

    mapped = []
    failed = 0
    for path in args.files:
        try:
            mapped.append(map_problem(load_bddl(path), suite=args.bddl_suite))
        except BddlError as err:
            print(f"error: {err}", file=sys.stderr)
            failed += 1
    if args.json:
        print(json.dumps([m.describe() for m in mapped]))
    else:
        for i, m in enumerate(mapped):
            if i:
                print()
            print(summary(m.describe()))
    return 2 if failed else 0


def summary(d: dict[str, Any]) -> str:
    """The text summary of one mapped file (`MappedTask.describe()`)."""
    def inst(items: list[dict[str, str]]) -> str:
        return ", ".join(f"{i['name']} ({i['category']} -> {i['model']})" for i in items) or "-"

    placed = {p["where"]: p["instance"] for p in d["placements"]}
    lines = [f"{d['source']}  [{d['suite'] or 'no suite'}, {d['arena']}]",
             f"  instruction: {d['instruction']}",
             f"  objects:  {inst(d['objects'])}",
             f"  fixtures: {inst(d['fixtures'])}",
             f"  transform: {d['transform']['text']}; reach margin {d['reach']['margin_mm']} mm "
             f"({d['reach']['min_mm']:g}..{d['reach']['max_mm']:g} mm from the base)",
             "  regions (base frame, mm):"]
    for r in d["regions"]:
        cx, cy = r["centers_mm"][0]
        hx, hy = r["half_sizes_mm"][0]
        yaw = "" if r["object_yaw_deg"] is None else f", yaw {r['object_yaw_deg'][0]:g}..{r['object_yaw_deg'][1]:g} deg"
        who = f"  <- {placed[r['name']]}" if r["name"] in placed else ("" if r["used"] else "  (unused)")
        if r["reach_margin_mm"] < 0:
            who += f" OUT OF REACH by {-r['reach_margin_mm']:g} mm"
        lines.append(f"    {r['name']:<40} centre ({cx:.0f}, {cy:.0f}) +-({hx:.0f}, {hy:.0f}){yaw}{who}")
    if d["fixture_regions"]:
        lines.append("  fixture regions: " + ", ".join(f"{f['name']} ({f['role']})" for f in d["fixture_regions"]))
    others = [p for p in d["placements"] if p["where_kind"] != "workspace_region"]
    if others:
        lines.append("  placed on/in: " + ", ".join(f"{p['instance']} {p['relation']} {p['where']}" for p in others))
    if d["init_states"]:
        lines.append("  initial state: " + ", ".join(f"{s['predicate']} {s['subject']}" for s in d["init_states"]))
    lines.append(f"  goal: {d['goal_text']}")
    if d["dropped_regions"]:
        lines.append("  dropped (undeclared target, unused): " + ", ".join(d["dropped_regions"]))
    return "\n".join(lines)
