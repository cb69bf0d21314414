"""One camera's frames of one episode -> an MP4 file at the dataset's frame rate.

Codec: VP9 (`vp09` in MP4) through OpenCV's bundled FFmpeg, falling back to MPEG-4 Part 2
(`mp4v`) where that encoder is missing. The wheel's FFmpeg has no H.264 or AV1 encoder; LeRobot
decodes with torchcodec or PyAV (both FFmpeg), which read VP9 and MPEG-4 alike. Frame i is
presented at i / fps, which is what LeRobot's loader asks for (timestamp = frame_index / fps).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

CODECS = ("vp09", "mp4v")


class VideoError(RuntimeError):
    """A video could not be written."""


def decode_jpeg(jpeg: bytes) -> np.ndarray:
    import cv2

    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise VideoError("a stored keyframe is not a readable JPEG")
    return img  # BGR


def write_video(path: Path, frames_bgr: Iterable[np.ndarray], fps: int, size_wh: tuple[int, int]) -> str:
    """Write the frames; returns the codec's FFmpeg name ("vp9" or "mpeg4")."""
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    for fourcc in CODECS:
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), float(fps), size_wh)
        if writer.isOpened():
            break
        writer.release()
    else:
        raise VideoError(f"OpenCV can write none of the codecs {', '.join(CODECS)} here")
    try:
        for img in frames_bgr:
            if (img.shape[1], img.shape[0]) != size_wh:
                img = cv2.resize(img, size_wh)
            writer.write(img)
    finally:
        writer.release()
    return "vp9" if fourcc == "vp09" else "mpeg4"


def video_info(codec: str, fps: int, size_wh: tuple[int, int]) -> dict[str, object]:
    """The `info` block LeRobot keeps for a video feature (its `get_video_info` keys)."""
    return {"video.height": size_wh[1], "video.width": size_wh[0], "video.codec": codec, "video.pix_fmt": "yuv420p",
            "video.is_depth_map": False, "video.fps": fps, "video.channels": 3, "has_audio": False}


def count_frames(path: Path) -> int:
    """Frames in a video, by decoding them all (the container's count can be an estimate)."""
    import cv2

    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.grab():
        n += 1
    cap.release()
    return n
