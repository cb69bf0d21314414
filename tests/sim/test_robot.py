"""SimRobot threading contract: cancellation, halt, blocked motion, observations, clocks."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest

from harness.robot import CancelToken, GripperStep, HomeStep, Robot, RotateStep, TranslateStep, WaitStep
from sim.armsim import CONTROL_DT, ArmSim
from sim.errors import SimClosed, UnknownObject
from sim.robot import SimRobot
from tests.waiting import wait_until

SCENE = [("butter", "butter", 420, 150, 0), ("plate", "plate", 450, -180, 0)]


@pytest.fixture()
def robot() -> Iterator[SimRobot]:
    r = SimRobot(SCENE)
    yield r
    r.close()


def test_implements_the_robot_protocol(robot: SimRobot) -> None:
    assert isinstance(robot, Robot)
    cams = robot.cameras()
    assert [c.name for c in cams] == ["front", "side", "wrist"] and cams[2].mounted == "wrist"


def test_observe_and_state(robot: SimRobot) -> None:
    obs = robot.observe()
    assert set(obs.frames) == {"front", "side", "wrist"}
    assert all(f.rgb.shape == (240, 320, 3) for f in obs.frames.values())
    assert np.allclose(obs.state.tool_pos_mm, (472, 0, 360), atol=2.0)
    assert abs(abs(obs.state.tool_rpy_deg[0]) - 180.0) < 1.0 and abs(obs.state.tool_rpy_deg[1]) < 1.0
    out = robot.execute(TranslateStep((0.0, 40.0, -30.0), 100.0), CancelToken())
    assert out.status == "completed" and np.allclose(out.moved_mm, (0, 40, -30), atol=1.5)
    st = robot.state()
    assert np.allclose(st.moved_mm, (0, 40, -30), atol=1.5) and st.clearance_mm == pytest.approx(st.tool_pos_mm[2])
    assert robot.observe().t_sim == pytest.approx(robot.sim_time())
    rot = robot.execute(RotateStep((0.0, 0.0, 1.0), 20.0, 30.0), CancelToken())
    assert rot.status == "completed" and abs(rot.rotated_deg - 20.0) < 1.0 and np.linalg.norm(rot.moved_mm) < 2.0
    home = robot.execute(HomeStep(100.0), CancelToken())
    assert home.status == "completed" and np.allclose(robot.state().joints_deg, (0, 0, -90, 0, 90, 0), atol=0.5)


def test_depth_and_segmentation() -> None:
    with SimRobot(SCENE, depth=True) as r:
        f = r.observe().frames["front"]
        assert f.depth is not None and f.depth.shape == (240, 320) and 0.3 < float(np.median(f.depth)) < 3.0
        labels, names = r.segmentation("front")
        assert labels.shape == (240, 320) and (labels == names.index("butter")).sum() > 30



def test_cancel_from_another_thread_paused(robot: SimRobot) -> None:
    cancel = CancelToken()
    reached = threading.Event()
    seen: list[float] = []

    def pause_at_0_8(sim: ArmSim) -> None:  # the stepping thread waits here until the stop has been sent
        if sim.data.time >= 0.8 and not seen:
            seen.append(float(sim.data.time))
            reached.set()
            assert cancel.wait(30)

    def operator() -> None:
        if reached.wait(30):
            cancel.cancel("operator stop")

    robot.add_control_hook(pause_at_0_8)
    t0 = robot.sim_time()
    th = threading.Thread(target=operator)
    th.start()
    out = robot.execute(TranslateStep((0.0, 0.0, -200.0), 100.0), cancel)
    th.join()
    assert out.status == "cancelled" and out.message == "operator stop"
    assert abs(out.moved_mm[2]) < 120.0
    assert t0 + out.duration_s - seen[0] <= CONTROL_DT + 1e-6, "the stop lands at the next control step"


def test_cancel_realtime_stops_within_a_control_period() -> None:
    with SimRobot(SCENE, clock="realtime") as r:
        cancel = CancelToken()
        marks: list[float] = []

        def stop() -> None:
            marks.append(r.sim_time())
            cancel.cancel("stop")

        timer = threading.Timer(0.25, stop)
        t0 = r.sim_time()
        timer.start()
        out = r.execute(TranslateStep((0.0, 0.0, -200.0), 100.0), cancel)
        assert out.status == "cancelled" and abs(out.moved_mm[2]) < 60.0
        assert t0 + out.duration_s - marks[0] <= 0.101
        z = r.state().tool_pos_mm[2]
        assert wait_until(lambda: r.sim_time() > t0 + out.duration_s + 0.2), "the world keeps running while idle"
        assert abs(r.state().tool_pos_mm[2] - z) < 3.0


def test_halt_freezes_at_once() -> None:
    with SimRobot(SCENE, clock="realtime") as r:
        threading.Timer(0.2, r.halt).start()
        out = r.execute(TranslateStep((0.0, 150.0, 0.0), 100.0), CancelToken())
        assert out.status == "cancelled" and out.message == "halted" and out.moved_mm[1] < 60.0
        assert r.execute(WaitStep(0.1), CancelToken()).status == "completed"  # usable again afterwards


def test_moving_into_the_table_is_blocked(robot: SimRobot) -> None:
    out = robot.execute(TranslateStep((0.0, 0.0, -450.0), 150.0), CancelToken())
    assert out.status == "blocked" and out.contact
    tcp_z = robot.state().tool_pos_mm[2]
    assert tcp_z > 5.0 - 2.0  # the pads reach 5 mm below the tool point: at most ~2 mm into the table
    robot.execute(WaitStep(0.5), CancelToken())
    assert abs(robot.state().tool_pos_mm[2] - tcp_z) < 2.0
    assert robot.execute(TranslateStep((0.0, 0.0, 50.0), 100.0), CancelToken()).status == "completed"


def test_gripper_width_and_interventions(robot: SimRobot) -> None:
    out = robot.execute(GripperStep(30.0), CancelToken())
    assert out.status == "completed" and abs(out.gripper_width_mm - 30.0) < 1.5 and not out.holding
    robot.set_object_pose("butter", 500.0, 100.0, yaw_deg=45.0)
    robot.execute(WaitStep(0.3), CancelToken())
    b = robot.snapshot().obj("butter")
    assert np.allclose(b.position_mm[:2], (500, 100), atol=1.0) and abs(b.yaw_deg - 45.0) < 1.0 and b.at_rest
    with pytest.raises(UnknownObject, match="valid: butter, plate"):
        robot.set_object_pose("nope", 0, 0)
    assert robot.run_on_sim_thread(lambda sim: sim.model.nu) == 8


def test_closed_robot_raises() -> None:
    r = SimRobot(SCENE)
    r.close()
    with pytest.raises(SimClosed):
        r.snapshot()
