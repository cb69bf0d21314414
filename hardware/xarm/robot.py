"""XArmRobot: the harness `Robot` protocol over xarm-python-sdk (a real `XArmAPI` or the fake).

Connecting verifies the arm (`verify.prepare`: settings applied and read back, no errors, pose
agrees with forward kinematics) and refuses to start otherwise. Steps run one command at a time
(`steps.StepRunner`). Faults (controller error codes, refused commands) are kept in
`RobotState.fault` and never cleared automatically; `halt()` sends `set_state(4)` at once and
the adapter then refuses motion until an operator calls `reenable()` (`motormind hw enable`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hardware.camera_source import CameraSource
from hardware.config import HardwareConfig
from hardware.errors import ArmFault, ReenableFailed, SDKMissing, VerificationFailed
from hardware.xarm.kinematics import flange_matrix, tcp_pose
from hardware.xarm.scene import describe_arm, link_poses
from hardware.xarm.steps import StepRunner
from hardware.xarm.verify import VerificationReport, prepare
from harness.events import SceneDescriptionPayload, ScenePosesPayload
from harness.geometry import rotation_angle_deg, rpy_to_matrix
from harness.robot import ActionOutcome, CancelToken, GripperGauge, RobotStep
from harness.state import CameraFrame, CameraModel, Observation, RobotState, Vec3

FRAME_AFTER_TIMEOUT_S = 1.0  # how long observe() waits for a frame exposed after the last motion ended
ESTOP_FAULT = ("emergency stop: the arm was stopped (set_state(4)); motion is refused until an operator "
               "re-enables it (`motormind hw enable`, XArmRobot.reenable())")


def open_api(ip: str) -> Any:
    """A real `xarm.wrapper.XArmAPI` connected to `ip` (degrees, rich reports)."""
    try:
        from xarm.wrapper import XArmAPI
    except ImportError:
        raise SDKMissing() from None
    return XArmAPI(ip, is_radian=False, enable_report=True, report_type="rich")


class XArmRobot:
    """A UFACTORY xArm6 with the xArm Gripper and calibrated cameras, as a harness `Robot`."""

    def __init__(self, api: Any, config: HardwareConfig, cameras: Sequence[CameraSource] = (), *,
                 name: str = "xarm6", sleep: Callable[[float], None] = time.sleep) -> None:
        self.name = name
        self.api, self.config = api, config
        self._cameras = list(cameras)
        names = [c.name for c in self._cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"camera names must be unique: {', '.join(names)}")
        self._halted = threading.Event()
        self._fault: str | None = None
        self._busy = threading.Lock()
        self._t0 = time.monotonic()
        self._settled_at: float | None = None  # time.time() when the last step returned (the arm at rest)
        self.report: VerificationReport = prepare(api, config, enable=True)
        if not self.report.ok:
            raise VerificationFailed(self.report, self.report.failures())
        self._gauge = GripperGauge(self._read_gripper_mm())
        self._runner = StepRunner(api, config, self._gauge, self._halted.is_set, self._set_fault, sleep)
        self._baseline = self._pose()

    @classmethod
    def connect(cls, config: HardwareConfig, cameras: Sequence[CameraSource] = (), *, fake: bool = False,
                **fake_options: Any) -> XArmRobot:
        """Connect to the arm named in `config` (or the fake controller) and verify it."""
        if fake:
            from hardware.xarm.fake_api import FakeXArmAPI

            return cls(FakeXArmAPI(config.arm.ip, is_radian=False, **fake_options), config, cameras)
        return cls(open_api(config.arm.ip), config, cameras)

    # ---- faults and the emergency stop ---------------------------------------------------------
    def _set_fault(self, message: str) -> None:
        if self._fault is None:
            self._fault = message

    @property
    def fault(self) -> str | None:
        if self._halted.is_set():
            return ESTOP_FAULT + (f"; {self._fault}" if self._fault else "")
        return self._fault

    def halt(self) -> None:
        """Emergency stop, from any thread: `set_state(4)` at once (the controller drops its queue);
        every later step is refused until `reenable()`."""
        self._halted.set()
        try:
            code = self.api.set_state(4)
        except Exception as err:  # noqa: BLE001 - the stop must not raise into the operator's thread
            code = repr(err)
        if code:
            self._set_fault(f"set_state(4) failed ({code}): press the controller box's emergency stop button")

    def reenable(self) -> VerificationReport:
        """The operator's explicit re-enable: clear errors and warnings, then verify again and
        enable motion. Raises ReenableFailed (the arm stays disabled) when verification fails."""
        self.api.clean_error()
        self.api.clean_warn()
        report = prepare(self.api, self.config, enable=True, allow_stopped=True)
        if not report.ok:
            raise ReenableFailed("re-enable failed: " + "; ".join(report.failures()))
        self._fault = None
        self._halted.clear()
        self.report = report
        return report

    # ---- Robot ---------------------------------------------------------------------------------
    def execute(self, step: RobotStep, cancel: CancelToken) -> ActionOutcome:
        refused = self.fault
        if refused is None and not self._busy.acquire(blocking=False):
            refused = "another step is still running: one command at a time"
        elif refused is None:
            try:
                return self._runner.run(step, cancel)
            finally:
                self._settled_at = time.time()
                self._busy.release()
        g = self._gauge.reading()
        return ActionOutcome("fault", (0.0, 0.0, 0.0), 0.0, g.width_mm, g.holding, 0.0,
                             f"refused, nothing sent: {refused}", gripper_commanded_mm=g.commanded_mm,
                             gripper_stalled=g.stalled)

    def state(self) -> RobotState:
        pose = self._pose()
        joints = tuple(float(v) for v in self.api.angles[:6])
        b = self._baseline
        g = self._gauge.reading()
        return RobotState(
            tool_pos_mm=(pose[0], pose[1], pose[2]), tool_rpy_deg=(pose[3], pose[4], pose[5]),
            gripper_width_mm=g.width_mm, gripper_closed=g.closed, holding=g.holding, joints_deg=joints,
            moved_mm=(pose[0] - b[0], pose[1] - b[1], pose[2] - b[2]),
            rotated_deg=rotation_angle_deg(rpy_to_matrix((b[3], b[4], b[5])), rpy_to_matrix((pose[3], pose[4], pose[5]))),
            clearance_mm=pose[2] - self.config.arm.table_z_mm, fault=self.fault,
            gripper_commanded_mm=g.commanded_mm, gripper_stalled=g.stalled, gripper_closed_by_mm=g.closed_by_mm)

    def observe(self) -> Observation:
        if not self._busy.locked():  # between steps: refresh the gripper reading (a read, no motion)
            try:
                self._gauge.update(self._read_gripper_mm())
            except ArmFault as err:
                self._set_fault(str(err))
        frames: dict[str, CameraFrame] = {}
        t_sim = time.monotonic() - self._t0
        settled = self._settled_at  # frames a decision is made on are exposed after the arm stopped
        for cam, source in zip(self.cameras(), self._cameras, strict=True):
            img = source.capture() if settled is None else source.capture_after(settled, FRAME_AFTER_TIMEOUT_S)
            frames[cam.name] = CameraFrame(camera=cam, rgb=img.rgb, t_sim=t_sim, t_wall=img.t_wall, depth=img.depth)
        state = self.state()
        self._baseline = (*state.tool_pos_mm, *state.tool_rpy_deg)
        return Observation(frames=frames, state=state, t_wall=time.time(), t_sim=t_sim)

    def cameras(self) -> list[CameraModel]:
        """Camera models with poses in the base frame: a wrist camera's hand-eye transform (flange <-
        camera) composed with the flange pose now, the forward kinematics of the measured joints
        (never the TCP pose: the hand-eye result stays valid when the tool offset changes)."""
        out = []
        flange = None
        for source in self._cameras:
            model = source.model()
            if model.mounted == "wrist":
                flange = flange_matrix(self.api.angles) if flange is None else flange
                model = CameraModel(model.name, model.width, model.height, model.fx, model.fy, model.cx, model.cy,
                                    np.asarray(flange @ model.pose, dtype=np.float64), model.mounted)
            out.append(model)
        return out

    # ---- scene for viewers (harness.scene_source.SceneSource) -----------------------------------
    def describe_scene(self) -> SceneDescriptionPayload:
        """The arm's links as simple geometry and the cameras, for the dashboard (no simulator)."""
        return describe_arm(self.cameras(), self.config.arm.tcp_offset, self.config.arm.table_z_mm)

    def scene_poses(self) -> ScenePosesPayload:
        """Link and tool-point poses from the measured joints (forward kinematics)."""
        return ScenePosesPayload(bodies=link_poses(self.api.angles, self.config.arm.tcp_offset))

    def home_pose(self) -> tuple[Vec3, Vec3]:
        """The tool pose at the configured home joints (for the Controller's `home` checks)."""
        p = tcp_pose(self.config.arm.home_joints_deg, self.config.arm.tcp_offset)
        return (p[0], p[1], p[2]), (p[3], p[4], p[5])

    def close(self) -> None:
        """Disconnect (the adapter never leaves motion queued: one command at a time, awaited)."""
        for source in self._cameras:
            source.close()
        self.api.disconnect()

    # ---- reads ---------------------------------------------------------------------------------
    def _pose(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.api.position[:6])

    def _read_gripper_mm(self) -> float:
        code, units = self.api.get_gripper_position()
        if code or units is None:
            raise ArmFault(f"reading the gripper failed (code {code})")
        return self.config.gripper.width_mm(float(units))
