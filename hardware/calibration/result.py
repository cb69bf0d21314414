"""`CalibrationResult`: what `motormind calibrate` writes, the JSON the Locator's camera models are built from."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hardware.calibration.errors import CalibrationError
from hardware.calibration.handeye import MODES, PARTNER, SOLVED
from hardware.calibration.transforms import Mat, is_rigid
from hardware.cameras.frame import Intrinsics

FORMAT = "motormind-hand-eye/1"


@dataclass(frozen=True)
class CalibrationResult:
    """A hand-eye calibration. `transform` is `frame` (mm, OpenCV camera axes): base <- camera for
    eye-to-hand (a fixed camera), flange <- camera for eye-in-hand (a wrist camera; the robot poses
    are flange poses, never the TCP, so the result survives a change of tool offset). `board_transform`
    is the other unknown the solve found (flange <- board or base <- board). Files written before the
    flange decision say `tool<-camera`; they are right only if their poses were flange poses. `methods` holds every solver's answer,
    `figures` the residuals, `thresholds` what they were held to."""

    camera: str
    serial: str
    mode: str
    method: str
    transform: Mat
    board_transform: Mat
    intrinsics: Intrinsics
    figures: dict[str, float]
    thresholds: dict[str, float]
    methods: dict[str, Mat] = field(default_factory=dict)
    board: str = ""
    date: str = ""
    accepted: bool = True
    images: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise CalibrationError(f"calibration mode {self.mode!r}: expected one of {', '.join(MODES)}")
        for name, t in (("transform", self.transform), ("board_transform", self.board_transform)):
            if not is_rigid(np.asarray(t, dtype=np.float64)):
                raise CalibrationError(f"calibration {name} is not a 4x4 rigid transform")

    @property
    def frame(self) -> str:
        return SOLVED[self.mode]

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT, "camera": self.camera, "serial": self.serial, "date": self.date, "mode": self.mode,
            "frame": self.frame, "units": "mm", "method": self.method, "accepted": self.accepted,
            "transform": self.transform.tolist(),
            "board_frame": PARTNER[self.mode], "board_transform": self.board_transform.tolist(),
            "figures": self.figures, "thresholds": self.thresholds,
            "methods": {k: v.tolist() for k, v in self.methods.items()},
            "intrinsics": self.intrinsics.to_dict(), "board": self.board, "images": list(self.images),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CalibrationResult:
        if data.get("format") != FORMAT:
            raise CalibrationError(f"not a hand-eye calibration file: format {data.get('format')!r}, expected {FORMAT!r}")
        try:
            return cls(
                camera=str(data["camera"]), serial=str(data.get("serial", "")), mode=str(data["mode"]),
                method=str(data["method"]), transform=np.asarray(data["transform"], dtype=np.float64),
                board_transform=np.asarray(data["board_transform"], dtype=np.float64),
                intrinsics=Intrinsics.from_dict(data["intrinsics"]),
                figures={k: float(v) for k, v in data.get("figures", {}).items()},
                thresholds={k: float(v) for k, v in data.get("thresholds", {}).items()},
                methods={k: np.asarray(v, dtype=np.float64) for k, v in data.get("methods", {}).items()},
                board=str(data.get("board", "")), date=str(data.get("date", "")),
                accepted=bool(data.get("accepted", True)), images=tuple(data.get("images", ())))
        except KeyError as err:
            raise CalibrationError(f"calibration file lacks {err}") from None

    def save(self, path: str | Path) -> Path:
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return out

    @classmethod
    def load(cls, path: str | Path) -> CalibrationResult:
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as err:
            raise CalibrationError(f"calibration file {path}: {err}") from err
