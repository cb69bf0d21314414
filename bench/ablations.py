"""Ablation table with the noisy oracle (ORACLE backend: simulator state, not a VLM).

50 seeded episodes across the pick-and-place tasks (seed i runs task i mod N) per configuration,
with injected errors `wrong_target=0.2,premature_done=0.1` by default. The oracle runs in its
default perception mode: its Locator boxes segmentation renders (a `wrong_target` error boxes a
distractor for a whole attempt) and its Executor acts only on the harness's triangulated target
estimate and the measured robot state; Planner, Verifier, Monitors and Memory use ground truth. Prints success, mean wall
time and the paper's time score (60 * success% / mean wall s, pp/min), and the failure reasons.
Run: `.venv/bin/python bench/ablations.py [--episodes 50] [--workers 2]`.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from server.evaluation import ABLATION_CONFIGS, ablation_table


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--noise", default="wrong_target=0.2,premature_done=0.1")
    p.add_argument("--latency-ms", type=float, default=0.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--configs", default=",".join(ABLATION_CONFIGS),
                   help="comma-separated subset of " + ", ".join(ABLATION_CONFIGS))
    args = p.parse_args(argv)
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    t0 = time.time()

    def progress(done: int, total: int, summary: dict[str, Any]) -> None:
        outcome = "success" if summary["success"] else f"failure ({summary['failure']})"
        print(f"[{done}/{total} {time.time() - t0:5.0f} s] {summary['config']:<13} seed {summary['seed']:>3} "
              f"{summary['task']}: {outcome}", file=sys.stderr, flush=True)

    try:
        table, _ = ablation_table(list(range(args.episodes)), configs, args.noise, args.latency_ms, args.workers,
                                  progress=progress)
    except ValueError as err:
        sys.exit(str(err))
    print(f"ORACLE backend (perception mode; simulator state, not a VLM), noise {args.noise}, latency {args.latency_ms:g} ms, "
          f"{args.episodes} episodes per configuration ({time.time() - t0:.0f} s, {args.workers} workers)")
    print(f"{'configuration':<15} {'success':>8} {'wall s':>8} {'time score':>11} {'cycles':>7} {'calls':>6}  failures")
    for name, agg in table.items():
        fails = ", ".join(f"{k}={v}" for k, v in sorted(agg.failures.items())) or "-"
        print(f"{name:<15} {agg.success_pct:7.1f}% {agg.mean_wall_s:8.2f} {agg.time_score:11.1f} "
              f"{agg.mean_cycles:7.1f} {agg.mean_vlm_calls:6.1f}  {fails}")


if __name__ == "__main__":
    main()
