"""A paired evaluation's files beside the ordinary ones in the evaluation's folder.

    DIR/snapshots/KEY.snap          a baseline episode's cycle snapshots, one record per cycle
    DIR/forks.jsonl                 one record per finished fork (its key: the baseline's @cycle)
    DIR/events/KEY@CYCLE.jsonl.gz   a fork's event log (the baseline's files, named by the fork key)
    DIR/paired.json, DIR/paired.md  the pairs, the per-decision table and McNemar's test

A `.snap` file is records of [cycle: uint32][length: uint32][snapshot: length bytes] (big-endian;
each snapshot is `sim.episode_snapshot.encode`'s self-describing blob).
"""

from __future__ import annotations

import gzip
import json
import os
import struct
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from server.evaluation.spec import stem_of

_RECORD = struct.Struct(">II")


class PairedFiles:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()

    def snapshot_file(self, key: str) -> Path:
        return self.path / "snapshots" / f"{stem_of(key)}.snap"

    @property
    def forks_file(self) -> Path:
        return self.path / "forks.jsonl"

    # ---- snapshots ------------------------------------------------------------------------
    def write_snapshots(self, key: str, blobs: Iterable[tuple[int, bytes]]) -> None:
        path = self.snapshot_file(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        with tmp.open("wb") as f:
            for cycle, blob in blobs:
                f.write(_RECORD.pack(cycle, len(blob)) + blob)
        tmp.replace(path)

    def snapshots(self, key: str) -> dict[int, bytes]:
        """A baseline episode's snapshots by cycle (empty when it has none)."""
        path = self.snapshot_file(key)
        if not path.exists():
            return {}
        data, out, i = path.read_bytes(), {}, 0
        while i + _RECORD.size <= len(data):
            cycle, n = _RECORD.unpack_from(data, i)
            out[cycle] = data[i + _RECORD.size:i + _RECORD.size + n]
            i += _RECORD.size + n
        return out

    # ---- forks ----------------------------------------------------------------------------
    def append_fork(self, result: Mapping[str, Any]) -> None:
        """Store one finished fork: its events, then its record line (durably)."""
        record = result["record"]
        with self._lock:
            events = self.path / "events" / f"{stem_of(record['key'])}.jsonl.gz"
            events.parent.mkdir(parents=True, exist_ok=True)
            with gzip.open(events, "wt") as f:
                for event in result["events"]:
                    f.write(json.dumps(event) + "\n")
            with self.forks_file.open("a") as f:
                f.write(json.dumps(record) + "\n")
                f.flush()
                os.fsync(f.fileno())

    def fork_records(self) -> list[dict[str, Any]]:
        """Finished forks, by key (the latest record of a key; a torn last line is ignored)."""
        if not self.forks_file.exists():
            return []
        out: dict[str, dict[str, Any]] = {}
        for line in self.forks_file.read_text().splitlines():
            try:
                record = json.loads(line)
            except ValueError:
                continue
            out[record["key"]] = record
        return list(out.values())
