"""The worker process: one episode, isolated from the server.

Protocol (both ends are `multiprocessing.connection.Connection`s of a spawn-context `Pipe`):

* out (worker -> service), the one queue everything leaves through, in order:
  ``("event", Event-dict)``, ``("frame", {seq, camera, t_sim, t_wall, jpeg})``,
  ``("ack", {command, latency_s})``, ``("live", message)`` (the dashboard's stream, latest wins:
  `live_link.py`), ``("snapshot", {cycle, seq, t_sim, data})`` (one per executor cycle of a
  simulated episode: `fork_episode.py`), and last ``("done", summary)`` or ``("error", {failure, detail})``.
* cmd (service -> worker): ``("stop", reason, sent_at)``, ``("estop", "", sent_at)``,
  ``("prompt", text, sent_at)``, ``("stream", settings JSON or "off", sent_at)``. A thread blocks
  on it and applies each through the episode's `OperatorChannel` (a `stream` lease through the
  `LiveLink` to the simulator's `LiveStream`) at once. If the service goes away (EOF) the worker emergency-stops and
  exits: a robot must not move without its server. On the real arm (`spec["robot"]`, see
  `real_episode.py`) that e-stop is `XArmRobot.halt()` -> `set_state(4)`, and the worker also sets
  the data directory's "needs operator clear" flag before it exits.
"""

from __future__ import annotations

import json
import os
import queue
import threading
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from harness.actions import parse_action
from harness.events import Event
from harness.operator import OperatorChannel
from harness.state import Observation
from harness.vlm.protocol import VLM
from server.runner.live_link import LiveLink, LiveMarker

PARENT_GONE_EXIT = 75
_STOP = object()


def encode_jpeg(rgb: Any, quality: int = 80) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [int(cv2.IMWRITE_JPEG_QUALITY), quality])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return bytes(buf)


def _sender(outbox: queue.Queue[Any], out: Connection, live: LiveLink | None = None) -> None:
    while True:
        item = outbox.get()
        if item is _STOP:
            return
        if isinstance(item, LiveMarker):
            item = live.take(item) if live is not None else None
            if item is None:
                continue
        try:
            out.send(item)
        except (BrokenPipeError, OSError):
            return


def _commands(cmd: Connection, operator: OperatorChannel, outbox: queue.Queue[Any],
              parent_gone: Callable[[], None] | None = None, *, live: LiveLink | None = None) -> None:
    while True:
        try:
            kind, arg, sent_at = cmd.recv()
        except (EOFError, OSError):
            operator.emergency_stop()
            if parent_gone is not None:
                try:
                    parent_gone()
                finally:
                    os._exit(PARENT_GONE_EXIT)
            os._exit(PARENT_GONE_EXIT)
        message = ""
        try:
            if kind == "stop":
                operator.stop(arg or "operator stop")
            elif kind == "estop":
                operator.emergency_stop()
            elif kind == "prompt":
                operator.change_prompt(arg)
            elif kind == "stream":
                if live is None:
                    raise RuntimeError("this worker has no live stream")
                live.request(arg)
            elif kind == "takeover":
                operator.pause()
            elif kind == "handback":
                operator.resume()
            elif kind == "jog":
                message = operator.jog(parse_action(json.loads(arg)))
            outbox.put(("ack", {"command": kind, "latency_s": round(time.time() - sent_at, 6), "ok": True,
                                "message": message}))
        except Exception as err:  # a rejected command is reported, never fatal
            outbox.put(("ack", {"command": kind, "ok": False, "error": str(err)}))


def _mark_needs_clear(spec: dict[str, Any]) -> Callable[[], None]:
    def mark() -> None:
        from server.runner.needs_clear import NeedsClear

        NeedsClear(spec["data_dir"]).mark("the service went away during the episode (the worker stopped the arm "
                                          "with set_state(4))", spec.get("episode_id"))
    return mark


