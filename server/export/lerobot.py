"""Stored episodes -> a LeRobot dataset (codebase v3.0, the format of LeRobot 0.4 releases).

Layout (docs/export.md): `meta/info.json`, `meta/stats.json`, `meta/tasks.parquet`,
`meta/episodes/chunk-000/file-000.parquet` (one row per episode), `data/chunk-000/file-000.parquet`
(one row per frame, all episodes), `videos/observation.images.<camera>/chunk-CCC/file-FFF.mp4`
(one file per camera per episode: file = episode % 1000, chunk = episode // 1000). Frames are the
episode's stored keyframes resampled onto the `fps` grid (`frames.resample`); per-frame state and
action come from its events (`features`).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harness.events import EVENT_KINDS, EpisodeStartPayload, Event
from server.export.features import Timeline, feature_spec
from server.export.frames import StoredObservation, frame_jpegs, resample, stored_observations
from server.export.tables import arrow_type, feature_stats, image_stats, write_table, write_tasks
from server.export.video import decode_jpeg, video_info, write_video
from server.store import Store

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
_NEEDED = ("episode_start", "scene_poses", "proposal", "action_start", "action_end")
_SKIP = tuple(k for k in EVENT_KINDS if k not in _NEEDED)
_STAT_SAMPLES = 16


class ExportError(ValueError):
    """The episodes cannot be exported as asked (the message says why)."""


@dataclass
class ExportSummary:
    root: Path
    fps: int
    episodes: list[dict[str, Any]] = field(default_factory=list)  # index, id, frames, stored observations
    skipped: list[str] = field(default_factory=list)  # episode ids without frames
    cameras: list[str] = field(default_factory=list)

    @property
    def total_frames(self) -> int:
        return sum(int(e["length"]) for e in self.episodes)


def export_lerobot(store: Store, episode_ids: list[str], out: Path, fps: int, robot_type: str = "xarm6",
                   overwrite: bool = False) -> ExportSummary:
    """Write the episodes (in the given order) as one LeRobot dataset under `out`."""
    if fps < 1:
        raise ExportError(f"--fps must be a positive integer, not {fps}")
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise ExportError(f"{out} is not empty (pass --overwrite to replace it)")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = ExportSummary(out, fps)
    tasks: dict[str, int] = {}
    data: dict[str, list[Any]] = {k: [] for k in ("observation.state", "action", "action.text", "observation.t_sim",
                                                  "timestamp", "frame_index", "episode_index", "index", "task_index")}
    episodes: dict[str, list[Any]] = {}
    samples: dict[str, list[np.ndarray]] = {}
    sizes: dict[str, tuple[int, int]] = {}
    codecs: dict[str, str] = {}
    for ep_id in episode_ids:
        row = store.get_episode(ep_id)
        if row is None:
            raise ExportError(f"no episode {ep_id!r} in the store")
        observations = stored_observations(store, ep_id, summary.cameras or None)
        if not observations:
            summary.skipped.append(ep_id)
            continue
        if not summary.cameras:
            summary.cameras = sorted(observations[0].frames)
        events = store.all_events(ep_id, skip_kinds=_SKIP)
        index = len(summary.episodes)
        grid = resample(observations, fps)
        task = _instruction(events) or row.instruction or row.task
        task_index = tasks.setdefault(task, len(tasks))
        timeline = Timeline.of(events)
        start = len(data["index"])
        for k, obs in enumerate(grid):
            state, action, text = timeline.at(obs.t_sim)
            data["observation.state"].append(state)
            data["action"].append(action)
            data["action.text"].append(text)
            data["observation.t_sim"].append(obs.t_sim)
            data["timestamp"].append(k / fps)
            data["frame_index"].append(k)
            data["episode_index"].append(index)
            data["index"].append(start + k)
            data["task_index"].append(task_index)
        chunk, file = divmod(index, CHUNKS_SIZE)
        ep_meta: dict[str, Any] = {
            "episode_index": index, "tasks": [task], "length": len(grid),
            "data/chunk_index": 0, "data/file_index": 0,
            "dataset_from_index": start, "dataset_to_index": start + len(grid)}
        for cam in summary.cameras:
            key = f"observation.images.{cam}"
            h, w, codec = _write_camera(store, out / VIDEO_PATH.format(video_key=key, chunk_index=chunk, file_index=file),
                                        grid, cam, fps, samples.setdefault(key, []))
            sizes.setdefault(cam, (h, w))
            codecs.setdefault(cam, codec)
            ep_meta.update({f"videos/{key}/chunk_index": chunk, f"videos/{key}/file_index": file,
                            f"videos/{key}/from_timestamp": 0.0, f"videos/{key}/to_timestamp": len(grid) / fps})
        ep_meta.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                        "motormind/episode_id": ep_id, "motormind/job_id": row.job_id, "motormind/task": row.task,
                        "motormind/seed": row.seed, "motormind/status": row.status, "motormind/success": row.success,
                        "motormind/stored_observations": len(observations),
                        "motormind/t_sim_start": observations[0].t_sim})
        for key, value in ep_meta.items():
            episodes.setdefault(key, []).append(value)
        summary.episodes.append({"index": index, "id": ep_id, "length": len(grid),
                                 "stored_observations": len(observations)})
    if not summary.episodes:
        raise ExportError("none of the episodes has stored frames (run the job with record_frames_hz, or "
                          "keep the server's keyframes)")
    _finish(out, summary, data, episodes, tasks, samples, sizes, codecs, robot_type)
    return summary


def _instruction(events: list[Event]) -> str:
    for e in events:
        if isinstance(e.payload, EpisodeStartPayload):
            return e.payload.instruction
    return ""


def _write_camera(store: Store, path: Path, grid: list[StoredObservation], cam: str, fps: int,
                  samples: list[np.ndarray]) -> tuple[int, int, str]:
    ids = sorted({obs.frames[cam][1] for obs in grid})
    images = {i: decode_jpeg(j) for i, j in frame_jpegs(store, ids).items()}
    first = images[grid[0].frames[cam][1]]
    h, w = first.shape[:2]
    codec = write_video(path, (images[obs.frames[cam][1]] for obs in grid), fps, (w, h))
    step = max(1, len(grid) // _STAT_SAMPLES)
    samples.extend(images[obs.frames[cam][1]][:, :, ::-1] for obs in grid[::step])
    return h, w, codec


def _finish(out: Path, summary: ExportSummary, data: dict[str, list[Any]], episodes: dict[str, list[Any]],
            tasks: dict[str, int], samples: dict[str, list[np.ndarray]], sizes: dict[str, tuple[int, int]],
            codecs: dict[str, str], robot_type: str) -> None:
    fps = summary.fps
    features = feature_spec({c: sizes[c] for c in summary.cameras},
                            {c: video_info(codecs[c], fps, (sizes[c][1], sizes[c][0])) for c in summary.cameras})
    types = {k: arrow_type(ft) for k, ft in features.items() if ft["dtype"] != "video"}
    write_table(out / DATA_PATH.format(chunk_index=0, file_index=0), data, types)
    stats: dict[str, Any] = {f"observation.images.{c}": image_stats(samples[f"observation.images.{c}"])
                             for c in summary.cameras}
    for key in types:
        if features[key]["dtype"] != "string":
            stats[key] = feature_stats(np.asarray(data[key]))
    for key in [k for k in types if features[k]["dtype"] != "string"]:  # per-episode stats, as LeRobot keeps them
        for name in ("min", "max", "mean", "std", "count"):
            episodes[f"stats/{key}/{name}"] = []
        for e in summary.episodes:
            lo, hi = episodes["dataset_from_index"][e["index"]], episodes["dataset_to_index"][e["index"]]
            s = feature_stats(np.asarray(data[key][lo:hi]))
            for name in ("min", "max", "mean", "std", "count"):
                episodes[f"stats/{key}/{name}"].append(s[name])
    import pyarrow as pa

    ep_types = {k: _meta_type(k, v, pa) for k, v in episodes.items()}
    write_table(out / EPISODES_PATH, episodes, ep_types)
    write_tasks(out / "meta/tasks.parquet", list(tasks))
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type,
            "total_episodes": len(summary.episodes), "total_frames": summary.total_frames, "total_tasks": len(tasks),
            "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": 100, "video_files_size_in_mb": 200, "fps": fps,
            "splits": {"train": f"0:{len(summary.episodes)}"}, "data_path": DATA_PATH, "video_path": VIDEO_PATH,
            "features": features}
    (out / "meta/info.json").write_text(json.dumps(info, indent=4))
    (out / "meta/stats.json").write_text(json.dumps(stats, indent=4))


def _meta_type(key: str, values: list[Any], pa: Any) -> Any:
    if key == "tasks":
        return pa.list_(pa.string())
    if key.startswith("stats/"):
        return pa.list_(pa.int64() if key.endswith("/count") else pa.float64())
    if key.endswith("_timestamp") or key == "motormind/t_sim_start":
        return pa.float64()
    if key == "motormind/success":
        return pa.bool_()
    if all(isinstance(v, str) for v in values):
        return pa.string()
    return pa.int64()
