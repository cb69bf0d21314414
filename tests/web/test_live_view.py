"""A live view takes the dashboard stream where it is newer than the episode's events: the 3D
mirror's poses (web/scene.py) and the camera panels (web/camera_panels.py), drawn into a real
viser server with a client connected the way the proxy connects one."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

import cv2
import msgspec
import numpy as np
import pytest
import viser
from viser._messages import ViewerCameraMessage
from websockets.sync.client import connect

from harness.events import BodyPose, SceneBody, SceneDescriptionPayload, SceneGeom
from web.camera_panels import CameraPanels, EventImage
from web.live import LiveFrame, LivePoses, parse_live
from web.scene import SceneMirror
from web.state import EpisodeState
from web.stream_stats import StreamStats

PROTOCOL = f"viser-v{viser.__version__}"
BOX = SceneGeom(type="box", size_mm=(10, 10, 10), pos_mm=(0, 0, 0), quat_wxyz=(1, 0, 0, 0), rgba=(1, 0, 0, 1))


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield s
    finally:
        s.stop()


@contextmanager
def client(server: viser.ViserServer) -> Iterator[viser.ClientHandle]:
    with connect(f"ws://127.0.0.1:{server.get_port()}/", subprotocols=[PROTOCOL],  # type: ignore[list-item]
                 max_size=None, open_timeout=10) as ws:
        camera = ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(1.0, 1.0, 1.0), fov=1.0, near=0.01,
                                     far=100.0, image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0),
                                     up_direction=(0.0, 0.0, 1.0))
        ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        deadline = time.monotonic() + 10
        while not server.get_clients():
            assert time.monotonic() < deadline, "viser never counted the client connected"
            time.sleep(0.02)
        yield next(iter(server.get_clients().values()))


def jpeg(value: int) -> bytes:
    ok, buf = cv2.imencode(".jpg", np.full((24, 32, 3), value, np.uint8))
    assert ok
    return buf.tobytes()


def live_frame(camera: str, index: int, t_sim: float) -> LiveFrame:
    parsed = parse_live({"kind": "frame", "camera": camera, "index": index, "t_sim": t_sim, "t_state": 1.0,
                         "t_render": 1.0, "t_encoded": 1.0, "render_s": 0.004, "encode_s": 0.001, "width": 32,
                         "height": 24, "jpeg": jpeg(index)})
    assert isinstance(parsed, LiveFrame)
    return parsed


def pose(x_mm: float) -> BodyPose:
    return BodyPose(pos_mm=(x_mm, 0.0, 0.0), quat_wxyz=(1.0, 0.0, 0.0, 0.0))


def test_the_mirror_shows_the_newer_of_the_stream_and_the_events(server: viser.ViserServer) -> None:
    mirror = SceneMirror(server.scene)
    s = EpisodeState(episode_id="ep", scene=SceneDescriptionPayload(bodies=[SceneBody(name="link1", geoms=[BOX])],
                                                                    cameras=[]), scene_seq=1)
    s.poses, s.poses_seq, s.poses_t_sim = {"link1": pose(100.0)}, 2, 1.0
    assert not mirror.sync(s)
    assert mirror.pose_of("link1") == pose(100.0)
    stream = LivePoses(index=7, t_sim=1.5, t_state=0.0, t_service=0.0, bodies={"link1": pose(200.0)})
    assert mirror.sync(s, stream) and mirror.pose_of("link1") == pose(200.0)  # the stream is newer
    s.poses, s.poses_seq, s.poses_t_sim = {"link1": pose(300.0)}, 3, 2.0
    assert not mirror.sync(s, stream) and mirror.pose_of("link1") == pose(300.0)  # now the events are
    with pytest.raises(ValueError, match="malformed live poses"):
        parse_live({"kind": "poses", "index": 1})


def test_a_camera_panel_shows_whichever_image_is_newer_in_sim_time(server: viser.ViserServer) -> None:
    with client(server) as handle:
        folder = handle.gui.add_folder("Cameras")
        stats = StreamStats()
        panels = CameraPanels(handle, folder, SceneMirror(handle.scene), stats)
        panels.event_frame("front", EventImage(seq=40, jpeg=jpeg(10), t_sim=1.0, t_wall=0.0))
        panels.draw(["front"])
        assert 'data-src="event"' in str(panels.content("front")) and 'data-key="event:40"' in str(panels.content("front"))
        for index in (1, 2, 3):  # three stream frames between two redraws: only the latest is drawn
            panels.live_frame(live_frame("front", index, 1.0 + index / 10))
        panels.draw(["front"])
        assert 'data-src="live"' in str(panels.content("front")) and 'data-key="live:3"' in str(panels.content("front"))
        assert stats.received == {"front": 3} and stats.drawn == {"front": 1}
        panels.event_frame("front", EventImage(seq=41, jpeg=jpeg(20), t_sim=2.0, t_wall=0.0))  # the stream stopped
        panels.draw(["front"])
        assert 'data-key="event:41"' in str(panels.content("front"))
