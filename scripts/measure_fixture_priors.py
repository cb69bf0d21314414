"""Measure the fixture priors of the perception-mode oracle (`sim/oracle/fixture_policy.py`) on a
LIBERO layout: the true part position minus the triangulated estimate of the part's label, in the
fixture's frame, with the arm at home (where an attempt first locates its target); and the black
bowl's origin minus its estimate (world frame) with the top drawer open, as the oracle sees it
before putting it in the drawer.

    MUJOCO_GL=egl python scripts/measure_fixture_priors.py --seeds 3-9

Prints, per part, the mean offset (x, y) mm in the fixture's frame and its spread, beside the
prior the oracle uses. The oracle's priors are calibrations of one layout's views: after a
layout changes (a transform, a camera), measure again and update them by hand.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from harness.grounding import locate  # noqa: E402
from sim import fixtures as fx  # noqa: E402
from sim.catalog import get_entry  # noqa: E402
from sim.env import TaskEnv  # noqa: E402
from sim.oracle import fixture_policy as fp  # noqa: E402
from sim.oracle.roles import locate_boxes  # noqa: E402
from sim.tasks import get_task  # noqa: E402

TASK = "open_the_top_drawer_and_put_the_bowl_inside"  # libero_goal: the cabinet and the stove, drawers shut


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def _local(delta_xy: np.ndarray, yaw_deg: float) -> tuple[float, float]:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return (float(c * delta_xy[0] + s * delta_xy[1]), float(-s * delta_xy[0] + c * delta_xy[1]))


PRIORS: dict[str, tuple[float, ...]] = {"knob": fp.KNOB_XY_PRIOR, "bowl": fp.BOWL_ESTIMATE_PRIOR, **fp.DRAWER_HANDLE_PRIOR}


def measure(seeds: list[int], task_id: str = TASK) -> dict[str, list[tuple[float, ...]]]:
    """{part: one offset per seed} (the drawer levels, "knob", "bowl"); prints each as it goes."""
    samples: dict[str, list[tuple[float, ...]]] = {}
    for seed in seeds:
        task = get_task(task_id)
        with TaskEnv(task, seed=seed) as env:
            robot = env.robot
            obs = robot.observe()
            cams = {n: f.camera for n, f in obs.frames.items()}
            m, d = robot._sim.model, robot._sim.data  # noqa: SLF001  (the simulator state: the truth to measure against)
            placements = {p.name: p for p in task.layout(seed)}
            parts: dict[str, tuple[np.ndarray, float]] = {}
            for name, p in placements.items():
                if p.catalog.startswith("wooden_cabinet"):
                    for level in fx.DRAWER_LEVELS:
                        parts[f"{name}_cabinet_{level}"] = (fx.handle_position_mm(m, d, name, level), p.yaw_deg)
                elif p.catalog.startswith("flat_stove"):
                    parts[f"{name}_button"] = (fx.knob_position_mm(m, d, name), p.yaw_deg)
            for label, (truth, yaw) in parts.items():
                boxes = {det["camera"]: tuple(det["box"]) for det in
                         locate_boxes(robot.segmentation, label, list(cams))["detections"]}
                est = locate(label, boxes, cams, obs.frames)  # type: ignore[arg-type]
                if est is None:
                    print(f"seed {seed}: {label} not located", flush=True)
                    continue
                off = _local(truth[:2] - np.asarray(est.position_mm[:2]), yaw)
                key = label.split("_cabinet_")[-1] if "_cabinet_" in label else "knob"
                samples.setdefault(key, []).append(off)
                print(f"seed {seed}: {key:6s} offset ({off[0]:6.1f}, {off[1]:6.1f}) mm  [{est.method}]", flush=True)
            bowl = next((n for n, p in placements.items() if p.catalog == "black_bowl" and p.support is None), None)
            cabinet = next((n for n, p in placements.items() if p.catalog.startswith("wooden_cabinet")), None)
            if bowl is not None and cabinet is not None:
                # the bowl as the oracle first sees it for "put it in the drawer": the top drawer open, the arm home
                j = m.joint(fx.drawer_joint(cabinet, "top")).id
                d.qpos[m.jnt_qposadr[j]] = -fp.OPENED_MM / 1000.0
                mujoco.mj_forward(m, d)
                obs = robot.observe()
                boxes = {det["camera"]: tuple(det["box"]) for det in
                         locate_boxes(robot.segmentation, bowl, list(cams))["detections"]}
                est = locate(bowl, boxes, cams, obs.frames)  # type: ignore[arg-type]
                if est is not None:
                    centre = d.xpos[m.body(bowl).id] * 1000.0 + np.array([0.0, 0.0, get_entry("black_bowl").height_mm / 2])
                    off2 = centre - np.asarray(est.position_mm)
                    samples.setdefault("bowl", []).append((float(off2[0]), float(off2[1]), float(off2[2])))
                    print(f"seed {seed}: bowl   offset ({off2[0]:6.1f}, {off2[1]:6.1f}, {off2[2]:6.1f}) mm  [{est.method}] "
                          "(world x, y, z; z to its middle)", flush=True)
    return samples


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="3-9", help="LO-HI (default 3-9)")
    ap.add_argument("--task", default=TASK, help=f"a LIBERO task with the cabinet and the stove (default {TASK})")
    a = ap.parse_args(argv)
    samples = measure(_seeds(a.seeds), a.task)
    print("part    mean offset mm          spread          prior in use")
    for key, offs in samples.items():
        arr = np.array(offs)
        prior = PRIORS[key]
        mean, spread = arr.mean(axis=0), (arr.max(axis=0) - arr.min(axis=0)) / 2
        print(f"{key:6s}  ({', '.join(f'{v:6.1f}' for v in mean)})   +-({', '.join(f'{v:4.1f}' for v in spread)})    {prior}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
