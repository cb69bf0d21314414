"""`motormind diagnose`: the diagnostic benchmark of paper section 2 (Table 1, appendix B).

- `diagnose build --out DIR [--per-capability 80] [--seed S]`: perception-oracle rollouts on
  LIBERO's base suites -> a dataset of image questions with privileged-evidence labels.
- `diagnose run DIR --backend NAME [--model M] [--base-url URL]`: asks every question through
  the VLM registry (the backend an episode would use) and writes the per-question answers, the
  scores and a Markdown table laid out like Table 1. `--backend oracle` is the label-reading
  diagnostic oracle (not a VLM: it reads the reference answers).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from server.commands.errors import CLIError


def register(sub: Any) -> None:
    diag = sub.add_parser("diagnose", help="build and run the VLM diagnostic benchmark (paper section 2)")
    dsub = diag.add_subparsers(dest="diagnose_command", required=True, metavar="{build,run}")
    b = dsub.add_parser("build", help="build a diagnostic dataset from perception-oracle rollouts")
    b.add_argument("--out", required=True, type=Path, help="dataset folder (its images are replaced)")
    b.add_argument("--per-capability", type=int, default=80, help="questions per capability (default 80)")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--tasks", nargs="+", help="task ids or suites (default: libero_goal, libero_spatial, libero_object)")
    b.add_argument("--per-episode", type=int, help="at most this many questions per capability from one episode")
    b.add_argument("--max-episodes", type=int)
    b.set_defaults(handler=cmd_build)
    r = dsub.add_parser("run", help="ask a dataset's questions through a VLM backend and score them")
    r.add_argument("dataset", type=Path)
    r.add_argument("--backend", default="oracle", help="a registered backend (oracle: the label-reading oracle)")
    r.add_argument("--model")
    r.add_argument("--base-url", help="openai: the server URL")
    r.add_argument("--image-max-side", type=int, default=512)
    r.add_argument("--out", type=Path, help="results folder (default DATASET/results/<backend>[-<model>])")
    r.add_argument("--limit", type=int, help="ask only the first N questions")
    r.set_defaults(handler=cmd_run)


def cmd_build(args: argparse.Namespace) -> int:
    if args.per_capability < 2:
        raise CLIError("--per-capability must be at least 2")
    from sim.diagnostics.build import build

    manifest = build(args.out, per_capability=args.per_capability, seed=args.seed, tasks=args.tasks,
                     per_episode=args.per_episode, max_episodes=args.max_episodes,
                     progress=lambda line: print(line, file=sys.stderr))
    print(f"wrote {sum(manifest.counts.values())} questions ({', '.join(f'{k} {v}' for k, v in manifest.counts.items())}) "
          f"from {manifest.episodes} episodes to {args.out} in {manifest.build_s:.1f} s")
    for cap, labels in manifest.label_counts.items():
        print(f"  {cap}: " + ", ".join(f"{k}={v}" for k, v in sorted(labels.items())))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from harness.diagnostics.answerers import DiagnosticOracleEnv
    from harness.diagnostics.questions import Dataset
    from harness.diagnostics.run import run, write_results
    from server.backend_spec import BackendSpec

    try:
        dataset = Dataset.load(args.dataset)
    except FileNotFoundError as err:
        raise CLIError(str(err)) from None
    if args.limit:
        dataset = Dataset(dataset.root, dataset.questions[: args.limit])
    spec = BackendSpec(name=args.backend, model=args.model, base_url=args.base_url, image_max_side=args.image_max_side)
    vlm = spec.build(DiagnosticOracleEnv(dataset))
    model = args.model or ("label-reading oracle" if args.backend == "oracle" else spec.label())
    records, result = run(dataset, vlm, model=model)
    out = args.out or dataset.root / "results" / (args.backend + (f"-{args.model}" if args.model else "")).replace("/", "_")
    paths = write_results(out, records, result)
    print(paths["table"].read_text(encoding="utf-8"), end="")
    print(f"\n{len(records)} questions; answers: {paths['answers']}; table: {paths['table']}")
    return 0
