"""A whole episode through the OpenAI client, decided by the images and the prompt text.

A loopback HTTP server plays an OpenAI-compatible endpoint and answers every role from the
request itself:

- Locator: it decodes the JPEG images in the request and finds the requested object by its
  known colour (the catalog colour, hue and saturation in the decoded pixels; the largest
  connected blob), one box per image. It never reads the simulator.
- Executor: it parses the prompt text the client sent — the "Robot:" line (measured tool pose
  and gripper) and the "Target: ... from the tool now: ..." line (the harness's triangulated
  estimate and its offset) — into the inputs of the perception-mode oracle's policy
  (`sim.oracle.perception`), which then answers. It never reads the simulator either.
- Planner, Replanner, Verifier, Motion Supervisor, Scene Monitor, Memory: the perception-mode
  oracle's ground truth (they decide what a competent model would answer).

So pixels -> boxes -> the harness's triangulation -> offsets in the prompt -> actions is the only
way the robot learns where anything is. The test checks that the episode succeeds, that every
box came from coloured pixels in the request's images and is what the harness triangulated, that
the estimates the prompts reported lie near the true objects, and that every horizontal move
the Executor sent is the offset its prompt stated.
"""

from __future__ import annotations

import colorsys
import json
import math
import re
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray
from pydantic import BaseModel

from harness.config import EpisodeConfig
from harness.events import Event, TargetEstimatePayload, payloads
from harness.roles.base import load_prompt
from harness.roles.executor import EXECUTOR
from harness.roles.inputs import (
    ExecutorInput,
    MemoryInput,
    MonitorInput,
    PlannerInput,
    ReplannerInput,
    TargetView,
    VerifierInput,
)
from harness.roles.locator import LOCATOR
from harness.roles.memory import MEMORY
from harness.roles.monitor import MOTION_SUPERVISOR, SCENE_MONITOR
from harness.roles.planner import PLANNER
from harness.roles.replanner import REPLANNER
from harness.roles.subgoal import Subgoal
from harness.roles.verifier import VERIFIER
from harness.state import RobotState
from harness.vlm import OpenAIClient, OpenAIConfig
from harness.vlm.images import decode_data_url
from harness.vlm.protocol import VLMRequest
from sim.catalog import CATALOG, get_entry
from sim.env import TaskEnv
from sim.oracle import OracleVLM, perception
from sim.oracle.goal_parse import parse_goal
from sim.tasks import get_task

TASK, SEED = "put_ketchup_in_basket", 1
MIN_BLOB_PX = 30
ROLE_SPECS = {s.name: s for s in (PLANNER, REPLANNER, EXECUTOR, VERIFIER, MOTION_SUPERVISOR, SCENE_MONITOR, MEMORY,
                                  LOCATOR)}
_DIRS = {"forward": (0, 1.0), "backward": (0, -1.0), "left": (1, 1.0), "right": (1, -1.0), "up": (2, 1.0),
         "down": (2, -1.0)}


# ---- the Locator: colour blobs in the decoded JPEG --------------------------------------------
def colour_box(rgb: NDArray[np.uint8], rgba: tuple[float, float, float, float]) -> tuple[list[float], int] | None:
    """The bounding box of the largest blob of pixels of the catalog colour `rgba` (hue within
    12 degrees, saturation near the colour's), and its pixel count; None when there is none."""
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL).astype(float)
    hue, sat = hsv[..., 0] * 360.0 / 256.0, hsv[..., 1] / 255.0
    h, s, _ = colorsys.rgb_to_hsv(*rgba[:3])
    mask = (np.abs((hue - h * 360.0 + 180.0) % 360.0 - 180.0) < 12.0) & (sat > 0.6 * s) & (sat < min(1.0, 1.4 * s + 0.1))
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
    if n < 2:
        return None
    i = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, w, hh, area = (int(v) for v in stats[i])
    if area < MIN_BLOB_PX:
        return None
    return [float(x), float(y), float(x + w), float(y + hh)], area


# ---- reading a chat-completions request -----------------------------------------------------
def role_of(body: dict[str, Any]) -> str:
    system = body["messages"][0]["content"]
    for name, spec in ROLE_SPECS.items():
        if system.startswith(load_prompt(spec.prompt)):
            return name
    raise AssertionError(f"unrecognised system prompt: {system[:80]!r}")


