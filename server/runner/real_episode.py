"""One episode on the real xArm6 inside a worker process (`motormind serve --robot xarm:CONFIG`).

The worker builds the adapter from the hardware config (`hardware.xarm.robot.open_api` +
`XArmRobot`, cameras from `hardware.cameras.from_config`) and runs the harness episode with no
success predicate: the operator marks the outcome (`POST /episodes/{id}/outcome`). While it runs,
the arm's link poses stream as `scene_poses` events at 10 Hz from the measured joints, after one
`scene_description`, so the dashboard mirrors the real arm. An episode that ends by an emergency
stop or a robot fault sets the "needs operator clear" flag (`needs_clear.py`); a worker refuses to
start while it is set. The config's test-only `[arm] fake = true` swaps in `FakeXArmAPI` with its
pure-Python motion backend and `StaticImageSource` cameras.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from harness.config import EpisodeConfig
from harness.controller import Controller
from harness.episode import Episode
from harness.events import EventSink
from harness.manifest import harness_manifest
from harness.operator import OperatorChannel
from harness.vlm.protocol import VLM
from server.runner.needs_clear import ArmNeedsClear, NeedsClear

CLEAR_FAILURES = ("emergency_stop", "robot_fault")
REAL_PACKAGES = ("xarm-python-sdk", "numpy")  # a real arm's manifest: software and prompts (no scene to hash)


def connect(config_path: str) -> Any:
    """The verified `XArmRobot` of the config at `config_path`, with its calibrated cameras
    (the one builder `motormind run --robot xarm:CONFIG` uses too, with its one-line errors)."""
    from server.robots import open_xarm

    return open_xarm(config_path)


def run_real_episode(spec: dict[str, Any], backend: Callable[[], VLM], operator: OperatorChannel,
                     sinks: list[EventSink], frame_sink: Any) -> dict[str, Any]:
    """Run the episode `spec` describes on the arm; returns the summary the service stores."""
    from hardware.xarm.scene import PoseStream

    flag = NeedsClear(spec["data_dir"])
    config_path = str(spec["robot"]["config"])
    refused = flag.message(config_path)
    if refused:
        raise ArmNeedsClear(refused)
    robot = connect(config_path)
    episode_id = spec["episode_id"]
    try:
        config = EpisodeConfig.model_validate(spec.get("config") or {})
        config = config.model_copy(update={"envelope": robot.config.envelope})
        home_pos, home_rpy = robot.home_pose()
        episode = Episode(robot, backend(), spec["instruction"], config, episode_id=episode_id, sinks=sinks,
                          operator=operator, controller=Controller(robot, config.envelope, home_pos, home_rpy),
                          frame_sink=frame_sink,
                          manifest=harness_manifest(robot=robot.name, packages=REAL_PACKAGES, task=str(spec.get("task") or "")))
        stream = PoseStream(robot.scene_poses, episode.log.emit).start()
        try:
            result = episode.run()
        finally:
            stream.stop()
        fault = robot.fault
    except BaseException as err:
        flag.mark(f"the episode failed with the arm connected ({type(err).__name__}: {err})", episode_id)
        raise
    finally:
        robot.close()
    if result.failure in CLEAR_FAILURES or fault:
        flag.mark(f"the episode ended by {result.failure or 'a fault'}: {fault or result.failure_detail}", episode_id)
    return {
        "task": spec["task"], "seed": spec["seed"], "instruction": spec["instruction"],
        "success": None, "predicate": None, "outcome_source": None, "robot": "xarm",
        "status": result.status, "failure": result.failure, "failure_detail": result.failure_detail,
        "wall_time_s": result.wall_time_s, "wall_clock_budget_s": config.budgets.wall_clock_s,
        "cycles": result.cycles, "vlm_calls": result.vlm_calls, "replans": result.replans,
        "subgoals_done": result.subgoals_done, "subgoals_total": result.subgoals_total,
        "backend": result.backend, "oracle": result.oracle, "episode_id": result.episode_id,
        "final_instruction": spec["instruction"], "pose_events": stream.emitted,
    }
