"""The per-client GUI: live controls, launch form and replay transport, gated by the client's role.

A viewer sees everything and may stop and emergency-stop; only an operator gets the launch form,
the prompt box, the outcome buttons and the takeover controls (`web.takeover`: pause the harness,
jog the arm by buttons and keys, hand back); the actions check the role again when pressed.
Callbacks never touch view state: they post to the dashboard's single worker thread.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import viser

from harness.config import ABLATIONS
from web.takeover import TakeoverControls, build_takeover

if TYPE_CHECKING:
    from web.view import View

FOLLOW_LATEST = "follow the latest episode"
NO_EPISODES = "(no stored episodes)"
NO_ENDPOINTS = "(no model endpoints configured)"
SPEEDS = ("0.5x", "1x", "2x", "5x", "10x")


@dataclass
class Controls:
    """Handles of one client's inputs."""

    live_pick: Any = None
    stop: Any = None
    estop: Any = None
    prompt_text: Any = None
    prompt_send: Any = None
    outcome_ok: Any = None
    outcome_bad: Any = None
    task: Any = None
    seed: Any = None
    backend: Any = None
    clock: Any = None
    latency_ms: Any = None
    noise: Any = None
    model: Any = None  # openai: "endpoint · model", one of the server's configured pairs
    ablations: dict[str, Any] = field(default_factory=dict)
    launch: Any = None
    replay_pick: Any = None
    replay_open: Any = None
    timeline: Any = None
    play: Any = None
    speed: Any = None
    fork: Any = None
    takeover: TakeoverControls | None = None


def _user(handler: Callable[[viser.GuiEvent[Any]], None]) -> Callable[[viser.GuiEvent[Any]], None]:
    """Run only for a person's input, not for the server setting a value."""
    def wrapped(event: viser.GuiEvent[Any]) -> None:
        if event.client is not None:
            handler(event)
    return wrapped


def model_choices(endpoints: list[dict[str, Any]]) -> dict[str, tuple[str, str]]:
    """The launch form's model options: label "endpoint · model" -> (endpoint, model), from the
    server's configured endpoints (names and models only: the form never sees a URL or a key)."""
    return {f"{e['name']} · {m}": (str(e["name"]), str(m)) for e in endpoints for m in e.get("models", [])}


