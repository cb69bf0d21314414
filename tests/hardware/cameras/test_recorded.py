"""Recorded frames: the recorder writes the format, RecordedCamera replays it (stepping and realtime)."""

from pathlib import Path

import numpy as np
import pytest

from hardware.cameras import CameraError, Frame, FrameTimeout, Intrinsics, RecordedCamera, frame_after, record
from hardware.cameras.recording import read_depth

INTR = Intrinsics(32, 24, 30.0, 30.0, 16.0, 12.0, (0.01, 0.0, 0.0, 0.0, 0.0))


class ListSource:
    """A source over given frames, newest-first semantics like a live camera."""

    name, serial = "front", "SN1"
    intrinsics = INTR

    def __init__(self, frames: list[Frame]) -> None:
        self.frames = frames

    def latest(self, min_time: float | None = None, timeout_s: float = 1.0) -> Frame:
        for f in self.frames:
            if min_time is None or f.timestamp > min_time:
                return f
        raise FrameTimeout(self.name, min_time, timeout_s, self.frames[-1].timestamp)


def frames(n: int = 4, depth: bool = True) -> list[Frame]:
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        color = rng.integers(0, 255, (24, 32, 3), dtype=np.uint8)
        d = (np.full((24, 32), 0.5 + 0.1 * i, np.float32) if depth else None)
        if d is not None:
            d[0, 0] = 0.0  # no reading
        out.append(Frame(color, 100.0 + 0.1 * i, d, i))
    return out


@pytest.fixture()
def recording(tmp_path: Path) -> Path:
    return record(ListSource(frames()), tmp_path / "rec", 4)


def test_round_trip_colour_depth_intrinsics(recording: Path) -> None:
    cam = RecordedCamera(recording)
    assert cam.name == "front" and cam.serial == "SN1" and cam.intrinsics == INTR and cam.has_depth
    for want in frames():
        got = cam.latest()
        assert np.array_equal(got.color, want.color) and got.timestamp == want.timestamp
        assert got.depth is not None and want.depth is not None
        assert np.allclose(got.depth, want.depth, atol=0.0005) and got.depth[0, 0] == 0.0
    with pytest.raises(CameraError, match="no further frame"):
        cam.latest()


def test_depth_png_is_16_bit_millimetres(recording: Path) -> None:
    import cv2

    raw = cv2.imread(str(recording / "000002_depth.png"), cv2.IMREAD_UNCHANGED)
    assert raw is not None and raw.dtype == np.uint16 and raw[5, 5] == 700
    assert read_depth(recording / "000002_depth.png")[5, 5] == pytest.approx(0.7)


def test_min_time_skips_older_frames_and_loops(recording: Path) -> None:
    cam = RecordedCamera(recording, loop=True)
    assert frame_after(cam, 100.15).index == 2
    assert cam.latest().index == 3
    assert cam.latest().index == 0  # looped


def test_realtime_replay_waits_for_a_newer_frame(recording: Path) -> None:
    now = [50.0]
    cam = RecordedCamera(recording, realtime=True, clock=lambda: now[0],
                         sleep=lambda s: now.__setitem__(0, now[0] + s))
    first = cam.latest()
    assert first.index == 0 and first.timestamp == 50.0
    nxt = cam.frame_after(50.0, timeout_s=1.0)  # waits on the (fake) clock for the frame at +0.1 s
    assert nxt.index == 1 and nxt.timestamp == pytest.approx(50.1) and now[0] >= 50.1
    with pytest.raises(FrameTimeout, match=r"camera 'front': a frame stamped after t=60.000 did not arrive within 0.50 s"):
        cam.frame_after(60.0, timeout_s=0.5)


def test_recorder_refuses_existing_recording(recording: Path) -> None:
    with pytest.raises(CameraError, match="already holds a recording"):
        record(ListSource(frames()), recording, 1)


def test_colour_only_recording(tmp_path: Path) -> None:
    cam = RecordedCamera(record(ListSource(frames(2, depth=False)), tmp_path / "c", 2))
    assert not cam.has_depth and cam.latest().depth is None


def test_missing_folder_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(CameraError, match="no intrinsics.json"):
        RecordedCamera(tmp_path)