def user_parts(body: dict[str, Any]) -> tuple[str, list[tuple[str, NDArray[np.uint8]]]]:
    """The first user turn's text and its images (label, decoded RGB), in order."""
    content = body["messages"][1]["content"]
    if isinstance(content, str):
        return content, []
    texts, images, label = [], [], ""
    for part in content:
        if part["type"] == "text":
            m = re.fullmatch(r'Image "([^"]+)":', part["text"])
            if m:
                label = m.group(1)
            elif not part["text"].startswith("[image:"):
                texts.append(part["text"])
        elif part["type"] == "image_url":
            url = part["image_url"]["url"]
            assert url.startswith("data:image/jpeg;base64,"), "images travel as JPEG data URLs"
            images.append((label, decode_data_url(url)))
    return "\n".join(texts), images


def line(text: str, prefix: str) -> str:
    for ln in text.splitlines():
        if ln.startswith(prefix):
            return ln[len(prefix):].strip()
    raise AssertionError(f"no {prefix!r} line in the prompt:\n{text}")


def offset_from_words(words: str) -> tuple[float, float, float]:
    """'120 mm forward, 35 mm left, 200 mm down' (or 'within 2 mm') as a base-frame vector."""
    out = [0.0, 0.0, 0.0]
    for amount, word in re.findall(r"(\d+(?:\.\d+)?) mm (forward|backward|left|right|up|down)", words):
        axis, sign = _DIRS[word]
        out[axis] += sign * float(amount)
    return (out[0], out[1], out[2])


def parse_robot(text: str) -> RobotState:
    """The "Robot:" line: tool pose, and the gripper as measured ("gripper commanded 0 mm, stopped
    at 41 mm: holding something", "gripper open at 85 mm (commanded 85 mm): not holding", ...)."""
    robot = line(text, "Robot:")
    m = re.search(r"tool at x=(-?\d+) y=(-?\d+) z=(-?\d+) mm \(roll (-?\d+), pitch (-?\d+), yaw (-?\d+) deg\)", robot)
    width = re.search(r"(?:stopped at|open at|closed at|moving, at) (\d+) mm", robot)
    commanded = re.search(r"commanded (\d+) mm", robot)
    assert m and width and commanded, f"unparsed Robot line: {robot}"
    x, y, z, r, p, yw = (float(v) for v in m.groups())
    w, c = float(width.group(1)), float(commanded.group(1))
    holding = "holding something" in robot
    return RobotState(tool_pos_mm=(x, y, z), tool_rpy_deg=(r, p, yw), gripper_width_mm=w,
                      gripper_closed=c < w - 2.0 or w <= 2.0 or c <= 2.0, holding=holding, gripper_commanded_mm=c,
                      gripper_stalled="stopped at" in robot)


def parse_target(text: str) -> TargetView | None:
    if "\nTarget: " not in "\n" + text:
        return None
    target = line(text, "Target:")
    m = re.match(r"(.+?) at x=(-?\d+) y=(-?\d+) z=(-?\d+) mm \(\+/- (\d+) mm, views disagree by (\d+) mm, from "
                 r"(.+?), located in cycle (\d+)\); from the tool now: (.+)$", target)
    if m is None:
        label = target.split(":")[0]
        assert target.endswith("not located in the camera views"), f"unparsed Target line: {target}"
        return TargetView(label=label, located=False)
    label, x, y, z, unc, dis, views, cycle, words = m.groups()
    return TargetView(label=label, located=True, position_mm=(float(x), float(y), float(z)),
                      offset_mm=offset_from_words(words), uncertainty_mm=float(unc), disagreement_mm=float(dis),
                      views=tuple(v.strip() for v in views.split(",")), cycle_located=int(cycle))


# ---- the server ----------------------------------------------------------------------------
@dataclass
class Exchange:
    role: str
    text: str
    answer: dict[str, Any]
    images: list[str] = field(default_factory=list)
    blobs: list[int] = field(default_factory=list)  # Locator: pixels behind each box
    target: TargetView | None = None  # Executor: what its prompt said


