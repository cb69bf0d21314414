"""Progress of a running evaluation: a live status line on a terminal, one line per episode otherwise.

The live line shows episodes done/total, the running success rate with its Wilson interval,
the episode just finished and an estimate of the time left; `--quiet` or a non-terminal stream
gets one plain line per finished episode instead (for logs and CI).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any, TextIO

from harness.metrics import wilson_interval


class Progress:
    def __init__(self, total: int, stream: TextIO | None = None, live: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty() if live is None else live
        self.total, self.done, self.ok = total, 0, 0
        self.started = time.monotonic()
        self.ran = 0
        self._width = 0

    def seed(self, records: Sequence[Mapping[str, Any]]) -> None:
        """Count the records a resumed run already holds."""
        self.done += len(records)
        self.ok += sum(1 for r in records if r.get("success"))

    def line(self, record: Mapping[str, Any]) -> str:
        low, high = wilson_interval(self.ok, self.done)
        elapsed = time.monotonic() - self.started
        left = (elapsed / self.ran) * (self.total - self.done) if self.ran else 0.0
        outcome = "success" if record["success"] else f"failure ({record.get('taxonomy') or record.get('failure')})"
        return (f"[{self.done}/{self.total}] success {self.ok}/{self.done} = {100 * self.ok / max(1, self.done):.0f}% "
                f"[{100 * low:.0f}, {100 * high:.0f}] | {record['config']} {record['condition']} {record['task']} "
                f"seed {record['seed']}: {outcome} in {record['wall_time_s']:.1f} s | left ~{_duration(left)}")

    def update(self, record: Mapping[str, Any]) -> None:
        self.done += 1
        self.ran += 1
        self.ok += 1 if record["success"] else 0
        text = self.line(record)
        if self.live:
            pad = max(0, self._width - len(text))
            self.stream.write("\r" + text + " " * pad)
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.live and self._width:
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    seconds = int(seconds)
    if seconds >= 3600:
        return f"{seconds // 3600} h {seconds % 3600 // 60:02d} min"
    if seconds >= 60:
        return f"{seconds // 60} min {seconds % 60:02d} s"
    return f"{seconds} s"
