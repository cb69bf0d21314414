"""`motormind export`: stored episodes (by id, or a whole job) -> a dataset (docs/export.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from server.commands.errors import CLIError


def register(sub: Any) -> None:
    p = sub.add_parser("export", help="write stored episodes as a dataset (LeRobot v3.0)")
    p.add_argument("episodes", nargs="*", metavar="EPISODE_ID", help="episodes to export, in this order")
    p.add_argument("--job", metavar="ID", help="export the job's episodes (the latest attempt of each, in batch order)")
    p.add_argument("--format", default="lerobot", choices=("lerobot",), help="dataset format (default lerobot)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="the dataset's root directory")
    p.add_argument("--fps", type=int, help="frame rate (default: the job's record_frames_hz, else 10)")
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
    p.add_argument("--check", action="store_true", help="check the written dataset against the format")
    p.add_argument("--data-dir", type=Path, help="data directory (default ./.motormind)")
    p.add_argument("--db", help="database URL (default: SQLite in the data directory)")
    p.set_defaults(handler=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    from server.commands.serve import cli_store, settings_from
    from server.export import ExportError, export_lerobot
    from server.export.check import check_dataset

    if bool(args.episodes) == bool(args.job):
        raise CLIError("give episode ids or --job ID (one of them)")
    settings = settings_from(args)
    with cli_store(settings) as store:
        ids, fps = list(args.episodes), args.fps
        if args.job:
            job = store.get_job(args.job)
            if job is None:
                raise CLIError(f"no job {args.job!r} in the store")
            ids = [e.id for e in store.latest_attempts(job.id)]
            fps = fps or job.spec.get("record_frames_hz")
        try:
            summary = export_lerobot(store, ids, args.out, int(fps or 10), overwrite=args.overwrite)
        except ExportError as err:
            raise CLIError(str(err)) from None
    for ep in summary.episodes:
        print(f"episode {ep['index']}: {ep['id']}, {ep['length']} frames ({ep['stored_observations']} stored "
              "observations)")
    for ep_id in summary.skipped:
        print(f"skipped {ep_id}: no stored frames", file=sys.stderr)
    print(f"wrote {len(summary.episodes)} episodes, {summary.total_frames} frames at {summary.fps} fps, cameras "
          f"{', '.join(summary.cameras)}: LeRobot v3.0 dataset in {summary.root}")
    if args.check:
        problems = check_dataset(summary.root)
        for p in problems:
            print(f"check: {p}", file=sys.stderr)
        if problems:
            return 1
        print("check: the dataset matches the LeRobot v3.0 format")
    return 0
