"""Parquet tables in the shapes LeRobot's loader reads (pyarrow; no pandas needed to write them)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}


def arrow_type(ft: dict[str, Any]) -> pa.DataType:
    """A LeRobot feature's column type, as `datasets` maps it (`get_hf_features_from_features`):
    shape (1,) a scalar, (n,) a fixed-size list."""
    base = pa.string() if ft["dtype"] == "string" else pa.from_numpy_dtype(np.dtype(ft["dtype"]))
    shape = list(ft["shape"])
    return base if shape == [1] else pa.list_(base, shape[0])


def write_table(path: Path, columns: dict[str, list[Any]], types: dict[str, pa.DataType],
                metadata: dict[bytes, bytes] | None = None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    schema = pa.schema([pa.field(k, types[k]) for k in columns], metadata=metadata)
    pq.write_table(pa.table({k: pa.array(v, types[k]) for k, v in columns.items()}, schema=schema), path,
                   compression="snappy")


def write_tasks(path: Path, tasks: list[str]) -> None:
    """meta/tasks.parquet as pandas writes LeRobot's `DataFrame({"task_index": ...}, index=tasks)`:
    the task text is the (unnamed) index, restored as the index by `pandas.read_parquet`."""
    pandas_meta = {
        "index_columns": ["__index_level_0__"],
        "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "object",
                            "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64",
             "metadata": None},
            {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode", "numpy_type": "object",
             "metadata": None}],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.3",
    }
    write_table(path, {"task_index": list(range(len(tasks))), "__index_level_0__": list(tasks)},
                {"task_index": pa.int64(), "__index_level_0__": pa.string()},
                {b"pandas": json.dumps(pandas_meta).encode()})


def feature_stats(values: np.ndarray) -> dict[str, list[float]]:
    """LeRobot's per-feature statistics over frames (axis 0): min, max, mean, std, count, quantiles."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    out = {"min": a.min(0), "max": a.max(0), "mean": a.mean(0), "std": a.std(0)}
    out.update({k: np.quantile(a, q, axis=0) for k, q in QUANTILES.items()})
    stats = {k: [float(x) for x in v] for k, v in out.items()}
    stats["count"] = [int(a.shape[0])]
    return stats  # type: ignore[return-value]


def image_stats(frames_rgb: list[np.ndarray]) -> dict[str, Any]:
    """Per-channel statistics of sampled frames in [0, 1], shaped (3, 1, 1) as LeRobot keeps them."""
    a = np.stack(frames_rgb).astype(np.float64) / 255.0  # n, h, w, 3
    flat = a.reshape(-1, 3)
    out = {"min": flat.min(0), "max": flat.max(0), "mean": flat.mean(0), "std": flat.std(0)}
    out.update({k: np.quantile(flat, q, axis=0) for k, q in QUANTILES.items()})
    stats: dict[str, Any] = {k: [[[float(x)]] for x in v] for k, v in out.items()}
    stats["count"] = [len(frames_rgb)]
    return stats
