"""The on-disk recording format that `record()` writes and `RecordedCamera` replays.

    FOLDER/intrinsics.json   {"camera": NAME, "serial": S, "depth_unit_m": 0.001, width, height, fx, fy, cx, cy,
                              distortion, model}  (`Intrinsics.to_dict()` plus the camera's identity)
    FOLDER/frames.json       [{"index": i, "timestamp": t, "color": "000000_color.png", "depth": "000000_depth.png" | null}]
    FOLDER/000000_color.png  8-bit colour PNG (written BGR as OpenCV does, read back as RGB)
    FOLDER/000000_depth.png  16-bit single-channel PNG in millimetres (0 = no reading), aligned to colour
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from hardware.cameras.errors import CameraError
from hardware.cameras.frame import Frame, Intrinsics

INTRINSICS_FILE = "intrinsics.json"
FRAMES_FILE = "frames.json"
DEPTH_UNIT_M = 0.001


@dataclass(frozen=True)
class CameraInfo:
    """Who recorded a folder: the camera's name, serial and intrinsics."""

    name: str
    serial: str
    intrinsics: Intrinsics


def write_camera_info(folder: Path, info: CameraInfo) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    data = {"camera": info.name, "serial": info.serial, "depth_unit_m": DEPTH_UNIT_M, **info.intrinsics.to_dict()}
    (folder / INTRINSICS_FILE).write_text(json.dumps(data, indent=2) + "\n")


def read_camera_info(folder: Path) -> CameraInfo:
    path = folder / INTRINSICS_FILE
    if not path.is_file():
        raise CameraError(f"{folder}: no {INTRINSICS_FILE}; a recording holds {INTRINSICS_FILE}, {FRAMES_FILE} "
                          "and NNNNNN_color.png / NNNNNN_depth.png")
    data = json.loads(path.read_text())
    return CameraInfo(str(data.get("camera", folder.name)), str(data.get("serial", "")), Intrinsics.from_dict(data))


def write_color(path: Path, rgb: NDArray[np.uint8]) -> None:
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise CameraError(f"could not write {path}")


def read_color(path: Path) -> NDArray[np.uint8]:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise CameraError(f"could not read colour image {path}")
    return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)


def depth_to_mm(depth_m: NDArray[np.float32]) -> NDArray[np.uint16]:
    mm = np.nan_to_num(depth_m.astype(np.float64) / DEPTH_UNIT_M, nan=0.0, posinf=0.0, neginf=0.0)
    return np.clip(np.rint(mm), 0, 65535).astype(np.uint16)


def write_depth(path: Path, depth_m: NDArray[np.float32]) -> None:
    if not cv2.imwrite(str(path), depth_to_mm(depth_m)):
        raise CameraError(f"could not write {path}")


def read_depth(path: Path) -> NDArray[np.float32]:
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None or raw.dtype != np.uint16 or raw.ndim != 2:
        raise CameraError(f"{path}: expected a 16-bit single-channel depth PNG in millimetres")
    return (raw.astype(np.float32) * np.float32(DEPTH_UNIT_M)).astype(np.float32)


def write_frames_index(folder: Path, entries: list[dict[str, Any]]) -> None:
    (folder / FRAMES_FILE).write_text(json.dumps(entries, indent=1) + "\n")


def read_frames_index(folder: Path) -> list[dict[str, Any]]:
    path = folder / FRAMES_FILE
    if not path.is_file():
        raise CameraError(f"{folder}: no {FRAMES_FILE} (the list of frames with their timestamps)")
    entries = json.loads(path.read_text())
    if not isinstance(entries, list) or not entries:
        raise CameraError(f"{path}: expected a non-empty list of {{index, timestamp, color, depth}}")
    return sorted(entries, key=lambda e: float(e["timestamp"]))


def load_frame(folder: Path, entry: dict[str, Any]) -> Frame:
    depth = read_depth(folder / entry["depth"]) if entry.get("depth") else None
    return Frame(read_color(folder / entry["color"]), float(entry["timestamp"]), depth, int(entry.get("index", 0)))