def build_controls(view: View, gui: viser.GuiApi, tasks: list[str], backends: list[str],
                   models: dict[str, tuple[str, str]] | None = None) -> Controls:
    c = Controls()
    operator = view.role == "operator"
    tabs = gui.add_tab_group(order=1)
    with tabs.add_tab("Live", viser.Icon.PLAYER_PLAY):
        c.live_pick = gui.add_dropdown("Episode", (FOLLOW_LATEST,), initial_value=FOLLOW_LATEST)
        c.live_pick.on_update(_user(lambda e: view.post(view.pick_live, e.target.value)))
        if view.role is None:
            gui.add_markdown("Read-only: open the dashboard through the service at `/dashboard/?token=...` "
                             "to control episodes.")
        else:
            c.stop = gui.add_button("Stop", color="orange", icon=viser.Icon.PLAYER_STOP)
            c.stop.on_click(lambda _: view.act("stop"))
            c.estop = gui.add_button("Emergency stop", color="red", icon=viser.Icon.ALERT_OCTAGON)
            c.estop.on_click(lambda _: view.act("estop"))
        if operator:
            c.prompt_text = gui.add_text("New prompt", "", hint="a new instruction for the running episode")
            c.prompt_send = gui.add_button("Send prompt", icon=viser.Icon.SEND)
            c.prompt_send.on_click(lambda _: view.act("prompt", str(c.prompt_text.value)))
            c.outcome_ok = gui.add_button("Mark success", color="green", icon=viser.Icon.CHECK)
            c.outcome_ok.on_click(lambda _: view.act("outcome", "success"))
            c.outcome_bad = gui.add_button("Mark failure", color="gray", icon=viser.Icon.X)
            c.outcome_bad.on_click(lambda _: view.act("outcome", "failure"))
            c.takeover = build_takeover(view, gui)
    with tabs.add_tab("Launch", viser.Icon.ROCKET):
        if not operator:
            gui.add_markdown("Launching needs the operator token.")
        else:
            c.task = gui.add_dropdown("Task", tuple(tasks) or ("(no tasks)",),
                                      initial_value=tasks[0] if tasks else "(no tasks)")
            c.seed = gui.add_number("Seed", 0, min=0, max=2**31 - 1, step=1)
            c.backend = gui.add_dropdown("Backend", tuple(backends) or ("oracle",),
                                         initial_value="oracle" if "oracle" in backends or not backends else backends[0])
            c.clock = gui.add_dropdown("Clock", ("paused", "realtime"), initial_value="paused")
            c.latency_ms = gui.add_number("Oracle latency (ms)", 0, min=0, max=60000, step=10)
            c.noise = gui.add_text("Oracle noise", "", hint="e.g. wrong_target=0.2,premature_done=0.1")
            labels = tuple(models or ()) or (NO_ENDPOINTS,)
            c.model = gui.add_dropdown("Model (openai)", labels, initial_value=labels[0],
                                       hint="openai: one of the server's configured endpoints and models")
            for name in ABLATIONS:
                c.ablations[name] = gui.add_checkbox(name, False)
            c.launch = gui.add_button("Launch", color="blue", icon=viser.Icon.ROCKET)
            c.launch.on_click(lambda _: view.act("launch", _launch_spec(c, models or {})))
    with tabs.add_tab("Replay", viser.Icon.HISTORY):
        c.replay_pick = gui.add_dropdown("Stored episode", (NO_EPISODES,), initial_value=NO_EPISODES)
        c.replay_open = gui.add_button("Open replay", icon=viser.Icon.FOLDER_OPEN)
        c.replay_open.on_click(lambda _: view.post(view.open_replay, str(c.replay_pick.value)))
        c.timeline = gui.add_slider("Time (s)", 0.0, 1.0, 0.05, 0.0, disabled=True)
        c.timeline.on_update(_user(lambda e: view.post(view.scrub, float(e.target.value))))
        c.play = gui.add_button("Play / pause", icon=viser.Icon.PLAYER_PLAY, disabled=True)
        c.play.on_click(lambda _: view.post(view.toggle_play))
        c.speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
        if operator:  # a new episode from the replayed one's snapshot at the cursor (web.replay)
            c.fork = gui.add_button("Fork from here", icon=viser.Icon.GIT_FORK, hint=(
                "a new episode from this episode's state at the cursor's executor cycle, with the Launch tab's "
                "backend and ablations (backend replay: this episode's own answers)"))
            c.fork.on_click(lambda _: view.act("fork", _launch_spec(c, models or {})))
    return c


def _launch_spec(c: Controls, models: dict[str, tuple[str, str]]) -> dict[str, Any]:
    endpoint, model = models.get(str(c.model.value), ("", ""))
    return launch_spec(task=str(c.task.value), seed=int(c.seed.value), backend=str(c.backend.value),
                       clock=str(c.clock.value), latency_ms=float(c.latency_ms.value), noise=str(c.noise.value),
                       endpoint=endpoint, model=model,
                       ablations=[name for name, box in c.ablations.items() if box.value])


def launch_spec(*, task: str, seed: int, backend: str, clock: str, latency_ms: float = 0.0, noise: str = "",
                endpoint: str = "", model: str = "", ablations: list[str] | None = None) -> dict[str, Any]:
    """The launch form's values as a launch request; fields that do not apply to the chosen
    backend are left out (the service validates the rest and reports errors). An openai launch
    names a configured endpoint and model, never a URL."""
    spec: dict[str, Any] = {"name": backend}
    if backend == "oracle":
        if latency_ms > 0:
            spec["oracle_latency_ms"] = latency_ms
        if noise.strip():
            spec["oracle_noise"] = noise.strip()
    elif backend == "openai":
        if endpoint.strip():
            spec["endpoint"] = endpoint.strip()
        if model.strip():
            spec["model"] = model.strip()
    return {"task": task, "seed": seed, "backend": spec, "clock": clock, "ablations": list(ablations or [])}
