"""LiveStream: the dashboard's own camera frames and body poses, apart from what the model sees.

Why a stream of its own: the frames a model gets are full size and taken when the harness asks
(`observe()`, the Monitor's published slot); a viewer wants small images often (10-15 a second)
and the 3D mirror wants poses at 20 Hz. Rendering those on the stepping thread would cost it
30-45 ms of every 50 ms control period and break the realtime clock, so:

- the stepping thread only copies the state (qpos, mocap: microseconds) into a slot after each
  control period and job, and computes the poses (a vectorised read, ~50 us) at most `pose_hz`
  times a wall second, sent only when something moved;
- a thread of this stream renders every camera from the latest copy with its own `Renderer`
  at the stream's size (its own GL context, made and used on that thread only: DESIGN.md's
  rule that a context stays on the thread that made it), over its own copy of the model with
  multisampling off (`antialias`; on llvmpipe 4x MSAA triples a 320x240 render, ~12 ms to ~4,
  and at that size the difference is hard to see), encodes each image to JPEG once, and hands
  it on; several viewers share these frames (the service fans them out);
- it renders only while someone watches: `watch()` is a lease the service renews while a
  dashboard view follows the episode live. A batch episode nobody watches never starts the
  thread or makes a GL context, and renders nothing extra;
- it keeps to a budget: after a frame set that took `busy` seconds the next one starts no
  sooner than `busy / budget` later (`budget`: the share of one core it may take; the paused
  clock gets the smaller `paused_budget`, since a batch episode waits for it); while the
  realtime clock is behind (`MAX_LAG_S`) frames are skipped down to `BEHIND_HZ` (the simulation
  comes first, but a viewer of an overloaded machine still sees it move); and a scene that did
  not move is not rendered again.

The sink gets (key, message) pairs: key "frame:<camera>" or "poses", message the plain dict of
`StreamFrame.wire()` / `StreamPoses.wire()` (what crosses the worker's pipe; docs/streaming.md).
A sink must be quick (it is called on the stepping thread for poses, on the stream's thread for
frames); the worker's sink keeps only the latest message per key (latest wins, never a backlog).
"""

from __future__ import annotations

import copy
import logging
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict
from typing import Any

import mujoco
import numpy as np

from sim.scene_stream import pose_array
from sim.stream_types import StreamFrame, StreamPoses, StreamSettings, StreamSettingsError, StreamStats

__all__ = ["LiveStream", "StreamFrame", "StreamPoses", "StreamSettings", "StreamSettingsError", "StreamSink",
           "StreamStats"]

log = logging.getLogger("motormind.sim.stream")
StreamSink = Callable[[str, dict[str, Any]], None]
MAX_LAG_S = 0.1  # realtime clock this far behind wall time: skip frames until the simulation catches up
MOVED_TOL = 1e-4  # qpos/mocap change (m, rad, quaternion units) below which a scene counts as unmoved:
# 0.1 mm, a thirtieth of a 320x240 pixel a metre away (an arm settling after a move is not re-rendered)
POSE_TOL = (0.1, 1e-4)  # mm, quaternion units: a pose set that moved less is not sent (the 3D view redraws for each)
BEHIND_HZ = 4.0  # the frame rate the stream keeps to while the realtime clock is behind
FRESH_WAIT_S = 0.06  # a frame waits this long at most for the next copied state (one 50 ms control period)


