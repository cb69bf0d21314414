"""An evaluation's folder: its specification, one JSON line per finished episode (appended and
flushed as each ends, so an interrupted run can `--resume`), each episode's kept events, and the
files made from them (CSV, summary, Markdown report, plots).

    DIR/spec.json            the EvalSpec, the skipped (condition, task) pairs, the version
    DIR/episodes.jsonl       one record per finished episode, in completion order
    DIR/events/KEY.jsonl.gz  its event log, without the 3D mirror's pose stream
    DIR/episodes.csv, DIR/summary.json, DIR/report.md, DIR/plots/*.png
"""

from __future__ import annotations

import csv
import gzip
import json
import os
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from harness.events import Event
from server.evaluation.records import CSV_FIELDS, counted, csv_row
from server.evaluation.spec import EpisodeJob, EvalSpec


class EvalDirError(ValueError):
    """The folder cannot hold this evaluation (another one is there, or its files are unreadable)."""


class EvalDir:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()

    @property
    def spec_file(self) -> Path:
        return self.path / "spec.json"

    @property
    def episodes_file(self) -> Path:
        return self.path / "episodes.jsonl"

    def events_file(self, job: EpisodeJob | str) -> Path:
        stem = job.file_stem if isinstance(job, EpisodeJob) else job
        return self.path / "events" / f"{stem}.jsonl.gz"

    # ---- the specification ---------------------------------------------------------------
    def start(self, spec: EvalSpec, skipped: list[dict[str, str]], resume: bool) -> None:
        """Claim the folder for `spec`. A folder with episodes needs `resume`, and then the same spec."""
        if self.episodes_file.exists() and self.episodes_file.stat().st_size > 0 and not resume:
            raise EvalDirError(f"{self.path} already holds an evaluation; pass --resume to continue it, "
                               "or choose another --out")
        if resume and self.spec_file.exists():
            stored = self.load_spec()
            if stored.model_dump(mode="json") != spec.model_dump(mode="json"):
                raise EvalDirError(f"{self.path} holds a different evaluation; --resume continues the same "
                                   "specification (run `motormind eval --resume --out DIR` to take it from the folder)")
        (self.path / "events").mkdir(parents=True, exist_ok=True)
        self._cut_torn_tail()
        from server.version import version_info

        doc = {"spec": spec.model_dump(mode="json"), "skipped": skipped, "motormind": version_info()}
        self.spec_file.write_text(json.dumps(doc, indent=2) + "\n")

    def _cut_torn_tail(self) -> None:
        """Drop a last line an interrupted write left without its newline, so appends stay whole."""
        if not self.episodes_file.exists():
            return
        data = self.episodes_file.read_bytes()
        if data and not data.endswith(b"\n"):
            self.episodes_file.write_bytes(data[: data.rfind(b"\n") + 1])

    def load_spec(self) -> EvalSpec:
        try:
            doc = json.loads(self.spec_file.read_text())
            return EvalSpec.model_validate(doc["spec"])
        except FileNotFoundError:
            raise EvalDirError(f"{self.path} holds no evaluation (no spec.json)") from None
        except (ValueError, KeyError) as err:
            raise EvalDirError(f"{self.spec_file} is not a readable specification: {err}") from None

    def skipped(self) -> list[dict[str, str]]:
        try:
            return list(json.loads(self.spec_file.read_text()).get("skipped") or [])
        except (FileNotFoundError, ValueError):
            return []

    # ---- episodes ------------------------------------------------------------------------
    def records(self) -> list[dict[str, Any]]:
        """The finished episodes' records; a torn last line (an interrupted write) is ignored.
        A key recorded twice (a resumed run) counts once, by its latest record."""
        if not self.episodes_file.exists():
            return []
        out: dict[str, dict[str, Any]] = {}
        lines = self.episodes_file.read_text().splitlines()
        for i, line in enumerate(lines):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except ValueError:
                if i == len(lines) - 1:
                    continue
                raise EvalDirError(f"{self.episodes_file}: line {i + 1} is not JSON") from None
            out[record["key"]] = record
        return list(out.values())

    def append(self, result: Mapping[str, Any], job: EpisodeJob) -> None:
        """Store one finished episode: its events first, then its record line (durably)."""
        with self._lock:
            with gzip.open(self.events_file(job), "wt") as f:
                for event in result["events"]:
                    f.write(json.dumps(event) + "\n")
            with self.episodes_file.open("a") as f:
                f.write(json.dumps(result["record"]) + "\n")
                f.flush()
                os.fsync(f.fileno())

    def events(self, job: EpisodeJob | str) -> list[Event]:
        path = self.events_file(job)
        if not path.exists():
            return []
        with gzip.open(path, "rt") as f:
            return [Event.model_validate_json(line) for line in f if line.strip()]

    # ---- made files ----------------------------------------------------------------------
    def write_csv(self, records: Iterable[Mapping[str, Any]], include_assisted: bool) -> Path:
        path = self.path / "episodes.csv"
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(CSV_FIELDS))
            w.writeheader()
            for r in sorted(records, key=lambda r: r["key"]):
                row = csv_row(r)
                row["counted"] = counted(r, include_assisted)
                w.writerow(row)
        return path

    def write_json(self, name: str, doc: Any) -> Path:
        path = self.path / name
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
        tmp.replace(path)
        return path
