"""Checks of a LeRobot v3.0 dataset against what LeRobot 0.4's loader requires (read from its
`lerobot/datasets/{utils,lerobot_dataset,video_utils}.py`): info.json's keys and features, the
five index columns, data columns typed as `get_hf_features_from_features` maps the features,
the episode table's index and video columns, contiguous frame ranges, timestamps on the fps grid
within its default `tolerance_s` (1e-4 s), the tasks table, and each video's frame count.
Used by the tests and by `motormind export --check`; returns the problems found (none: valid)."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq

from server.export.tables import arrow_type
from server.export.video import count_frames

INFO_KEYS = ("codebase_version", "robot_type", "total_episodes", "total_frames", "total_tasks", "chunks_size",
             "fps", "splits", "data_path", "video_path", "features")
INDEX_FEATURES = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64", "index": "int64",
                  "task_index": "int64"}
EPISODE_COLUMNS = ("episode_index", "tasks", "length", "data/chunk_index", "data/file_index", "dataset_from_index",
                   "dataset_to_index", "meta/episodes/chunk_index", "meta/episodes/file_index")
TOLERANCE_S = 1e-4


def check_dataset(root: Path, decode_videos: bool = True) -> list[str]:
    problems: list[str] = []
    info = json.loads((root / "meta/info.json").read_text())
    problems += [f"info.json lacks {k!r}" for k in INFO_KEYS if k not in info]
    if info.get("codebase_version") != "v3.0":
        problems.append(f"codebase_version {info.get('codebase_version')!r} is not 'v3.0'")
    features: dict = info.get("features", {})
    for key, dtype in INDEX_FEATURES.items():
        if features.get(key, {}).get("dtype") != dtype or list(features.get(key, {}).get("shape", [])) != [1]:
            problems.append(f"feature {key!r} must be {dtype} of shape [1]")
    for key, ft in features.items():
        if not {"dtype", "shape", "names"} <= set(ft):
            problems.append(f"feature {key!r} needs dtype, shape and names")
    fps = int(info["fps"])
    videos = [k for k, ft in features.items() if ft.get("dtype") == "video"]
    data_files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    if not data_files:
        return [*problems, "no data parquet files"]
    tables = [pq.read_table(p) for p in data_files]
    columns = {f.name: f.type for f in tables[0].schema}
    wanted = {k: arrow_type(ft) for k, ft in features.items() if ft["dtype"] not in ("video", "image")}
    if set(columns) != set(wanted):
        problems.append(f"data columns {sorted(columns)} are not the non-video features {sorted(wanted)}")
    problems += [f"column {k!r} is {columns[k]}, feature says {t}" for k, t in wanted.items()
                 if k in columns and columns[k] != t]
    rows = {k: [v for t in tables for v in t.column(k).to_pylist()] for k in ("timestamp", "frame_index",
                                                                          "episode_index", "index")}
    if len(rows["index"]) != info["total_frames"] or rows["index"] != list(range(len(rows["index"]))):
        problems.append("the data's `index` must run 0..total_frames-1")
    bad = [i for i, (ts, fi) in enumerate(zip(rows["timestamp"], rows["frame_index"], strict=True))
           if abs(ts - fi / fps) > TOLERANCE_S]
    if bad:
        problems.append(f"{len(bad)} timestamps are off the 1/fps grid (first at row {bad[0]})")
    episodes = pq.read_table(sorted((root / "meta/episodes").glob("chunk-*/file-*.parquet"))[0]).to_pylist()
    if len(episodes) != info["total_episodes"]:
        problems.append(f"{len(episodes)} episode rows, info says {info['total_episodes']}")
    expected = 0
    for ep in episodes:
        missing = [c for c in EPISODE_COLUMNS if c not in ep] + [
            f"videos/{v}/{c}" for v in videos for c in ("chunk_index", "file_index", "from_timestamp", "to_timestamp")
            if f"videos/{v}/{c}" not in ep]
        if missing:
            problems.append(f"episode {ep.get('episode_index')} lacks {missing}")
            continue
        if ep["dataset_from_index"] != expected or ep["dataset_to_index"] - ep["dataset_from_index"] != ep["length"]:
            problems.append(f"episode {ep['episode_index']}'s frame range is not contiguous")
        expected = ep["dataset_to_index"]
        own = rows["episode_index"][ep["dataset_from_index"]:ep["dataset_to_index"]]
        if set(own) != {ep["episode_index"]}:
            problems.append(f"episode {ep['episode_index']}'s rows carry other episode indices")
        for v in videos:
            path = root / info["video_path"].format(video_key=v, chunk_index=ep[f"videos/{v}/chunk_index"],
                                                    file_index=ep[f"videos/{v}/file_index"])
            if not path.is_file():
                problems.append(f"missing video {path.relative_to(root)}")
            elif decode_videos and count_frames(path) != ep["length"]:
                problems.append(f"{path.relative_to(root)} has {count_frames(path)} frames, episode has {ep['length']}")
    tasks = pq.read_table(root / "meta/tasks.parquet")
    if "task_index" not in tasks.column_names or b"pandas" not in (tasks.schema.metadata or {}):
        problems.append("tasks.parquet needs task_index and the task text as its pandas index")
    elif tasks.num_rows != info["total_tasks"]:
        problems.append(f"{tasks.num_rows} tasks, info says {info['total_tasks']}")
    return problems