class _StateSlot:
    """The latest state the stepping thread copied (qpos, mocap, times), for the stream's thread."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self._lock = threading.Lock()
        self.fresh = threading.Event()
        self.version = -1
        self._qpos = np.zeros(model.nq)
        self._mocap_pos = np.zeros((model.nmocap, 3))
        self._mocap_quat = np.zeros((model.nmocap, 4))
        self._t_sim = 0.0
        self._t_state = 0.0

    def put(self, data: mujoco.MjData) -> None:
        with self._lock:
            np.copyto(self._qpos, data.qpos)
            np.copyto(self._mocap_pos, data.mocap_pos)
            np.copyto(self._mocap_quat, data.mocap_quat)
            self._t_sim, self._t_state = float(data.time), time.time()
            self.version += 1
        self.fresh.set()

    def load(self, data: mujoco.MjData) -> tuple[int, float, float, np.ndarray]:
        """Copy the latest state into `data`; returns its version, sim and wall times, and a vector of it."""
        with self._lock:
            data.qpos[:] = self._qpos
            data.mocap_pos[:] = self._mocap_pos
            data.mocap_quat[:] = self._mocap_quat
            data.time = self._t_sim
            vector = np.concatenate([self._qpos, self._mocap_pos.ravel(), self._mocap_quat.ravel()])
            return self.version, self._t_sim, self._t_state, vector


class LiveStream:
    """The dashboard stream of one SimRobot (see the module docstring). `on_tick` belongs to the
    stepping thread; `watch`, `unwatch`, `stats` and `close` may be called from any thread."""

    def __init__(self, model: mujoco.MjModel, cameras: Sequence[str], bodies: list[int], body_names: list[str],
                 tcp_site: int, sink: StreamSink, *, paused: bool, lag_s: Callable[[], float] = lambda: 0.0,
                 name: str = "live-stream") -> None:
        if len(body_names) != len(bodies) + 1:
            raise ValueError("body_names must name every body and then the tool point")
        self._model, self._cameras, self._sink = model, tuple(cameras), sink
        self._bodies, self._names, self._tcp = list(bodies), list(body_names), tcp_site
        self._paused, self._lag_s, self._name = paused, lag_s, name
        self._slot = _StateSlot(model)
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._settings = StreamSettings()
        self._until = 0.0  # monotonic end of the current lease
        self._watch_from: float | None = None
        self._closed = False
        self._thread: threading.Thread | None = None
        self._stats = StreamStats()
        self._pose_at = -1e9  # monotonic time of the last pose check
        self._last_poses: np.ndarray | None = None
        self._pose_index = 0

    # ---- control (any thread) ------------------------------------------------------------
    @property
    def active(self) -> bool:
        return not self._closed and time.monotonic() < self._until

    @property
    def settings(self) -> StreamSettings:
        return self._settings

    def watch(self, settings: StreamSettings | None = None) -> None:
        """Stream (or keep streaming) for `settings.lease_s` from now; starts the thread the first time."""
        unknown = [c for c in (settings.cameras or ()) if c not in self._cameras] if settings else []
        if unknown:
            raise StreamSettingsError(f"unknown stream camera(s) {unknown}; this robot observes {', '.join(self._cameras)}")
        with self._lock:
            if self._closed:
                return
            if settings is not None:
                self._settings = settings
            now = time.monotonic()
            if self._watch_from is None or now >= self._until:
                self._watch_from = now
            self._until = now + self._settings.lease_s
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
                self._thread.start()
        self._wake.set()

    def unwatch(self) -> None:
        """Nobody watches any more: stop rendering now rather than at the lease's end."""
        with self._lock:
            self._end_watch(time.monotonic())
            self._until = 0.0

    def _end_watch(self, now: float) -> None:
        if self._watch_from is not None:
            self._stats.watched_s += max(0.0, min(now, self._until) - self._watch_from)
            self._watch_from = None

    def stats(self) -> StreamStats:
        with self._lock:
            now = time.monotonic()
            s = StreamStats(**{**asdict(self._stats), "per_camera": dict(self._stats.per_camera)})
            if self._watch_from is not None:
                s.watched_s += max(0.0, min(now, self._until) - self._watch_from)
            return s

    def close(self) -> None:
        with self._lock:
            self._end_watch(time.monotonic())
            self._closed, self._until = True, 0.0
        self._wake.set()
        self._slot.fresh.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=10)

    # ---- the stepping thread ----------------------------------------------------------------
    def on_tick(self, data: mujoco.MjData) -> None:
        """After a control period or a job, while watched: copy the state; send poses when due and moved."""
        if not self.active:
            return
        self._slot.put(data)
        now = time.monotonic()
        if now - self._pose_at < 0.8 / self._settings.pose_hz:  # 0.8: control ticks jitter around 50 ms
            return
        self._pose_at = now
        rows = pose_array(self._model, data, self._bodies, self._tcp)
        last = self._last_poses
        if last is not None and np.abs(rows[:, :3] - last[:, :3]).max() < POSE_TOL[0] \
                and np.abs(rows[:, 3:] - last[:, 3:]).max() < POSE_TOL[1]:
            return
        self._last_poses = rows
        self._pose_index += 1
        self._stats.poses += 1
        bodies = {n: tuple(r) for n, r in zip(self._names, rows.tolist(), strict=True)}
        self._sink("poses", StreamPoses(self._pose_index, float(data.time), time.time(), bodies).wire())

    # ---- the stream's thread ----------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._frames()
        except Exception as err:  # the stream is for viewers: it never takes the episode down
            log.exception("%s stopped", self._name)
            with self._lock:
                self._stats.error = f"{type(err).__name__}: {err}"

    def _frames(self) -> None:
        painter = _Painter(self._model)
        seen, last = -1, np.zeros(0)
        next_frame, index, last_set = 0.0, 0, -1e9
        try:
            while not self._closed:
                now = time.monotonic()
                if now >= self._until:
                    with self._lock:
                        self._end_watch(now)
                    self._wake.wait()
                    self._wake.clear()
                    continue
                s = self._settings
                period = 1.0 / s.frame_hz
                if now < next_frame:
                    self._wake.wait(next_frame - now)
                    self._wake.clear()
                    continue
                # Render the state of the control period that ends next, not of the one that ended up
                # to 50 ms ago: a frame's age counts from its state, and the wait costs no frame rate.
                self._slot.fresh.clear()
                self._slot.fresh.wait(FRESH_WAIT_S)
                version, t_sim, t_state, vector = painter.load(self._slot)
                unmoved = last.shape == vector.shape and np.abs(vector - last).max() < MOVED_TOL
                if painter.ready(s) and (version == seen or unmoved):
                    if version != seen:
                        self._stats.skipped_unmoved += 1
                        seen = version
                    self._slot.fresh.clear()
                    self._slot.fresh.wait(period)  # wakes at the next copied state (or after a period)
                    continue
                if self._lag_s() > MAX_LAG_S and now - last_set < 1.0 / BEHIND_HZ:
                    self._stats.skipped_behind += 1
                    next_frame = now + period
                    continue
                seen, last, last_set, index = version, vector, now, index + 1
                busy = 0.0
                for frame in painter.paint(s, s.cameras or self._cameras, index, t_sim, t_state):
                    with self._lock:
                        st = self._stats
                        st.images += 1
                        st.render_s += frame.render_s
                        st.encode_s += frame.encode_s
                        st.per_camera[frame.camera] = st.per_camera.get(frame.camera, 0) + 1
                    busy += frame.render_s + frame.encode_s
                    self._sink(f"frame:{frame.camera}", frame.wire())
                self._stats.frame_sets += 1
                next_frame = now + max(period, busy / (s.paused_budget if self._paused else s.budget))
        finally:
            painter.close()


