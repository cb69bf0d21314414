"""One executor cycle's snapshot of a simulated episode, and its compact binary form.

An `EpisodeSnapshot` is what a fork needs to continue the episode from the top of that cycle:
the harness's state (`harness.snapshot.HarnessSnapshot`), the physics (`sim.snapshot`), the
task's own state (the goal in force, the interventions' triggers, seeded generator and firings,
the staged-goal watch, the conveyor) and the backend's memory when the backend is the oracle.

`encode` makes one self-contained blob per cycle: a 6-byte magic and a format byte, then zlib of
the length of a JSON header, the header and the float64 state vector. Measured on the pick-place
and LIBERO scenes with the oracle: 5-7 kB a cycle, of which the oracle's Mersenne Twister state is
2.5 kB, the MuJoCo state about 1 kB (1.9-2.7 kB raw) and the harness's state 1-2 kB (it grows with
the episode's motion log).
"""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import dataclass
from typing import Any

from harness.snapshot import HarnessSnapshot
from sim.snapshot import PhysicsState, SnapshotError

MAGIC = b"MMSNAP"
FORMAT = 1


@dataclass(frozen=True)
class EpisodeSnapshot:
    harness: HarnessSnapshot
    physics: PhysicsState
    task: dict[str, Any]
    backend: dict[str, Any] | None = None
    """The oracle's memory (`OracleVLM.state`); None for other backends."""

    @property
    def cycle(self) -> int:
        return self.harness.cycle

    @property
    def seq(self) -> int:
        return self.harness.seq

    @property
    def t_sim(self) -> float:
        return self.physics.t_sim


def encode(snap: EpisodeSnapshot, level: int = 9) -> bytes:
    header = json.dumps({"harness": snap.harness.model_dump(mode="json"), "physics": snap.physics.header(),
                         "task": snap.task, "backend": snap.backend}, separators=(",", ":"),
                        allow_nan=False).encode()
    body = struct.pack(">I", len(header)) + header + snap.physics.values
    return MAGIC + bytes([FORMAT]) + zlib.compress(body, level)


def decode(blob: bytes) -> EpisodeSnapshot:
    """The snapshot in `blob` (`SnapshotError` for anything else)."""
    if blob[:len(MAGIC)] != MAGIC or len(blob) <= len(MAGIC):
        raise SnapshotError("not a MotorMind cycle snapshot")
    if blob[len(MAGIC)] != FORMAT:
        raise SnapshotError(f"cycle snapshot format {blob[len(MAGIC)]} is not {FORMAT} (written by another version)")
    try:
        body = zlib.decompress(blob[len(MAGIC) + 1:])
        (n,) = struct.unpack(">I", body[:4])
        header = json.loads(body[4:4 + n])
        values = body[4 + n:]
        harness = HarnessSnapshot.model_validate(header["harness"])
    except (zlib.error, struct.error, ValueError, KeyError) as err:
        raise SnapshotError(f"unreadable cycle snapshot: {err}") from None
    return EpisodeSnapshot(harness, PhysicsState.from_header(header["physics"], values), header["task"],
                           header.get("backend"))
