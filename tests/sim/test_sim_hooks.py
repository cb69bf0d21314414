"""SimRobot control hooks, observation publishing during motion, and scene overlap rejection."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from harness.robot import CancelToken, TranslateStep, WaitStep
from sim.armsim import CONTROL_DT, ArmSim
from sim.errors import SceneError
from sim.robot import SimRobot
from sim.scene import Placement, build_scene
from sim.world import set_object_pose
from tests.waiting import wait_until

SCENE = [("butter", "butter", 420, 150, 0), ("plate", "plate", 450, -180, 0)]


@pytest.fixture()
def robot() -> Iterator[SimRobot]:
    r = SimRobot(SCENE)
    yield r
    r.close()


def test_hooks_run_once_per_control_step_and_never_while_idle_paused(robot: SimRobot) -> None:
    times: list[float] = []
    robot.add_control_hook(lambda sim: times.append(float(sim.data.time)))
    t0 = robot.sim_time()
    out = robot.execute(TranslateStep((0.0, 60.0, -40.0), 100.0), CancelToken())
    assert out.status == "completed"
    assert len(times) == round(out.duration_s / CONTROL_DT)
    assert np.allclose(np.diff([t0, *times]), CONTROL_DT)
    n = len(times)
    time.sleep(0.2)  # paused: the world is frozen while idle, and so are the hooks
    robot.snapshot()
    robot.observe()
    robot.set_object_pose("butter", 430.0, 160.0)
    assert len(times) == n
    robot.execute(WaitStep(0.25), CancelToken())
    assert len(times) == n + 5


def test_hooks_run_on_idle_ticks_in_realtime() -> None:
    with SimRobot(SCENE, clock="realtime", publish_hz=0.0) as r:
        ticks: list[float] = []

        def hook(sim: ArmSim) -> None:
            ticks.append(float(sim.data.time))

        t0 = time.monotonic()
        r.add_control_hook(hook)
        assert wait_until(lambda: len(ticks) >= 6), "no idle ticks in realtime"
        wall = time.monotonic() - t0
        assert np.allclose(np.diff(ticks[:6]), CONTROL_DT)
        assert wall >= 4 * CONTROL_DT, "realtime must not run ahead of the wall clock"
        r.remove_control_hook(hook)
        removed_at = r.sim_time()
        assert wait_until(lambda: r.sim_time() >= removed_at + 2 * CONTROL_DT)  # a tick in flight is done
        n = len(ticks)
        assert wait_until(lambda: r.sim_time() >= removed_at + 6 * CONTROL_DT)
        assert len(ticks) == n, "a removed hook runs no more"


def test_a_hook_may_move_objects(robot: SimRobot) -> None:
    def hook(sim: ArmSim) -> None:
        if sim.data.time > 0.5 and sim.data.xpos[sim.scene.item("butter").body_id][0] < 0.5:
            set_object_pose(sim, "butter", 520.0, 100.0)

    robot.add_control_hook(hook)
    robot.execute(WaitStep(0.5), CancelToken())
    b = robot.snapshot().obj("butter")
    assert np.allclose(b.position_mm[:2], (520.0, 100.0), atol=1.0) and b.at_rest


def test_a_failing_hook_ends_the_step_as_a_fault_and_is_removed(robot: SimRobot) -> None:
    calls: list[int] = []

    def broken_hook(sim: ArmSim) -> None:
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("boom")

    robot.add_control_hook(broken_hook)
    out = robot.execute(TranslateStep((0.0, 100.0, 0.0), 100.0), CancelToken())
    assert out.status == "fault" and "broken_hook" in out.message and "RuntimeError: boom" in out.message
    assert out.duration_s == pytest.approx(3 * CONTROL_DT) and out.moved_mm[1] < 30.0
    errs = robot.hook_errors()
    assert len(errs) == 1 and isinstance(errs[0].__cause__, RuntimeError)
    assert robot.execute(WaitStep(0.2), CancelToken()).status == "completed"  # removed; the robot still works
    assert len(calls) == 3


def test_a_hook_failing_while_idle_is_reported_by_the_next_step() -> None:
    with SimRobot(SCENE, clock="realtime", publish_hz=0.0) as r:
        ran = threading.Event()

        def idle_hook(sim: ArmSim) -> None:
            ran.set()
            raise ValueError("bad state")

        r.add_control_hook(idle_hook)
        assert ran.wait(10), "the hook never ran on an idle tick"
        out = r.execute(WaitStep(0.1), CancelToken())
        assert out.status == "fault" and "idle_hook" in out.message and "while idle" in out.message
        assert r.execute(WaitStep(0.1), CancelToken()).status == "completed"


def test_observations_are_published_during_motion_at_publish_hz() -> None:
    with SimRobot(SCENE, publish_hz=5.0) as r:
        r.observe()  # the first render creates the renderers
        seen: list[float] = []

        def watch(sim: ArmSim) -> None:
            obs = r.latest_observation()
            assert obs is not None
            if not seen or obs.t_sim != seen[-1]:
                seen.append(obs.t_sim)

        r.add_control_hook(watch)
        t0 = r.sim_time()
        out = r.execute(TranslateStep((0.0, 0.0, -100.0), 100.0), CancelToken())
        assert out.status == "completed" and out.duration_s > 1.0
        published = seen[1:]  # seen[0] is the observe() above
        assert seen[0] == pytest.approx(t0)
        assert len(published) == pytest.approx(out.duration_s * 5.0, abs=1.0)
        assert np.allclose(np.diff([t0, *published]), 0.2, atol=1e-6)
        obs = r.latest_observation()
        assert obs is not None and set(obs.frames) == {"front", "side", "wrist"}
        assert obs.state.tool_pos_mm[2] < 360.0 - 60.0 and obs.frames["wrist"].t_sim == obs.t_sim
        assert r.state().moved_mm[2] == pytest.approx(-100.0, abs=2.0)  # publishing keeps observe()'s baseline


def test_publishing_disabled() -> None:
    with SimRobot(SCENE, publish_hz=0.0) as r:
        assert r.latest_observation() is None
        r.execute(WaitStep(0.5), CancelToken())
        assert r.latest_observation() is None and r.published_frames == 0


def _read_while(r: SimRobot, step: WaitStep) -> None:
    """Execute `step` while a reader takes the published slot at every control step (a hook on
    the stepping thread, so every frame is read before the next is due, however slow the machine)."""

    def reader(sim: ArmSim) -> None:
        r.latest_observation()

    r.add_control_hook(reader)
    try:
        r.execute(step, CancelToken())
    finally:
        r.remove_control_hook(reader)



def test_publishing_only_while_someone_reads() -> None:
    # The demand window is wall time: wide enough that a slow machine's 1 s step stays inside it.
    with SimRobot(SCENE, publish_hz=5.0, publish_demand_s=3.0) as r:
        r.execute(WaitStep(1.0), CancelToken())
        assert r.published_frames == 0  # nobody asked: no renders
        _read_while(r, WaitStep(1.0))
        assert r.published_frames == 6  # at +0.05, 0.25, 0.45, 0.65, 0.85 s, and the step's end
        r.latest_observation()
        r.execute(WaitStep(1.0), CancelToken())
        assert r.published_frames == 8  # one read pulls one frame (+0.05), then the step's end
        r.publisher.demand_s = 0.05  # let the window close soon instead of waiting 3 s
        assert wait_until(lambda: not r.publisher.watched())
        r.execute(WaitStep(1.0), CancelToken())
        assert r.published_frames == 8  # the reader went quiet
    with SimRobot(SCENE, publish_hz=10.0, publish_demand_s=None) as r:
        r.execute(WaitStep(1.0), CancelToken())
        assert r.published_frames == 11  # always: ten during the step, one at its end


def test_the_end_of_a_step_is_published_and_observe_latest_falls_back_when_stale() -> None:
    with SimRobot(SCENE, publish_hz=5.0, publish_demand_s=3.0) as r:
        assert r.latest_observation() is None  # a reader: publishing starts
        r.execute(WaitStep(0.3), CancelToken())  # renders at +0.05, +0.25 and the end, +0.3
        published = r.latest_observation()
        assert published is not None and published.t_sim == pytest.approx(r.sim_time())
        assert r.observe_latest(0.1) is published
        with SimRobot(SCENE, publish_hz=0.0) as quiet:  # publishes nothing while moving
            quiet.observe()
            quiet.execute(WaitStep(0.3), CancelToken())
            stale = quiet.latest_observation()
            assert stale is not None and quiet.sim_time() - stale.t_sim == pytest.approx(0.3)
            fresh = quiet.observe_latest(0.1)
            assert fresh is not stale and fresh.t_sim == pytest.approx(quiet.sim_time())


def test_observe_latest_keeps_the_motion_baseline_of_observe() -> None:
    """Watching (observe_latest) must not change what the next observe() reports as moved."""
    with SimRobot(SCENE, publish_hz=5.0) as r:
        r.observe()
        r.latest_observation()
        r.execute(TranslateStep((0.0, 0.0, 40.0), 80.0), CancelToken())
        watched = r.observe_latest(0.25)
        assert watched.state.moved_mm[2] == pytest.approx(40.0, abs=3.0)
        moved = r.observe().state.moved_mm
        assert moved[2] == pytest.approx(40.0, abs=3.0), "the monitor's look reset the executor's baseline"
        assert abs(r.observe().state.moved_mm[2]) < 1.0  # observe() itself does reset it


def test_observe_latest_does_not_wait_for_the_running_step() -> None:
    """The stepping thread is held mid-step (a control hook at 0.9 s of a 3 s wait) until the
    reader has its observation: observe_latest must answer while the step is still running."""
    with SimRobot(SCENE, publish_hz=5.0) as r:
        r.observe()
        r.latest_observation()  # a reader is about
        reached, answered = threading.Event(), threading.Event()
        held: list[bool] = []

        def hold(sim: ArmSim) -> None:
            if float(sim.data.time) >= 0.9 and not reached.is_set():
                reached.set()
                held.append(answered.wait(10))

        got: list[tuple[float, float]] = []

        def reader() -> None:
            assert reached.wait(30)
            obs = r.observe_latest(0.5)
            got.append((obs.t_sim, r.sim_time()))
            answered.set()

        r.add_control_hook(hold)
        th = threading.Thread(target=reader)
        th.start()
        out = r.execute(WaitStep(3.0), CancelToken())
        th.join(30)
        assert held == [True], "observe_latest waited for the running step to end"
        t_obs, t_now = got[0]
        assert out.status == "completed" and t_now < out.duration_s  # answered while the step ran
        assert 0.0 <= t_now - t_obs <= 0.5


def test_overlapping_placements_are_rejected_by_name() -> None:
    # the cheese (21 mm half width) 90 mm beside the tray's centre (83 mm half width): 14 mm into it
    with pytest.raises(SceneError, match=r"'cheese'.*'tray'.*overlap"):
        build_scene([Placement("cream_cheese", "cheese", 420, 0), Placement("wooden_tray", "tray", 450, 90)])
    with pytest.raises(SceneError, match=r"'soup' .*'soup2'"):
        build_scene([("alphabet_soup", "soup", 420, 0, 0), ("alphabet_soup", "soup2", 470, 0, 0)])
    # round items use their true radius: a soup can 31 mm + black bowl 54 mm at 95 mm apart is fine
    scene = build_scene([("alphabet_soup", "soup", 420, 0, 0), ("black_bowl", "bowl", 420, 95, 0)])
    assert set(scene.items) == {"soup", "bowl"}
    # boxes are turned rectangles: two trays (297 x 166 mm) side by side 180 mm apart fit ...
    scene = build_scene([("wooden_tray", "tray", 450, -90, 0), ("wooden_tray", "tray2", 450, 90, 0)])
    assert set(scene.items) == {"tray", "tray2"}
    # ... and one of them turned 90 deg reaches 149 mm towards the other: they overlap
    with pytest.raises(SceneError, match=r"'tray'.*'tray2'.*overlap"):
        build_scene([("wooden_tray", "tray", 450, -90, 0), ("wooden_tray", "tray2", 450, 90, 90)])
    # what rests on something else overlaps its support by design
    scene = build_scene([Placement("plate", "plate", 450, 0), Placement("black_bowl", "bowl", 450, 0, 0.0, 19.0, "plate")])
    assert set(scene.items) == {"plate", "bowl"}
