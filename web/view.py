"""One browser client's view: which episode it watches (live or replayed), its panels and scene.

All methods except `act` run on the dashboard's worker thread (via `post`), so view state has a
single writer. `act` runs on viser's callback threads: it checks the role and calls the control.
A live view also gets the dashboard's stream (web/live.py): its frames go to the camera panels
(web/camera_panels.py), its poses to the 3D mirror, each where newer than the events' own.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import viser

from web import panels
from web.camera_panels import CameraPanels, EventImage
from web.control_protocol import ControlError, Message
from web.live import LiveFrame, LivePoses
from web.operator_panel import FOLLOW_LATEST, NO_EPISODES, build_controls
from web.replay import Timeline, fork_from_cursor
from web.scene import SceneMirror
from web.state import EpisodeState

if TYPE_CHECKING:
    from web.dashboard import Dashboard

RENDER_PERIOD_S = 0.04  # at most 25 redraws a second per client: the stream's 20 Hz poses, no flood
OPERATOR_ONLY = ("prompt", "launch", "outcome", "fork")


class View:
    def __init__(self, dash: Dashboard, client: viser.ClientHandle, role: str | None) -> None:
        self.dash, self.client, self.role = dash, client, role
        self.state = EpisodeState()
        self.mode = "live"
        self.follow_latest = True
        self.episode_id: str | None = None
        self.task = ""
        self.notice = ""
        self.live_poses: LivePoses | None = None
        self._token = 0
        self._unsub: Callable[[], None] | None = None
        self._html: dict[str, str] = {}
        self.timeline: Timeline | None = None
        self.playing = False
        self._play_clock = 0.0
        self.dirty = True
        self._rendered_at = 0.0
        self._episode_labels: dict[str, str] = {}
        gui = client.gui
        self.status_html = gui.add_html("", order=0)
        self.controls = build_controls(self, gui, dash.task_ids, dash.backend_names, dash.model_choices)
        self.boxes: dict[str, Any] = {}
        for key, title in (("plan", "Plan"), ("proposal", "Executor"), ("alerts", "Monitor alerts"),
                           ("verdicts", "Verifier and memory"), ("latency", "Models")):
            with gui.add_folder(title, order=10 + len(self.boxes)):
                self.boxes[key] = gui.add_html("")
        self.cam_folder = gui.add_folder("Cameras", order=30)
        self.mirror = SceneMirror(client.scene)
        self.cameras = CameraPanels(client, self.cam_folder, self.mirror, dash.stream_stats)

    # ---- plumbing ------------------------------------------------------------------------
    def post(self, fn: Callable[..., None], *args: Any) -> None:
        self.dash.post(fn, *args)

    def close(self) -> None:
        if self._unsub is not None:
            self._unsub()
            self._unsub = None
        self._token += 1

    def notify(self, title: str, body: str, ok: bool = True) -> None:
        self.client.add_notification(title, body, auto_close_seconds=6.0, color="green" if ok else "red")
        self.notice = f"{title}: {body}"
        self.dirty = True

    # ---- operator actions (viser callback threads) ------------------------------------------
    def act(self, kind: str, arg: Any = None) -> None:
        if self.role is None or (kind in OPERATOR_ONLY and self.role != "operator"):
            self.post(self.notify, "Not allowed", f"{kind} needs the operator token", False)
            return
        control, episode = self.dash.control, self.episode_id
        try:
            if kind == "launch":
                new_id = control.launch(**arg)
                self.post(self.follow, new_id, False)
                self.post(self.notify, "Launched", f"episode {new_id}: {arg['task']} seed {arg['seed']}")
                return
            if kind == "fork":  # "fork from here" on the replay timeline
                timeline = self.timeline
                if timeline is None or self.mode != "replay":
                    raise ControlError("open a stored episode in the Replay tab first")
                new_id, cycle = fork_from_cursor(timeline, arg["backend"], arg["ablations"])
                self.post(self.follow, new_id, False)
                self.post(self.notify, "Forked", f"episode {new_id} from {timeline.episode_id} at cycle {cycle}")
                return
            if episode is None:
                raise ControlError("no episode selected")
            if kind == "stop":
                msg = control.stop(episode)
            elif kind == "estop":
                msg = control.estop(episode)
            elif kind == "prompt":
                if not str(arg).strip():
                    raise ControlError("type a new instruction first")
                msg = control.prompt(episode, str(arg))
            elif kind == "outcome":
                msg = control.mark_outcome(episode, arg == "success")
            else:
                raise ControlError(f"unknown action {kind!r}")
            self.post(self.notify, kind.capitalize(), msg)
        except ControlError as err:
            self.post(self.notify, f"{kind.capitalize()} refused", str(err), False)
        except Exception as err:  # never let a callback die silently
            self.post(self.notify, f"{kind.capitalize()} failed", f"{type(err).__name__}: {err}", False)

    # ---- what to watch ------------------------------------------------------------------
    def pick_live(self, label: str) -> None:
        if label == FOLLOW_LATEST:
            self.follow_latest = True
            self.dash.refresh_now()
            return
        episode_id = self._episode_labels.get(label)
        if episode_id:
            self.follow(episode_id, False)

    def follow(self, episode_id: str, auto: bool = True) -> None:
        """Watch an episode live (its stored events first, then as they happen)."""
        self.close()
        self.follow_latest = auto
        self._reset(episode_id, "live")
        token = self._token
        self._unsub = self.dash.control.subscribe(episode_id, 0, lambda m: self.dash.post(self.on_message, token, m))

    def _reset(self, episode_id: str, mode: str) -> None:
        self.mode, self.episode_id = mode, episode_id
        info = self.dash.episode_info.get(episode_id) or self.dash.control.episode(episode_id) or {}
        self.task = str(info.get("task", ""))
        self.state = EpisodeState(episode_id=episode_id, instruction=str(info.get("instruction", "")),
                                  status=str(info.get("status", "queued")))
        self.cameras.clear()
        self.live_poses = None
        self.timeline, self.playing = None, False
        self.mirror.clear()
        self.dirty = True
        timeline = self.controls.timeline
        timeline.disabled = mode != "replay"
        self.controls.play.disabled = mode != "replay"

    def on_message(self, token: int, msg: Message) -> None:
        if token != self._token:
            return
        kind = msg.get("type")
        if kind == "event":
            self.state.apply(msg["event"])
        elif kind == "frame":
            self.cameras.event_frame(str(msg["camera"]), EventImage(int(msg["seq"]), msg["jpeg"],
                                                                    float(msg.get("t_sim") or 0.0),
                                                                    float(msg.get("t_wall") or 0.0)))
        elif kind == "live":
            live = msg["live"]
            if isinstance(live, LiveFrame):
                self.cameras.live_frame(live)
            elif isinstance(live, LivePoses):
                self.live_poses = live
                self.dash.stream_stats.got_poses(live)
        elif kind == "status":
            self.state.set_status(str(msg["status"]), msg)
        self.dirty = True

    def on_episodes(self, episodes: list[dict[str, Any]]) -> None:
        """The recent-episode list changed: refresh the pickers, and follow a new one if asked."""
        self._episode_labels = {f"{e['id']} · {e['task']} · {e['status']}": e["id"] for e in episodes}
        labels = tuple(self._episode_labels)
        live = self.controls.live_pick
        current = live.value
        live.options = (FOLLOW_LATEST, *labels)
        if current in live.options:
            live.value = current
        ended = tuple(lbl for lbl, e in zip(labels, episodes, strict=True) if e["status"] not in ("queued", "running"))
        replay = self.controls.replay_pick
        chosen = replay.value
        replay.options = ended or (NO_EPISODES,)
        if chosen in replay.options:
            replay.value = chosen
        if self.follow_latest and self.mode == "live":
            running = [e for e in episodes if e["status"] == "running"] or episodes[:1]
            if running and running[0]["id"] != self.episode_id:
                self.follow(running[0]["id"], True)

    # ---- replay ---------------------------------------------------------------------------
    def open_replay(self, label: str) -> None:
        episode_id = self._episode_labels.get(label, label if label != NO_EPISODES else "")
        if not episode_id:
            self.notify("Replay", "pick a stored episode first", False)
            return
        self.close()
        self.follow_latest = False
        self._reset(episode_id, "replay")
        self.timeline = Timeline(self.dash.control, episode_id)
        slider = self.controls.timeline
        slider.max = max(self.timeline.duration, 0.05)
        slider.value = 0.0
        self.scrub(0.0)
        self.playing = True
        self._play_clock = time.monotonic()

    def scrub(self, t: float) -> None:
        if self.timeline is None:
            return
        self.state = self.timeline.seek(t)
        if self.timeline.t >= self.timeline.duration:
            info = self.dash.control.episode(self.timeline.episode_id) or {}
            if info.get("status"):
                self.state.set_status(str(info["status"]))
        for camera in list(self.timeline.frames):
            got = self.timeline.frame(camera)
            if got is not None:
                self.cameras.event_frame(camera, EventImage(got[0], got[1], 0.0, 0.0))
        self.dirty = True

    def toggle_play(self) -> None:
        if self.timeline is None:
            return
        if not self.playing and self.timeline.t >= self.timeline.duration:
            self.scrub(0.0)
        self.playing = not self.playing
        self._play_clock = time.monotonic()
        self.dirty = True

    def tick(self) -> None:
        if self.timeline is None or not self.playing:
            return
        now = time.monotonic()
        speed = float(str(self.controls.speed.value).rstrip("x"))
        t = self.timeline.t + (now - self._play_clock) * speed
        self._play_clock = now
        if t >= self.timeline.duration:
            t, self.playing = self.timeline.duration, False
        self.controls.timeline.value = round(t, 2)
        self.scrub(t)

    # ---- drawing --------------------------------------------------------------------------
    def _set(self, key: str, handle: Any, html: str) -> None:
        if self._html.get(key) != html:
            self._html[key] = html
            handle.content = html

    def wait_s(self) -> float | None:
        """Seconds until this view may redraw (None: nothing to redraw); the dashboard's loop wakes then."""
        if not self.dirty:
            return None
        return max(0.0, RENDER_PERIOD_S - (time.monotonic() - self._rendered_at))

    def render(self) -> None:
        now = time.monotonic()
        if not self.dirty or now - self._rendered_at < RENDER_PERIOD_S:
            return
        self._rendered_at = now
        self.dirty = False
        with self.client.atomic():
            self._draw()

    def _draw(self) -> None:
        s = self.state
        mode = "replay" if self.mode == "replay" else ("live · following latest" if self.follow_latest else "live")
        status = panels.status_panel(s, mode, self.task)
        if self.timeline is not None:
            status += (f'<div data-mm="replay" data-t="{self.timeline.t:.2f}" data-playing="{int(self.playing)}"'
                       f' style="font-size:0.8em">replay {self.timeline.t:.1f} / {self.timeline.duration:.1f} s'
                       f'{" ▶" if self.playing else " ❚❚"}</div>')
        if self.notice:
            status += f'<div data-mm="notice" style="font-size:0.75em;color:#666">{panels.escape(self.notice)}</div>'
        self._set("status", self.status_html, status)
        self._set("plan", self.boxes["plan"], panels.plan_panel(s))
        self._set("proposal", self.boxes["proposal"], panels.proposal_panel(s))
        self._set("alerts", self.boxes["alerts"], panels.alerts_panel(s))
        self._set("verdicts", self.boxes["verdicts"], panels.verdicts_panel(s))
        self._set("latency", self.boxes["latency"], panels.latency_panel(s))
        live = self.live_poses
        if self.mirror.sync(s, live) and live is not None:
            self.dash.stream_stats.drew_poses(live)
        names = [c.name for c in s.scene.cameras] if s.scene is not None else []
        if self.cameras.draw(names):
            self.dirty = True  # come back for a frustum image when its period is up
