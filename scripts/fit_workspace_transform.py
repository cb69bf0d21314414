"""Search the rigid transform (yaw about LIBERO's workspace origin, then a shift) that fits a
LIBERO suite's table layout into the xArm6's tool-down reach with the widest margin.

    python scripts/fit_workspace_transform.py libero_goal
    python scripts/fit_workspace_transform.py libero_goal --yaw -36:-24:1 --dx 500:560:5 --dy -190:-130:5

The margin of a layout is the smallest distance, over every region its files use, of a region
corner (or, for a fixture's region, a point the gripper must reach on the fixture: the stove's
knob, the cabinet's handles pulled out; `sim.bddl.mapping.FIXTURE_REACH_POINTS_MM`) inside the
safety envelope and the reach annulus. Prints the best candidates; the chosen one goes into
`sim/bddl/mapping.py` by hand, with its reason.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sim.bddl.mapping import SUITES, WorkspaceTransform, map_problem, transform_for  # noqa: E402
from sim.bddl.model import BddlProblem  # noqa: E402
from sim.bddl.parser import load_bddl  # noqa: E402


def _range(text: str) -> list[float]:
    lo, hi, step = (float(v) for v in text.split(":"))
    n = int(round((hi - lo) / step))
    return [lo + i * step for i in range(n + 1)]


def worst_region(problems: list[BddlProblem], suite: str, t: WorkspaceTransform) -> tuple[float, str]:
    """(margin mm, region name) of the used region that fits worst under `t`."""
    worst = (math.inf, "")
    for p in problems:
        for r in map_problem(p, suite=suite, transform=t, refuse_unreachable=False).regions:
            if r.used and r.reach_margin_mm < worst[0]:
                worst = (r.reach_margin_mm, r.name)
    return worst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("suite", choices=SUITES)
    ap.add_argument("--yaw", default="-40:20:2.5", help="LO:HI:STEP degrees (default -40:20:2.5)")
    ap.add_argument("--dx", default="400:700:10", help="LO:HI:STEP mm (default 400:700:10)")
    ap.add_argument("--dy", default="-200:200:10", help="LO:HI:STEP mm (default -200:200:10)")
    ap.add_argument("--top", type=int, default=8, help="how many candidates to print")
    a = ap.parse_args(argv)
    problems = [load_bddl(f) for f in sorted((ROOT / "sim/tasks/bddl" / a.suite).glob("*.bddl"))]
    arena = map_problem(problems[0], suite=a.suite, refuse_unreachable=False).arena
    current = transform_for(arena, a.suite)
    m, region = worst_region(problems, a.suite, current)
    print(f"{a.suite}: {len(problems)} files; current transform ({current.describe()}): margin {m:.1f} mm ({region})")
    grid = [(y, x, z) for y in _range(a.yaw) for x in _range(a.dx) for z in _range(a.dy)]
    print(f"searching {len(grid)} transforms ...", flush=True)
    scored = []
    for i, (yaw, dx, dy) in enumerate(grid):
        m, region = worst_region(problems, a.suite, WorkspaceTransform(yaw, dx, dy))
        scored.append((m, yaw, dx, dy, region))
        if (i + 1) % 2000 == 0:
            print(f"  {i + 1}/{len(grid)}", flush=True)
    scored.sort(key=lambda s: -s[0])
    print("margin_mm  yaw_deg  dx_mm  dy_mm  worst region")
    for m, yaw, dx, dy, region in scored[: a.top]:
        print(f"{m:9.1f}  {yaw:7g}  {dx:5g}  {dy:5g}  {region}")
    return 0 if scored and scored[0][0] >= 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
