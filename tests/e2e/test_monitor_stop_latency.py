"""A Monitor STOP from a real (loopback) OpenAI-compatible endpoint reaches the robot within one
50 ms motion sub-step of the answer arriving (issue 10)."""

from __future__ import annotations

import threading
import time

from harness.config import Budgets, EpisodeConfig
from harness.episode import Episode
from harness.robot import CancelToken, RobotStep
from harness.testing import FakeRobot, ScriptedVLM, quiet_monitor
from harness.vlm import OpenAIClient, OpenAIConfig
from harness.vlm.protocol import T, VLMRequest, VLMResult
from tests.harness.fakeloop import Recorder, memory_notes, move, plan, propose
from tests.harness.vlm_server import Reply, ScriptedVLMServer

STOP = {"level": "stop", "category": "wrong_target", "message": "descending onto the butter"}
SUBSTEP_WALL_S = 0.05  # FakeRobot paced so that one 50 ms sub-step of robot time takes 50 ms of wall time


class Timed:
    """Wraps a backend and records the wall time each answer got back to the harness."""

    def __init__(self, inner: OpenAIClient) -> None:
        self.inner, self.name, self.is_oracle = inner, inner.name, False
        self.returned: list[float] = []

    def call(self, request: VLMRequest[T]) -> VLMResult[T]:
        result = self.inner.call(request)
        self.returned.append(time.monotonic())
        return result


def test_a_stop_from_an_http_endpoint_stops_the_arm_within_one_substep() -> None:
    substeps: list[tuple[float, int]] = []
    lock = threading.Lock()

    def clock(robot: FakeRobot, step: RobotStep, substep: int, cancel: CancelToken) -> None:
        with lock:
            substeps.append((time.monotonic(), substep))

    robot = FakeRobot(substep_hook=clock, wall_s_per_substep=SUBSTEP_WALL_S)
    with ScriptedVLMServer() as server:
        # The Motion Supervisor's first call (as the move starts) answers after 300 ms: STOP.
        server.push(Reply.answer(STOP, delay_s=0.3), *[Reply.answer({"level": "none", "category": "none"})] * 5)
        client = OpenAIClient(OpenAIConfig(base_url=server.base_url, api_key="k", model="supervisor"))
        supervisor = Timed(client)
        vlm = ScriptedVLM({
            "planner": [plan(("descend", None))],
            "executor": [propose("down", move("down", 150), move("left", 50))],  # 1.5 s of motion, then more
            "verifier": [{"success": False, "reason": "stopped"}],
            "scene_monitor": quiet_monitor, "memory": memory_notes,
        }, repeat_last=True)
        rec = Recorder()
        config = EpisodeConfig(budgets=Budgets(attempts_per_subgoal=1), ablations=frozenset({"no-replan"}))
        Episode(robot, vlm, "descend", config, sinks=[rec], sim_clock=robot.sim_time, monitor_period_s=5.0,
                per_role={"motion_supervisor": supervisor}).run()
        client.close()
    assert supervisor.returned, "the supervisor was never asked"
    arrived = supervisor.returned[0]
    assert robot.outcomes[0].status == "cancelled", robot.outcomes[0]
    # The sub-step in progress when the answer came finishes; the next boundary sees the cancel.
    # So at most one more sub-step of the first move may begin after the answer arrived.
    ran_after = [t for t, _ in substeps if t > arrived]  # every sub-step is the first move's (asserted below)
    assert len(ran_after) <= 1, f"{len(ran_after)} sub-steps began after the STOP arrived"
    started = [e.payload.action for e in rec.events if e.kind == "action_start"]  # type: ignore[union-attr]
    assert started == ["move down 150 mm"], "the queued move must be dropped"
    moved = -robot.outcomes[0].moved_mm[2]
    assert 5.0 < moved < 100.0, f"stopped part-way, after {moved:.0f} mm"
