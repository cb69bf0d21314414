"""`--robot xarm-sim`: the real xArm adapter (`hardware.xarm.XArmRobot`) on the fake SDK
(`FakeXArmAPI`), whose motion backend is the MuJoCo xArm6 (`sim.xarm_backend.MujocoXArmBackend`),
with the simulation's rendered cameras as its `CameraSource`s.

`xarm_sim_factory()` is a `TaskEnv(robot_factory=...)`: the harness drives the adapter (every
motion is an SDK call the fake records), while the task's predicate, its interventions and the
oracle keep reading the same MuJoCo state through the `SimRobot`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from hardware.camera_source import CapturedImage
from hardware.config import ArmConfig, HardwareConfig
from hardware.xarm.fake_api import FakeXArmAPI
from hardware.xarm.robot import XArmRobot
from harness.state import CameraModel, Observation
from sim.armsim import ArmSim
from sim.cameras import camera_model
from sim.robot import SimRobot
from sim.xarm_backend import MujocoXArmBackend

SPEEDUP = 4.0  # controller seconds per wall second (MuJoCo runs ~10x real time on one core here)
MAX_TICK_S = 0.25  # a loaded machine slows the controller clock down instead of owing physics


def xarm_sim_config() -> HardwareConfig:
    """The defaults of a real setup (the xArm Gripper's 172 mm TCP offset, the firmware caps, the
    default envelope), with wall-clock deadlines loose enough for a loaded machine."""
    return HardwareConfig(arm=ArmConfig(ip="xarm-sim", deadline_factor=4.0, deadline_margin_s=5.0))


class SimFrames:
    """One render of every camera per sim instant, shared by the camera sources of one SimRobot."""

    def __init__(self, robot: SimRobot) -> None:
        self.robot = robot

    def latest(self, after: float | None = None) -> Observation:
        """The published observation if it shows the sim now (and, with `after`, was rendered
        after that wall time), else a fresh render (which never resets the motion baseline)."""
        obs = self.robot.latest_observation()
        if obs is None or obs.t_sim != self.robot.sim_time() or (after is not None and obs.t_wall <= after):
            obs = self.robot.observe_latest(-1.0)  # a negative age: always render now
        return obs


class SimCameraSource:
    """A `hardware.camera_source.CameraSource` over one simulated camera: the sim renders it on its
    stepping thread; a wrist camera's model pose is flange <- camera, as a hand-eye result is."""

    def __init__(self, frames: SimFrames, name: str) -> None:
        self.name = name
        self._frames = frames
        robot = frames.robot
        self._model = robot.run_on_sim_thread(lambda sim: self._calibrate(sim, robot.image_size))

    def _calibrate(self, sim: ArmSim, size: tuple[int, int]) -> CameraModel:
        model = camera_model(sim.model, sim.data, self.name, size)
        if model.mounted != "wrist":
            return model
        site = sim.model.site("flange").id
        flange = np.eye(4)
        flange[:3, :3] = sim.data.site_xmat[site].reshape(3, 3)
        flange[:3, 3] = sim.data.site_xpos[site] * 1000.0
        return CameraModel(model.name, model.width, model.height, model.fx, model.fy, model.cx, model.cy,
                           np.linalg.inv(flange) @ model.pose, "wrist")

    def model(self) -> CameraModel:
        return self._model

    def capture(self) -> CapturedImage:
        return self._image(self._frames.latest())

    def capture_after(self, t_wall: float, timeout_s: float = 1.0) -> CapturedImage:
        return self._image(self._frames.latest(after=t_wall))

    def _image(self, obs: Observation) -> CapturedImage:
        frame = obs.frames[self.name]
        return CapturedImage(frame.rgb, frame.t_wall, frame.depth)

    def close(self) -> None:
        pass


def xarm_sim_robot(sim: SimRobot, *, speedup: float = SPEEDUP, **fake_options: Any) -> XArmRobot:
    """The adapter on the fake controller moved by `sim` (paused clock: the world waits while
    models think; realtime: physics also runs while the arm is idle)."""
    backend = MujocoXArmBackend(sim, idle="paused" if sim.clock == "paused" else "run")
    api = FakeXArmAPI("xarm-sim", is_radian=False, backend=backend, speedup=speedup, max_tick_s=MAX_TICK_S,
                      **fake_options)
    frames = SimFrames(sim)
    cameras = [SimCameraSource(frames, name) for name in sim.camera_names]
    return XArmRobot(api, xarm_sim_config(), cameras, name="xarm6-sim")


def xarm_sim_factory(**options: Any) -> Callable[[SimRobot], XArmRobot]:
    """A `TaskEnv(robot_factory=...)` building `xarm_sim_robot` over the task's SimRobot."""
    return lambda sim: xarm_sim_robot(sim, **options)


__all__ = ["SimCameraSource", "SimFrames", "xarm_sim_config", "xarm_sim_factory", "xarm_sim_robot"]
