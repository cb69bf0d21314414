"""The dashboard's live stream (sim/live_stream.py): small frames and moving poses, rendered on a
thread of the stream's own and only while watched; the model's observations stay as they were."""

from __future__ import annotations

import threading
import time
from typing import Any

import cv2
import numpy as np
import pytest

from harness.robot import CancelToken, TranslateStep
from sim.live_stream import StreamSettings, StreamSettingsError
from sim.robot import SimRobot
from tests.waiting import wait_until

SCENE = [("butter", "butter", 420, 150, 0)]
SMALL = StreamSettings(width=64, height=48, frame_hz=30, lease_s=10)


class Sink:
    """What a stream handed on, by key, as it came (the stream calls it from two threads)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.items: list[tuple[str, dict[str, Any]]] = []

    def __call__(self, key: str, message: dict[str, Any]) -> None:
        with self.lock:
            self.items.append((key, message))

    def of(self, key: str) -> list[dict[str, Any]]:
        with self.lock:
            return [m for k, m in self.items if k == key]


def test_nobody_watching_means_no_stream_thread_and_no_render() -> None:
    with SimRobot(SCENE) as robot:
        sink = Sink()
        stream = robot.live_stream(sink)
        assert robot.execute(TranslateStep((0.0, 40.0, 0.0), 100.0), CancelToken()).status == "completed"
        assert sink.items == [] and stream.stats().images == 0
        assert not any(t.name.endswith("-stream") for t in threading.enumerate())
        with pytest.raises(StreamSettingsError, match="observes front, side, wrist"):
            stream.watch(StreamSettings(cameras=("top",)))


def test_a_watched_stream_sends_small_frames_and_poses_while_the_arm_moves_then_stops() -> None:
    with SimRobot(SCENE, clock="realtime") as robot:
        sink = Sink()
        stream = robot.live_stream(sink)
        stream.watch(SMALL)
        assert robot.execute(TranslateStep((0.0, 60.0, 0.0), 60.0), CancelToken()).status == "completed"  # 1 s
        for camera in robot.camera_names:
            frames = sink.of(f"frame:{camera}")
            assert len({f["index"] for f in frames}) >= 3, f"{camera}: {len(frames)} frames in a 1 s motion"
            image = cv2.imdecode(np.frombuffer(frames[-1]["jpeg"], np.uint8), cv2.IMREAD_COLOR)
            assert image is not None and image.shape == (48, 64, 3) and (frames[-1]["width"], frames[-1]["height"]) == (64, 48)
            assert [f["t_sim"] for f in frames] == sorted(f["t_sim"] for f in frames)
        tcp_y = [p["bodies"]["tcp"][1] for p in sink.of("poses")]
        assert len(tcp_y) >= 5 and tcp_y[-1] - tcp_y[0] > 40.0, tcp_y  # the tool point's poses follow the move
        assert all(f.rgb.shape == (240, 320, 3) for f in robot.observe().frames.values())  # the model's size

        # The arm holds still: the stream renders the scene as the motion left it, then nothing more.
        def settled() -> bool:
            images = stream.stats().images
            time.sleep(0.3)
            return stream.stats().images == images

        assert wait_until(settled, timeout=5) and stream.stats().skipped_unmoved > 0

        stream.unwatch()
        sent = len(sink.items)
        assert robot.execute(TranslateStep((0.0, -30.0, 0.0), 100.0), CancelToken()).status == "completed"
        assert len(sink.items) == sent  # nobody watches: nothing rendered, no poses
