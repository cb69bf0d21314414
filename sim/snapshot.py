"""The physics of a cycle snapshot: MuJoCo's whole integration state and what the SimRobot measures
beside it (the gripper gauge, the observation baseline of `moved_mm`).

`mj_getState(mjSTATE_INTEGRATION)` is everything `mj_step` reads (time, qpos, qvel, act, the
solver's warm start, ctrl, applied forces, mocap poses, equality activations, user data, plugin
state), so a scene rebuilt from the same task and seed and given this state steps on bit for bit
as the original did. Derived quantities (body poses, contacts) are not in it: `restore` recomputes
them with `mj_forward`, and so does the original at the top of every executor cycle, snapshot or
not (`refresh`, which leaves the state itself unchanged): from a cycle's top on, the original and
every fork of it read identical poses and contacts (after `mj_step` they are those of the state
one physics substep earlier), and an episode does the same whether or not it records snapshots.

Stepping-thread only: call through `SimRobot.run_on_sim_thread`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from sim.errors import SimError

if TYPE_CHECKING:
    from sim.armsim import ArmSim

STATE_SPEC = int(mujoco.mjtState.mjSTATE_INTEGRATION)


class SnapshotError(SimError):
    """A snapshot that cannot be read or does not belong to this scene."""


@dataclass(frozen=True)
class PhysicsState:
    """`values`: float64 bytes of `mj_getState(STATE_SPEC)`; `fingerprint`: the model it came from."""

    values: bytes
    fingerprint: str
    gripper: dict[str, Any]
    observed: list[float] | None  # the tool pose of the last observe(): 3 position + 9 matrix values
    t_sim: float

    def header(self) -> dict[str, Any]:
        """Everything but `values`, as JSON-ready data (`sim.episode_snapshot` stores them apart)."""
        return {"spec": STATE_SPEC, "fingerprint": self.fingerprint, "gripper": self.gripper,
                "observed": self.observed, "t_sim": self.t_sim, "size": len(self.values) // 8}

    @classmethod
    def from_header(cls, header: dict[str, Any], values: bytes) -> PhysicsState:
        if header.get("spec") != STATE_SPEC or int(header.get("size", -1)) * 8 != len(values):
            raise SnapshotError(f"the snapshot's physics state (spec {header.get('spec')}, {len(values)} bytes) is "
                                f"not the integration state (spec {STATE_SPEC}) of {header.get('size')} values")
        return cls(values, str(header["fingerprint"]), dict(header["gripper"]), header.get("observed"),
                   float(header["t_sim"]))


def fingerprint(model: mujoco.MjModel) -> str:
    """What a state vector must match: the model's sizes and the names of its bodies and joints."""
    names = [model.body(i).name for i in range(model.nbody)] + [model.joint(i).name for i in range(model.njnt)]
    sizes = (model.nq, model.nv, model.nu, model.na, model.nbody, model.nmocap, model.neq,
             mujoco.mj_stateSize(model, STATE_SPEC))
    return hashlib.sha256(repr((sizes, names)).encode()).hexdigest()[:16]


def refresh(sim: ArmSim) -> None:
    """Recompute the derived quantities (poses, contacts) from the state itself; the state is left
    as it is. Done at the top of every executor cycle, snapshot or not (`sim.fork`)."""
    mujoco.mj_forward(sim.model, sim.data)


def capture(sim: ArmSim) -> PhysicsState:
    """The scene's state now (then `refresh`, see the module docstring)."""
    m, d = sim.model, sim.data
    values = np.empty(mujoco.mj_stateSize(m, STATE_SPEC), dtype=np.float64)
    mujoco.mj_getState(m, d, values, STATE_SPEC)
    refresh(sim)
    observed = None
    if sim.last_observed_tcp is not None and sim.last_observed_mat is not None:
        observed = [float(v) for v in sim.last_observed_tcp] + [float(v) for v in sim.last_observed_mat.reshape(-1)]
    return PhysicsState(values.tobytes(), fingerprint(m), sim.gripper.state(), observed, float(d.time))


def restore(sim: ArmSim, state: PhysicsState) -> None:
    """Put the scene in `state` (a `SnapshotError` if it was taken on another model)."""
    m, d = sim.model, sim.data
    mine = fingerprint(m)
    if state.fingerprint != mine:
        raise SnapshotError(f"the snapshot was taken on another scene (model {state.fingerprint}, this one {mine}): "
                            "a fork runs the same task, condition and seed as its origin")
    mujoco.mj_setState(m, d, np.frombuffer(state.values, dtype=np.float64), STATE_SPEC)
    mujoco.mj_forward(m, d)
    sim.gripper.restore(state.gripper)
    if state.observed is None:
        sim.last_observed_tcp = sim.last_observed_mat = None
    else:
        sim.last_observed_tcp = np.array(state.observed[:3], dtype=float)
        sim.last_observed_mat = np.array(state.observed[3:], dtype=float).reshape(3, 3)
