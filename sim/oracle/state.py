"""The oracle's memory between calls, as JSON-ready data, for cycle snapshots and forks.

What an `OracleVLM` remembers from one call to the next decides its next answers as much as the
scene does: its seeded error stream, the approach it chose, the fixed-view boxes it located, where
its last grasp closed, the recipes its fixture and rack skills are playing out, the Scene Monitor's
baseline and the injected-error counts. A fork with the oracle restores all of it, so its answers
from the snapshot on are those the original would have given in the same scene.
"""

from __future__ import annotations

import base64
import random
from typing import Any

import numpy as np

from sim.oracle.fixture_policy import FixtureExecutor, _Run
from sim.oracle.rack_skill import RackExecutor
from sim.oracle.roles import SceneWatch


def plain(value: Any) -> Any:
    """JSON-ready: arrays and tuples as lists, numpy scalars as Python numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    return value


def rng_state(rng: random.Random) -> list[Any]:
    """The Mersenne Twister's 625 words packed as base64 (2.5 kB: most of an oracle snapshot)."""
    version, internal, gauss = rng.getstate()
    return [version, base64.b64encode(np.asarray(internal, dtype="<u4").tobytes()).decode(), gauss]


def set_rng_state(rng: random.Random, state: list[Any]) -> None:
    words = np.frombuffer(base64.b64decode(state[1]), dtype="<u4")
    rng.setstate((int(state[0]), tuple(int(v) for v in words), state[2]))


def fixtures_state(f: FixtureExecutor) -> dict[str, Any]:
    run = f._run
    return {"run": None if run is None else {"key": list(run.key), "what": run.what, "cmds": plain(run.cmds),
                                             "next": run.next},
            "opened": {k: plain(v) for k, v in f.opened.items()},
            "grip_side": None if f.grip_side is None else plain(f.grip_side), "notes": list(f.notes)}


def restore_fixtures(f: FixtureExecutor, s: dict[str, Any]) -> None:
    run = s["run"]
    f._run = None if run is None else _Run((run["key"][0], run["key"][1]), run["what"], run["cmds"], run["next"])
    f.opened = {k: np.asarray(v, dtype=float) for k, v in s["opened"].items()}
    f.grip_side = None if s["grip_side"] is None else np.asarray(s["grip_side"], dtype=float)
    f.notes = list(s["notes"])


def rack_state(r: RackExecutor) -> dict[str, Any]:
    return {"cmds": plain(r._cmds), "next": r._next, "notes": list(r.notes)}


def restore_rack(r: RackExecutor, s: dict[str, Any]) -> None:
    r._cmds, r._next, r.notes = list(s["cmds"]), int(s["next"]), list(s["notes"])


def watch_state(w: SceneWatch) -> dict[str, Any]:
    return {"seen": {k: list(v) for k, v in w._seen.items()}, "motions": w._motions}


def restore_watch(w: SceneWatch, s: dict[str, Any]) -> None:
    w._seen = {k: (float(v[0]), float(v[1])) for k, v in s["seen"].items()}
    w._motions = int(s["motions"])
