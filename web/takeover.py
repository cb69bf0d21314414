"""The operator's takeover controls: pause the harness, jog the arm (buttons and keys), hand back.

Only an operator gets them. Every jog is one mid-level action (`harness.actions`) sent to the
episode, which runs it through its own controller and safety envelope; a refusal (outside the
workspace, a step too long, the harness not paused yet) comes back as a red notification with
the controller's reason. Keys are viser commands with hotkeys (also in the command palette,
Ctrl/Cmd+K); they avoid W/A/S/D/Q/E and the arrows, which move viser's camera, and viser ignores
them while a text field has the focus. A stop and an emergency stop stay where they are, in
the Live tab, and always win.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import viser

from web.control_protocol import ControlError

if TYPE_CHECKING:
    from web.view import View

MOVES = ("forward", "backward", "left", "right", "up", "down")
ROTATIONS = ("yaw_left", "yaw_right")
GRIPPER = ("open", "close")
Key = Literal["I", "K", "J", "L", "U", "N", "Z", "X", "O", "C", "T", "H"]  # viser's hotkey names for them
KEYS: dict[Key, tuple[str, str]] = {
    "I": ("move", "forward"), "K": ("move", "backward"), "J": ("move", "left"), "L": ("move", "right"),
    "U": ("move", "up"), "N": ("move", "down"), "Z": ("rotate", "yaw_left"), "X": ("rotate", "yaw_right"),
    "O": ("gripper", "open"), "C": ("gripper", "close"),
}
"""Jog hotkeys: key -> (action type, direction or gripper state)."""
TAKE_KEY: Key = "T"
HAND_BACK_KEY: Key = "H"
DEFAULT_STEP_MM, DEFAULT_ANGLE_DEG = 20.0, 15.0
YOU_HAVE_IT = "**You have the arm** (the harness holds at its next action boundary). Jog, then hand back."
HARNESS_HAS_IT = "The harness has the arm."


@dataclass
class TakeoverControls:
    """Handles of one operator's takeover inputs."""

    status: Any = None
    take: Any = None
    hand_back: Any = None
    step_mm: Any = None
    angle_deg: Any = None
    move: Any = None
    rotate: Any = None
    gripper: Any = None
    commands: list[Any] = field(default_factory=list)


def jog_action(kind: str, which: str, step_mm: float, angle_deg: float) -> dict[str, Any]:
    """The action a jog button or key asks for (validated by the service and the controller)."""
    if kind == "move":
        return {"type": "move", "direction": which, "distance_mm": float(step_mm)}
    if kind == "rotate":
        return {"type": "rotate", "direction": which, "angle_deg": float(angle_deg)}
    if kind == "gripper":
        return {"type": "gripper", "state": which}
    raise ValueError(f"unknown jog kind {kind!r}; valid: move, rotate, gripper")


def key_help() -> str:
    keys = ", ".join(f"{k} {which.replace('_', ' ')}" for k, (_, which) in KEYS.items())
    return f"Keys: {keys}; {TAKE_KEY} take over, {HAND_BACK_KEY} hand back."


def build_takeover(view: View, gui: viser.GuiApi) -> TakeoverControls:
    """The takeover folder of the Live tab, and the hotkeys, for an operator's client."""
    t = TakeoverControls()
    with gui.add_folder("Takeover"):
        t.status = gui.add_markdown(HARNESS_HAS_IT)
        t.take = gui.add_button("Take over", color="orange", icon=viser.Icon.HAND_STOP)
        t.take.on_click(lambda _: act(view, t, "take_over"))
        t.step_mm = gui.add_number("Jog step (mm)", DEFAULT_STEP_MM, min=1.0, max=300.0, step=1.0)
        t.angle_deg = gui.add_number("Jog angle (deg)", DEFAULT_ANGLE_DEG, min=1.0, max=90.0, step=1.0)
        t.move = gui.add_button_group("Move", MOVES)
        t.move.on_click(lambda e: _jog(view, t, "move", str(e.target.value)))
        t.rotate = gui.add_button_group("Rotate", ROTATIONS)
        t.rotate.on_click(lambda e: _jog(view, t, "rotate", str(e.target.value)))
        t.gripper = gui.add_button_group("Gripper", GRIPPER)
        t.gripper.on_click(lambda e: _jog(view, t, "gripper", str(e.target.value)))
        t.hand_back = gui.add_button("Hand back", color="green", icon=viser.Icon.PLAYER_PLAY)
        t.hand_back.on_click(lambda _: act(view, t, "hand_back"))
        gui.add_markdown(key_help())
    for key, (kind, which) in KEYS.items():
        cmd = gui.add_command(f"Jog: {kind} {which.replace('_', ' ')}", hotkey=key)
        cmd.on_trigger(_on_key(view, t, kind, which))
        t.commands.append(cmd)
    take = gui.add_command("Take over the arm", hotkey=TAKE_KEY)
    take.on_trigger(lambda _: act(view, t, "take_over"))
    back = gui.add_command("Hand the arm back", hotkey=HAND_BACK_KEY)
    back.on_trigger(lambda _: act(view, t, "hand_back"))
    t.commands += [take, back]
    return t


def _on_key(view: View, t: TakeoverControls, kind: str, which: str) -> Callable[[Any], None]:
    return lambda _: _jog(view, t, kind, which)


def _jog(view: View, t: TakeoverControls, kind: str, which: str) -> None:
    act(view, t, "jog", jog_action(kind, which, float(t.step_mm.value), float(t.angle_deg.value)))


def _show(t: TakeoverControls, text: str) -> None:
    t.status.content = text


def act(view: View, t: TakeoverControls, kind: str, arg: dict[str, Any] | None = None) -> None:
    """A takeover request from a viser callback thread: checks the role, calls the control and
    posts the answer (or the refusal) as a notification to the view's worker thread."""
    title = {"take_over": "Take over", "jog": "Jog", "hand_back": "Hand back"}[kind]
    if view.role != "operator":
        view.post(view.notify, "Not allowed", f"{title.lower()} needs the operator token", False)
        return
    control, episode = view.dash.control, view.episode_id
    try:
        if episode is None:
            raise ControlError("no episode selected")
        if kind == "take_over":
            msg = control.take_over(episode)
            view.post(_show, t, YOU_HAVE_IT)
        elif kind == "hand_back":
            msg = control.hand_back(episode)
            view.post(_show, t, HARNESS_HAS_IT)
        else:
            assert arg is not None
            msg = control.jog(episode, arg)
        view.post(view.notify, title, msg)
    except ControlError as err:
        view.post(view.notify, f"{title} refused", str(err), False)
    except Exception as err:  # never let a callback die silently
        view.post(view.notify, f"{title} failed", f"{type(err).__name__}: {err}", False)
