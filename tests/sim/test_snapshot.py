"""Cycle snapshots at the MuJoCo level: a restored state steps on bit for bit as the original did;
a snapshot refuses another scene; the blob format round-trips and refuses anything else."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from harness.robot import CancelToken, GripperStep, TranslateStep
from harness.snapshot import AttemptState, HarnessSnapshot, TrackerState
from harness.state import RobotState
from sim.armsim import ArmSim
from sim.env import TaskEnv
from sim.episode_snapshot import EpisodeSnapshot, decode, encode
from sim.snapshot import STATE_SPEC, SnapshotError, capture, restore
from sim.tasks import get_task


def _state(sim: ArmSim) -> np.ndarray:
    values = np.empty(mujoco.mj_stateSize(sim.model, STATE_SPEC))
    mujoco.mj_getState(sim.model, sim.data, values, STATE_SPEC)
    return values


def _moves(env: TaskEnv) -> None:
    env.robot.execute(TranslateStep((-40.0, 10.0, -60.0), 0.0), CancelToken())
    env.robot.execute(GripperStep(10.0), CancelToken())


def test_a_restored_state_steps_on_bit_for_bit_and_another_scene_is_refused() -> None:
    task = get_task("put_ketchup_in_basket")
    with TaskEnv(task, 0) as a, TaskEnv(task, 0) as b:
        a.robot.execute(TranslateStep((30.0, 20.0, -50.0), 0.0), CancelToken())
        before = a.robot.run_on_sim_thread(_state)
        snap = a.robot.run_on_sim_thread(capture)
        assert (a.robot.run_on_sim_thread(_state) == before).all()  # capture's mj_forward leaves the state alone
        b.robot.run_on_sim_thread(lambda sim: restore(sim, snap))
        tcp = a.robot.run_on_sim_thread(lambda sim: sim.tcp()[0])
        assert (b.robot.run_on_sim_thread(lambda sim: sim.tcp()[0]) == tcp).all()
        _moves(a)
        _moves(b)
        assert a.robot.run_on_sim_thread(_state).tobytes() == b.robot.run_on_sim_thread(_state).tobytes()
        assert b.robot.run_on_sim_thread(lambda sim: sim.gripper.state()) == \
            a.robot.run_on_sim_thread(lambda sim: sim.gripper.state())
    with TaskEnv(get_task("put_the_bowl_on_the_plate"), 0) as other, \
            pytest.raises(SnapshotError, match="another scene"):
        other.robot.run_on_sim_thread(lambda sim: restore(sim, snap))


def test_the_blob_round_trips_and_anything_else_is_refused() -> None:
    robot = RobotState(tool_pos_mm=(1.0, 2.0, 3.0), tool_rpy_deg=(180.0, 0.0, 0.0), gripper_width_mm=80.0,
                       gripper_closed=False, holding=False)
    harness = HarnessSnapshot(cycle=3, seq=41, instruction="do it", plan=[], first_state=robot,
                              attempt=AttemptState(index=0, attempt=1, first_cycle=2, tracker=TrackerState(label="x"),
                                                   before=robot))
    from sim.snapshot import PhysicsState

    physics = PhysicsState(np.arange(5, dtype=np.float64).tobytes(), "f" * 16, {"commanded": 1.0}, None, 2.5)
    snap = EpisodeSnapshot(harness, physics, {"goal": {"target": "x"}}, {"rng": [3, "AAAA", None]})
    back = decode(encode(snap))
    assert back == snap and back.cycle == 3 and back.seq == 41 and back.t_sim == 2.5
    for bad, message in ((b"", "not a MotorMind"), (b"GIF89a...", "not a MotorMind"),
                         (b"MMSNAP\x07xx", "format 7"), (b"MMSNAP\x01garbage", "unreadable")):
        with pytest.raises(SnapshotError, match=message):
            decode(bad)