class PerceptionServer:
    """An OpenAI-compatible endpoint on 127.0.0.1 whose Locator and Executor answer from the
    request alone; `judge` (the oracle) answers the other roles from ground truth."""

    def __init__(self, judge: OracleVLM, instruction: Callable[[], str]) -> None:
        self.judge, self.instruction = judge, instruction
        self.exchanges: list[Exchange] = []
        self.plan: dict[str, Subgoal] = {}
        self._lock = threading.Lock()
        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), self._handler())
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self._httpd.server_address[1]}/v1"

    def __enter__(self) -> PerceptionServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=5)

    def of(self, role: str) -> list[Exchange]:
        with self._lock:
            return [e for e in self.exchanges if e.role == role]

    # ---- answers
    def answer(self, body: dict[str, Any]) -> dict[str, Any]:
        role = role_of(body)
        text, images = user_parts(body)
        ex = Exchange(role, text, {}, [label for label, _ in images])
        if role == "locator":
            ex.answer = self._locate(text, images, ex)
        elif role == "executor":
            ex.answer = self._execute(text, ex)
        else:
            ex.answer = self._judge(role, text)
        with self._lock:
            self.exchanges.append(ex)
        return ex.answer

    def _locate(self, text: str, images: list[tuple[str, NDArray[np.uint8]]], ex: Exchange) -> dict[str, Any]:
        wanted = line(text, "Find:")
        entry = get_entry(wanted.replace(" ", "_"))
        detections = []
        for label, rgb in images:
            found = colour_box(rgb, entry.rgba)
            if found is not None:
                detections.append({"camera": label, "label": wanted.replace("_", " "), "box": found[0]})
                ex.blobs.append(found[1])
        return {"detections": detections}

    def _execute(self, text: str, ex: Exchange) -> dict[str, Any]:
        instruction = line(text, "Overall task (context only):")
        goal = parse_goal(instruction, list(CATALOG))
        assert goal is not None, instruction
        obj, receiver, relation = goal
        description = line(text, "Your subgoal:")
        holding = True if description.startswith("grasp") else False if description.startswith("place") else None
        subgoal = Subgoal(description=description, success_criterion=line(text, "Success criterion:"),
                          expects_holding=holding)
        ex.target = parse_target(text)
        inputs = ExecutorInput(instruction=instruction, subgoal=subgoal, robot=parse_robot(text), target=ex.target)
        if holding is False:
            return perception.place(inputs, get_entry(obj), get_entry(receiver), relation)
        return perception.pick(inputs, get_entry(obj))

    def _judge(self, role: str, text: str) -> dict[str, Any]:
        instruction = self.instruction()
        inputs: BaseModel
        if role == "planner":
            inputs = PlannerInput(instruction=instruction)
        elif role == "replanner":
            inputs = ReplannerInput(instruction=instruction, reason="")
        elif role == "verifier":
            step = text.split("\n")[0]
            sub = self.plan.get(step.removeprefix("Step: ")) if step.startswith("Step: ") else None
            inputs = VerifierInput(instruction=instruction, subgoal=sub)
        elif role in ("motion_supervisor", "scene_monitor"):
            step = line(text, "Current step:")
            sub = next(s for d, s in self.plan.items() if step.startswith(d))
            log = re.split(r"Recent motions[^\n]*:\n", text, maxsplit=1)[1]
            recent = tuple(ln[2:] for ln in log.splitlines() if ln.startswith("- "))
            recent = tuple(r for r in recent if r != "(nothing yet)")
            running = re.search(r"^(?:Running now \(the images were taken during it\)|Just finished \(.*?\)): (.+)$",
                                text, re.MULTILINE)
            inputs = MonitorInput(role=role, instruction=instruction, subgoal=sub,  # type: ignore[arg-type]
                                  running=running.group(1) if running else "", recent=recent, motions=len(recent))
        else:
            inputs = MemoryInput(instruction=instruction)
        spec = ROLE_SPECS[role]
        result = self.judge.call(VLMRequest(role=role, messages=(), schema=spec.schema, inputs=inputs))
        answer: dict[str, Any] = json.loads(result.raw_text)
        if role in ("planner", "replanner"):
            for s in answer["subgoals"]:
                self.plan[s["description"]] = Subgoal.model_validate(s)
        return answer

    def _handler(self) -> type[BaseHTTPRequestHandler]:
        server = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, format: str, *args: Any) -> None:
                pass

            def do_POST(self) -> None:  # noqa: N802 - the http.server API
                body = json.loads(self.rfile.read(int(self.headers.get("Content-Length", "0"))))
                answer = server.answer(body)
                reply = {"id": "chatcmpl-perception", "object": "chat.completion", "created": int(time.time()),
                         "model": body.get("model", "perception-server"),
                         "choices": [{"index": 0, "finish_reason": "stop",
                                      "message": {"role": "assistant", "content": json.dumps(answer)}}],
                         "usage": {"prompt_tokens": 100, "completion_tokens": 20, "total_tokens": 120}}
                data = json.dumps(reply).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        return Handler


