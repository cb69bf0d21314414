"""What a calibration is judged by: `Thresholds` (configurable defaults) and `Figures`, with `check()`."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np

from hardware.calibration.errors import CalibrationError
from hardware.calibration.transforms import Mat, angle_deg, axis, difference


@dataclass(frozen=True)
class Thresholds:
    """The limits a calibration must stay within to be written (defaults in the docs' table)."""

    max_board_rms_px: float = 1.0  # board corners vs PnP pose, over all images
    max_chain_rms_px: float = 2.0  # board corners vs the whole calibrated chain (robot pose included)
    max_spread_mm: float = 3.0  # largest translation difference between the five solver methods
    max_spread_deg: float = 0.5  # largest rotation difference between the methods
    max_loo_mm: float = 3.0  # largest change when one pose is left out (chosen method)
    max_loo_deg: float = 0.5
    min_poses: int = 10
    min_rotation_deg: float = 15.0  # the largest rotation between two poses must reach this ...
    min_axis_spread_deg: float = 30.0  # ... and rotation axes must differ by at least this much

    def __post_init__(self) -> None:
        for f in fields(self):
            if not float(getattr(self, f.name)) > 0:
                raise CalibrationError(f"threshold {f.name} must be positive, got {getattr(self, f.name)}")

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class Figures:
    """Every figure a calibration reports; `check` compares them with `Thresholds`."""

    n_poses: int
    board_rms_px: float
    chain_rms_px: float
    spread_mm: float
    spread_deg: float
    loo_mm: float
    loo_deg: float
    rotation_deg: float
    axis_spread_deg: float
    partner_spread_mm: float  # scatter of the fixed partner (board) as each pose implies it
    partner_spread_deg: float

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def method_spread(solutions: dict[str, Mat]) -> tuple[float, float]:
    """The largest pairwise (mm, deg) difference between method solutions."""
    pairs = [difference(a, b) for a, b in itertools.combinations(solutions.values(), 2)]
    return (max(p[0] for p in pairs), max(p[1] for p in pairs)) if pairs else (0.0, 0.0)


def rotation_diversity(robot: Sequence[Mat], min_angle_deg: float) -> tuple[float, float]:
    """(largest relative rotation between two poses, largest angle between the axes of relative
    rotations of at least `min_angle_deg`): a set that rotates about only one axis scores 0 on the second."""
    rels = [a[:3, :3].T @ b[:3, :3] for a, b in itertools.combinations(robot, 2)]
    angles = [angle_deg(r) for r in rels]
    axes = [axis(r) for r, a in zip(rels, angles, strict=True) if a >= min_angle_deg]
    spread = 0.0
    for u, v in itertools.combinations(axes, 2):
        c = abs(float(np.dot(u, v)))
        spread = max(spread, math.degrees(math.acos(min(1.0, c))))
    return (max(angles) if angles else 0.0), spread


def partner_scatter(estimates: Sequence[Mat], mean: Mat) -> tuple[float, float]:
    diffs = [difference(e, mean) for e in estimates]
    return max(d[0] for d in diffs), max(d[1] for d in diffs)


def check(fig: Figures, th: Thresholds) -> list[str]:
    """One line per figure outside its threshold (empty: accepted)."""
    out = []
    if fig.n_poses < th.min_poses:
        out.append(f"{fig.n_poses} usable poses < {th.min_poses} (min_poses)")
    limits = [("board_rms_px", "max_board_rms_px", "px"), ("chain_rms_px", "max_chain_rms_px", "px"),
              ("spread_mm", "max_spread_mm", "mm"), ("spread_deg", "max_spread_deg", "deg"),
              ("loo_mm", "max_loo_mm", "mm"), ("loo_deg", "max_loo_deg", "deg")]
    for name, limit, unit in limits:
        value, bound = getattr(fig, name), getattr(th, limit)
        if not value <= bound:
            out.append(f"{name} {value:.3f} {unit} > {bound:g} ({limit})")
    if fig.rotation_deg < th.min_rotation_deg:
        out.append(f"largest rotation between poses {fig.rotation_deg:.1f} deg < {th.min_rotation_deg:g} "
                   "(min_rotation_deg): tilt the tool more between poses")
    if fig.axis_spread_deg < th.min_axis_spread_deg:
        out.append(f"rotation axes differ by only {fig.axis_spread_deg:.1f} deg < {th.min_axis_spread_deg:g} "
                   "(min_axis_spread_deg): rotate about different axes (roll, pitch and yaw)")
    return out
