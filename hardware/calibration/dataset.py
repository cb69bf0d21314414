"""The capture files `motormind calibrate` reads: a poses file and a folder of images.

poses file (JSON), one entry per image: the FLANGE pose (base <- flange, never the TCP pose; the
hand-eye result then stays valid when the tool offset changes) when the image was taken, as the
measured joints (`joints_deg`, six SDK angles: the pose is their forward kinematics,
`hardware.xarm.kinematics.flange_matrix`), as a position + fixed-axis X-Y-Z roll/pitch/yaw
(`flange_pos_mm`, `flange_rpy_deg`: base frame, mm, degrees; what `get_position` reports with the
TCP offset set to zero), or as a 4x4 base <- flange matrix in mm:

    {"poses": [{"image": "pose_000.png", "joints_deg": [j1, j2, j3, j4, j5, j6]},
               {"image": "pose_001.png", "flange_pos_mm": [x, y, z], "flange_rpy_deg": [r, p, y]},
               {"image": "pose_002.png", "matrix": [[...], [...], [...], [0, 0, 0, 1]]}, ...]}

The older keys `tool_pos_mm` / `tool_rpy_deg` are read as the same flange pose.

images folder: those images, and optionally `intrinsics.json` in the recording format
(`hardware.cameras.recording`) with the camera's name, serial and intrinsics.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hardware.calibration.errors import CalibrationError
from hardware.calibration.transforms import Mat, is_rigid, pose_matrix, pose_of
from hardware.cameras.errors import CameraError
from hardware.cameras.recording import read_color


def _pose(entry: dict[str, Any], where: str) -> Mat:
    if "matrix" in entry:
        t = np.asarray(entry["matrix"], dtype=np.float64)
        if not is_rigid(t):
            raise CalibrationError(f"{where}: 'matrix' is not a 4x4 rigid transform")
        return t
    if "joints_deg" in entry:
        from hardware.xarm.kinematics import flange_matrix

        joints = entry["joints_deg"]
        if len(joints) != 6:
            raise CalibrationError(f"{where}: joints_deg needs the 6 joint angles in degrees")
        return flange_matrix([float(v) for v in joints])
    for pos_key, rpy_key in (("flange_pos_mm", "flange_rpy_deg"), ("tool_pos_mm", "tool_rpy_deg")):
        if pos_key in entry and rpy_key in entry:
            pos, rpy = entry[pos_key], entry[rpy_key]
            if len(pos) != 3 or len(rpy) != 3:
                raise CalibrationError(f"{where}: {pos_key} and {rpy_key} need 3 numbers each")
            return pose_matrix(pos, rpy)
    raise CalibrationError(f"{where}: give the flange pose as 'joints_deg' (6 angles), 'flange_pos_mm' + "
                           "'flange_rpy_deg', or 'matrix' (4x4 base<-flange, mm)")


def read_poses(path: Path) -> list[tuple[str, Mat]]:
    """(image file name, base <- flange) for each entry of a poses file."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise CalibrationError(f"poses file {path}: {err}") from err
    entries = data.get("poses") if isinstance(data, dict) else data
    if not isinstance(entries, list) or not entries:
        raise CalibrationError(f"poses file {path}: expected {{\"poses\": [{{\"image\": ..., "
                               "\"joints_deg\": [...]}, ...]}")
    out = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict) or "image" not in entry:
            raise CalibrationError(f"poses file {path}, entry {i}: needs an 'image' file name")
        out.append((str(entry["image"]), _pose(entry, f"poses file {path}, entry {i}")))
    return out


def write_poses(path: Path, images: Sequence[str], poses: Sequence[Mat]) -> Path:
    entries = []
    for name, t in zip(images, poses, strict=True):
        pos, rpy = pose_of(t)
        if np.allclose(pose_matrix(pos, rpy), t, atol=1e-9):
            entries.append({"image": name, "flange_pos_mm": list(pos), "flange_rpy_deg": list(rpy)})
        else:  # near pitch +-90 deg roll/pitch/yaw do not round-trip: keep the matrix
            entries.append({"image": name, "matrix": t.tolist()})
    path.write_text(json.dumps({"poses": entries}, indent=1) + "\n")
    return path


def read_images(folder: Path, names: Sequence[str]) -> list[tuple[str, np.ndarray]]:
    """The named images (RGB) from `folder`; a missing one is an error naming it."""
    out = []
    for name in names:
        path = Path(folder) / name
        if not path.is_file():
            raise CalibrationError(f"image {name} (from the poses file) is not in {folder}")
        try:
            out.append((name, read_color(path)))
        except CameraError as err:
            raise CalibrationError(str(err)) from err
    return out