def make_backend(spec: dict[str, Any], env: Any, data_dir: str, endpoint: dict[str, Any] | None = None) -> VLM:
    """The episode's VLM from the job's `BackendSpec`; file names are resolved under `data_dir`.

    An openai backend runs only against `endpoint`, the server's resolution of the endpoint the
    job named (URL and key from the server's configuration): never a URL from the request."""
    from pathlib import Path

    from server.backend_spec import BackendSpec

    fields = dict(spec)
    recordings = Path(data_dir) / "recordings"
    if fields.get("replay_from"):
        path = recordings / fields["replay_from"]
        if not path.is_file():  # named as the request gave it: the server's paths stay private
            raise FileNotFoundError(f"no recording {fields['replay_from']!r} in the data directory's recordings")
        fields["replay_from"] = str(path)
    if fields.get("record_to"):
        path = recordings / fields["record_to"]
        path.parent.mkdir(parents=True, exist_ok=True)
        fields["record_to"] = str(path)
    backend = BackendSpec.model_validate(fields)
    if backend.name == "openai" and (endpoint is None or backend.base_url):
        raise ValueError("a service job's openai backend needs one of the server's configured endpoints")
    return backend.build(env, endpoint if backend.name == "openai" else None)


def run_worker(spec: dict[str, Any], out: Connection, cmd: Connection) -> None:
    """Entry point of the worker process (`spec` is plain data: it crosses a spawn boundary)."""
    outbox: queue.Queue[Any] = queue.Queue()
    live = LiveLink(outbox)
    sender = threading.Thread(target=_sender, args=(outbox, out, live), name="worker-sender", daemon=True)
    sender.start()
    operator = OperatorChannel()
    real = spec.get("robot") is not None
    threading.Thread(target=_commands, args=(cmd, operator, outbox, _mark_needs_clear(spec) if real else None),
                     kwargs={"live": live}, name="worker-commands", daemon=True).start()

    def sink(event: Event) -> None:
        outbox.put(("event", event.model_dump(mode="json")))

    def frame_sink(seq: int, camera: str, obs: Observation) -> None:
        frame = obs.frames[camera]
        outbox.put(("frame", {"seq": seq, "camera": camera, "t_sim": frame.t_sim, "t_wall": time.time(),
                              "jpeg": encode_jpeg(frame.rgb)}))

    try:
        if real:
            from server.runner.real_episode import run_real_episode

            def backend() -> VLM:
                return make_backend(spec.get("backend") or {}, None, spec["data_dir"], spec.get("endpoint"))

            outbox.put(("done", run_real_episode(spec, backend, operator, [sink], frame_sink)))
            return
        from harness.config import EpisodeConfig
        from server.runner.fork_episode import fork_backend, fork_start, snapshot_sink
        from sim.env import TaskEnv
        from sim.tasks import get_task
        from sim.tasks.perturbed import perturbed_task

        config = EpisodeConfig.model_validate(spec.get("config") or {})
        task = get_task(spec["task"])
        if spec.get("perturb"):
            task = perturbed_task(task, spec["perturb"])
        with TaskEnv(task, seed=int(spec["seed"]), clock=spec.get("clock") or task.clock) as env:
            live.attach(env.robot.live_stream(live.put))  # renders only while the service renews a lease
            try:
                vlm = fork_backend(spec) or make_backend(spec.get("backend") or {}, env, spec["data_dir"],
                                                         spec.get("endpoint"))
                summary = env.run_episode(config, backend=vlm, sinks=[sink], operator=operator,
                                          frame_sink=frame_sink, episode_id=spec["episode_id"],
                                          record_frames_hz=spec.get("record_frames_hz"),
                                          snapshots=snapshot_sink(outbox), fork=fork_start(spec))
            finally:
                stream_stats = live.detach()
        summary["live_stream"] = stream_stats
        outbox.put(("done", summary))
    except BaseException as err:
        from server.runner.needs_clear import ArmNeedsClear

        detail = "".join(traceback.format_exception_only(type(err), err)).strip()
        failure = "arm_needs_clear" if isinstance(err, ArmNeedsClear) else "worker_error"
        outbox.put(("error", {"failure": failure, "detail": detail[:2000]}))
    finally:
        outbox.put(_STOP)
        sender.join(timeout=30)
