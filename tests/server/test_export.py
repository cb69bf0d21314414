"""`motormind export --format lerobot`: a job run with `record_frames_hz` in the real service,
exported, checked against the LeRobot v3.0 format and against its stored frames and events."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from sqlalchemy import select

from harness.events import FramePayload
from server.commands import export as export_command
from server.commands.errors import Parser
from server.export.check import check_dataset
from server.export.features import Timeline
from server.export.frames import StoredObservation, resample
from server.export.video import count_frames
from server.store import FrameRow
from tests.server.live import TASK, live_server

FPS = 10


@pytest.mark.slow
def test_a_recorded_job_exports_as_a_lerobot_dataset_that_matches_its_store(tmp_path: Path) -> None:
    with live_server(tmp_path, max_concurrency=1) as live:
        job = live.submit({"tasks": [TASK], "seeds": [0], "backend": {"name": "oracle"}, "clock": "paused",
                           "record_frames_hz": FPS})
        live.wait_job(job["id"], ("finished",), timeout=240)
        store = live.service.store
        (episode,) = store.latest_attempts(job["id"])
        with store.session() as s:
            rows = s.execute(select(FrameRow.camera, FrameRow.t_sim, FrameRow.seq)
                             .where(FrameRow.episode_id == episode.id)).all()
        events = store.all_events(episode.id)
    out = tmp_path / "dataset"
    parser = Parser(prog="motormind")
    export_command.register(parser.add_subparsers(dest="command", required=True, parser_class=Parser))
    args = parser.parse_args(["export", "--job", job["id"], "--format", "lerobot", "--out", str(out),
                              "--data-dir", str(tmp_path), "--check"])
    assert args.handler(args) == 0

    assert check_dataset(out) == []
    info = json.loads((out / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == FPS and info["total_episodes"] == 1
    cameras = sorted({r.camera for r in rows})
    assert sorted(k for k, ft in info["features"].items() if ft["dtype"] == "video") == \
        [f"observation.images.{c}" for c in cameras]

    # every frame event's image was stored (recording keeps them all), at the event's frame time
    frame_events = {(e.payload.camera, e.seq): e.payload.t_sim_frame for e in events
                    if isinstance(e.payload, FramePayload)}
    assert {(r.camera, r.seq): r.t_sim for r in rows} == pytest.approx(frame_events)

    # the dataset's frames: one per point of the 10 Hz grid over the stored frames, each a frame
    # recorded at exactly that sim time
    t_stored = sorted({round(r.t_sim, 6) for r in rows})
    data = pq.read_table(out / "data/chunk-000/file-000.parquet").to_pydict()
    n = len(data["index"])
    assert n == info["total_frames"] == math.floor((t_stored[-1] - t_stored[0]) * FPS + 1e-6) + 1 > 50
    t0 = data["observation.t_sim"][0]
    assert t0 == pytest.approx(t_stored[0])
    assert data["observation.t_sim"] == pytest.approx([t0 + k / FPS for k in range(n)], abs=1e-6)
    assert set(round(t, 6) for t in data["observation.t_sim"]) <= set(t_stored)
    assert data["frame_index"] == list(range(n)) and data["episode_index"] == [0] * n
    assert data["timestamp"] == pytest.approx([k / FPS for k in range(n)], abs=1e-4)
    assert all(b > a for a, b in zip(data["timestamp"], data["timestamp"][1:], strict=False))

    (ep,) = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert ep["length"] == n and ep["motormind/episode_id"] == episode.id and ep["tasks"] == [episode.instruction]
    for cam in cameras:
        assert count_frames(out / f"videos/observation.images.{cam}/chunk-000/file-000.mp4") == n

    # state and action from the events: the tool moves, the gripper closes on the object
    states, actions, texts = data["observation.state"], data["action"], data["action.text"]
    assert all(len(s) == 7 and len(a) == 7 for s, a in zip(states, actions, strict=True))
    assert max(s[2] for s in states) - min(s[2] for s in states) > 20  # z moved
    moving = [i for i, t in enumerate(texts) if t.startswith("move ")]
    assert moving and all(any(abs(v) > 0 for v in actions[i][:3]) for i in moving)
    assert any(t.startswith("gripper close") for t in texts)
    assert min(s[6] for s in states) < max(s[6] for s in states)  # the gripper closed at some point


def test_resampling_repeats_sparse_keyframes_on_the_grid() -> None:
    obs = [StoredObservation(t, {"front": (i, i)}) for i, t in enumerate([1.0, 1.1, 1.35, 1.6])]
    grid = resample(obs, 10)
    assert [o.t_sim for o in grid] == [1.0, 1.1, 1.1, 1.1, 1.35, 1.35, 1.6]


def test_timeline_without_actions_is_nan_free_where_poses_exist() -> None:
    state, action, text = Timeline().at(0.0)
    assert text == "" and action[:6] == [0.0] * 6
