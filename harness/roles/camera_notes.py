"""Where each camera is and how its image axes map to base-frame directions, in words.

A model sees images; its actions are in the base frame. These lines tell it, per camera, where
the camera sits and which base direction points to image right and image down, so that "the
mug is left of the gripper in the front image" can become a base-frame move.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from harness.geometry import AXIS_WORD_PAIRS
from harness.state import CameraModel, Observation


def direction_words(v: NDArray[np.float64], min_share: float = 0.35) -> str:
    """A unit vector in base-frame words, strongest component first ("backward and down")."""
    parts = []
    for axis in np.argsort(-np.abs(v)):
        if abs(v[axis]) >= min_share:
            pos, neg = AXIS_WORD_PAIRS[int(axis)]
            parts.append(pos if v[axis] > 0 else neg)
    return " and ".join(parts) or "nowhere in particular"


def camera_note(cam: CameraModel) -> str:
    rot, pos = cam.pose[:3, :3], cam.pose[:3, 3]
    if cam.mounted != "fixed":
        return (f'"{cam.name}" is on the wrist and moves with the tool; its image right points '
                f"{direction_words(rot[:, 0])} and image down {direction_words(rot[:, 1])} in the current pose")
    return (f'"{cam.name}" is fixed at x={pos[0]:.0f} y={pos[1]:.0f} z={pos[2]:.0f} mm looking '
            f"{direction_words(rot[:, 2])}; image right is base {direction_words(rot[:, 0])}, "
            f"image down is base {direction_words(rot[:, 1])}")


def camera_notes(obs: Observation) -> list[str]:
    """One line per camera of an observation, fixed cameras first."""
    frames = sorted(obs.frames.values(), key=lambda f: (f.camera.mounted != "fixed", f.camera.name))
    return [camera_note(f.camera) for f in frames]