class _Painter:
    """The stream thread's rendering: its own copy of the model (the stepping thread never shares
    it), one Renderer for the stream's size and antialiasing, one JPEG per image. Made, used and
    closed on the stream's thread only (its GL context is bound to it)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = copy.deepcopy(model)
        self.data = mujoco.MjData(self.model)
        self._samples = int(self.model.vis.quality.offsamples)
        self._renderer: mujoco.Renderer | None = None
        self._made: tuple[int, int, bool] | None = None

    def ready(self, s: StreamSettings) -> bool:
        """Its renderer is made for `s` (a new size must be drawn even if the scene stands still)."""
        return self._made == (s.width, s.height, s.antialias)

    def load(self, slot: _StateSlot) -> tuple[int, float, float, np.ndarray]:
        return slot.load(self.data)

    def paint(self, s: StreamSettings, cameras: Sequence[str], index: int, t_sim: float,
              t_state: float) -> Iterator[StreamFrame]:
        import cv2

        if not self.ready(s):
            self.close()
            self.model.vis.quality.offsamples = self._samples if s.antialias else 0  # read when the context is made
            self._renderer = mujoco.Renderer(self.model, height=s.height, width=s.width)
            self._made = (s.width, s.height, s.antialias)
        renderer = self._renderer
        assert renderer is not None
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        for camera in cameras:
            t_render, t0 = time.time(), time.perf_counter()
            renderer.update_scene(self.data, camera=camera)
            rgb = renderer.render()
            t1 = time.perf_counter()
            ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [int(cv2.IMWRITE_JPEG_QUALITY), s.jpeg_quality])
            if not ok:
                raise RuntimeError(f"JPEG encoding of the {camera} stream frame failed")
            yield StreamFrame(camera, index, t_sim, t_state, t_render, time.time(), t1 - t0, time.perf_counter() - t1,
                              s.width, s.height, buf.tobytes())

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer, self._made = None, None