# ---- the test ------------------------------------------------------------------------------
@pytest.fixture
def env() -> Iterator[TaskEnv]:
    e = TaskEnv(get_task(TASK), seed=SEED)
    yield e
    e.close()


def _moves(answer: dict[str, Any]) -> tuple[float, float, float]:
    total = [0.0, 0.0, 0.0]
    for a in (answer.get("command") or {}).get("actions", []):
        if a["type"] == "move":
            axis, sign = _DIRS[a["direction"]]
            total[axis] += sign * a["distance_mm"]
    return (total[0], total[1], total[2])


def test_an_episode_through_the_openai_client_is_decided_by_the_images(env: TaskEnv) -> None:
    task = get_task(TASK)
    start = env.robot.snapshot()
    truth = {n: start.obj(n).position_mm for n in (task.target, task.receiver)}
    events: list[Event] = []
    with PerceptionServer(env.oracle(mode="perception"), lambda: env.goal.instruction) as server:
        client = OpenAIClient(OpenAIConfig(base_url=server.base_url, model="perception-server", api_key="test-key",
                                           read_timeout_s=30.0, max_retries=1))
        summary = env.run_episode(EpisodeConfig(), backend=client, sinks=[events.append])
        locator, executor = server.of("locator"), server.of("executor")
    assert summary["success"] is True and summary["failure"] is None, summary
    assert summary["backend"] == "openai" and summary["oracle"] is False

    # The Locator answered from pixels: two fixed views and the wrist per request, every box behind
    # a blob of the object's colour, for the object and then the receiver.
    asked = [line(e.text, "Find:") for e in locator]
    assert asked[0] == task.target and task.receiver in asked, asked
    for e in locator:
        assert {"front", "side"} <= set(e.images), e.images
        assert len(e.answer["detections"]) >= 2 and all(b >= MIN_BLOB_PX for b in e.blobs)
    # ... and those boxes are what the harness triangulated.
    estimates = payloads(events, TargetEstimatePayload)
    assert len(estimates) == len(locator)
    for est, e in zip(estimates, locator, strict=True):
        sent = {d["camera"]: tuple(d["box"]) for d in e.answer["detections"]}
        assert est.located and {c: tuple(b) for c, b in est.boxes.items()} == sent

    # The estimates the Executor was told lie where the objects are (not a pose it was handed).
    seen = {e.target.label: e.target for e in executor if e.target is not None and e.target.located}
    for name, (x, y, _z) in truth.items():
        t = seen[name]
        assert t.position_mm is not None
        assert math.hypot(t.position_mm[0] - x, t.position_mm[1] - y) < 20.0, (name, t.position_mm, (x, y))

    # Every horizontal move the Executor sent is the offset its prompt stated (rounded to 1 mm).
    horizontal = 0
    for e in executor:
        dx, dy, _ = _moves(e.answer)
        if abs(dx) + abs(dy) < 1.0:
            continue
        horizontal += 1
        assert e.target is not None and e.target.offset_mm is not None, e.text
        assert dx == pytest.approx(e.target.offset_mm[0], abs=1.5) and dy == pytest.approx(e.target.offset_mm[1], abs=1.5)
    assert horizontal >= 2  # over the object, then over the receiver

    # The grasp and the release heights came from the estimate too: a descent to the grasp height
    # of the located object (its catalog size), a release at the receiver's floor height.
    grasp = next(e for e in executor if any(a["type"] == "gripper" and a["state"] == "close"
                                            for a in (e.answer.get("command") or {}).get("actions", [])))
    assert grasp.target is not None and grasp.target.position_mm is not None
    bottom = max(0.0, grasp.target.position_mm[2] - get_entry(task.target).height_mm / 2)
    tool_z = parse_robot(grasp.text).tool_pos_mm[2]
    assert tool_z + _moves(grasp.answer)[2] == pytest.approx(perception.grasp_height_mm(get_entry(task.target), bottom),
                                                             abs=1.5)

