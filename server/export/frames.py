"""An episode's stored keyframes as observations (all cameras at one sim time), and their
resampling onto the dataset's fixed frame rate."""

from __future__ import annotations

import math
from dataclasses import dataclass

from sqlalchemy import select

from server.store import FrameRow, Store

_EPS = 1e-6


@dataclass(frozen=True)
class StoredObservation:
    """One instant's frames: camera -> the stored frame's (seq, row id)."""

    t_sim: float
    frames: dict[str, tuple[int, int]]


def stored_observations(store: Store, episode_id: str, cameras: list[str] | None = None) -> list[StoredObservation]:
    """The episode's instants that have a frame of every camera (of `cameras`, default: all the
    cameras it stored), in sim-time order; of several frames of one camera at one instant, the first."""
    with store.session() as s:
        rows = s.execute(select(FrameRow.id, FrameRow.seq, FrameRow.camera, FrameRow.t_sim)
                         .where(FrameRow.episode_id == episode_id).order_by(FrameRow.t_sim, FrameRow.seq)).all()
    names = sorted({r.camera for r in rows}) if cameras is None else list(cameras)
    by_t: dict[float, dict[str, tuple[int, int]]] = {}
    for r in rows:
        if r.camera in names:
            by_t.setdefault(round(float(r.t_sim), 6), {}).setdefault(r.camera, (r.seq, r.id))
    return [StoredObservation(t, f) for t, f in sorted(by_t.items()) if len(f) == len(names)]


def frame_jpegs(store: Store, ids: list[int]) -> dict[int, bytes]:
    with store.session() as s:
        return {i: bytes(j) for i, j in s.execute(select(FrameRow.id, FrameRow.jpeg).where(FrameRow.id.in_(ids)))}


def resample(observations: list[StoredObservation], fps: int) -> list[StoredObservation]:
    """The observation shown at each point of an `fps` grid from the first observation to the
    last: the latest one at or before that point. A recording at `fps` (`record_frames_hz`) has
    one exactly at every point; sparser keyframes are repeated."""
    if not observations:
        return []
    t0, t_end = observations[0].t_sim, observations[-1].t_sim
    n = math.floor((t_end - t0) * fps + _EPS) + 1
    out: list[StoredObservation] = []
    j = 0
    for k in range(n):
        t = t0 + k / fps
        while j + 1 < len(observations) and observations[j + 1].t_sim <= t + _EPS:
            j += 1
        out.append(observations[j])
    return out
