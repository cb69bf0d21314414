"""Cost of one camera frame: primitive objects against the converted LIBERO assets (six HOPE
packages on the wood table), shadows off and on at several shadow-map sizes, at 320x240 (the
test suite's size) and 640x480 (the default image size, docs/cameras.md).

Scenes: `empty` (sim.scene's table, arm and cameras, no objects), `primitives` (the same scene
with one box per HOPE package, of the package's size, where the packages stand: what a scene of
primitive shapes costs), `libero` (sim.libero_table: the same scene with the six converted
packages and the wood texture). Cameras: the four scene cameras (front, side, wrist, agentview)
and libero_table's close view. Each camera renders `--frames` frames after one warm-up; the
median is printed in ms per frame, and `mean4` is the mean over the four scene cameras (an
observation of the three default cameras costs about 3x that). Shadows: the top light casts them
with a `shadowsize` map (0 = off, sim.scene's default).

Run: `MUJOCO_GL=egl .venv/bin/python bench/render.py [--frames 10] [--shadows 0 1024 4096]
[--sizes 320x240 640x480] [--repeat 1] [--save-image docs/images/libero_hope_table.png]`.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from sim.cameras import ALL_CAMERAS, CameraRig, look_at_quat, parse_size  # noqa: E402
from sim.libero_assets import get_model  # noqa: E402
from sim.libero_table import (  # noqa: E402
    CLOSE_CAMERA,
    CLOSE_EYE_M,
    CLOSE_FOVY,
    CLOSE_TARGET_M,
    HOPE_SIX,
    build_libero_spec,
    set_shadows,
)
from sim.scene import build_spec  # noqa: E402

CAMERAS = (*ALL_CAMERAS, CLOSE_CAMERA)
IMAGE_SIZE = (640, 480)


def _with_close_camera(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    spec.worldbody.add_camera(name=CLOSE_CAMERA, pos=list(CLOSE_EYE_M),
                              quat=look_at_quat(CLOSE_EYE_M, CLOSE_TARGET_M, (0, 0, 1)), fovy=CLOSE_FOVY)
    return spec


def _add_primitives(spec: mujoco.MjSpec) -> None:
    """One box per HOPE package, of its size, where build_libero_spec puts the package."""
    for model, inst, x_mm, y_mm, yaw in HOPE_SIX:
        sx, sy, sz = get_model(model).size_mm
        half = math.radians(yaw) / 2.0
        body = spec.worldbody.add_body(name=inst, pos=[x_mm / 1000.0, y_mm / 1000.0, sz / 2000.0],
                                       quat=[math.cos(half), 0.0, 0.0, math.sin(half)])
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[sx / 2000.0, sy / 2000.0, sz / 2000.0],
                      rgba=[0.8, 0.3, 0.2, 1.0])


def build(scene: str, shadowsize: int) -> mujoco.MjModel:
    if scene == "libero":
        spec = build_libero_spec(HOPE_SIX, shadowsize=shadowsize)
    else:
        spec = _with_close_camera(build_spec([]))
        if scene == "primitives":
            _add_primitives(spec)
        set_shadows(spec, shadowsize)
    return spec.compile()


def measure(model: mujoco.MjModel, frames: int, size: tuple[int, int]) -> dict[str, float]:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rig = CameraRig(model)
    out = {}
    try:
        for cam in CAMERAS:
            rig.rgb(data, cam, size)  # warm-up (texture upload, shadow map allocation)
            times = []
            for _ in range(frames):
                t0 = time.perf_counter()
                rig.rgb(data, cam, size)
                times.append((time.perf_counter() - t0) * 1000.0)
            out[cam] = statistics.median(times)
    finally:
        rig.close()
    return out


def save_image(path: Path, shadowsize: int) -> None:
    import cv2

    model = build("libero", shadowsize)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rig = CameraRig(model)
    try:
        rgb = rig.rgb(data, CLOSE_CAMERA, IMAGE_SIZE)
    finally:
        rig.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), rgb[:, :, ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"saved {path} ({CLOSE_CAMERA}, shadowsize {shadowsize})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=1,
                    help="measure each scene this many times and keep each camera's fastest median "
                         "(steadier on a machine that other work shares)")
    ap.add_argument("--shadows", type=int, nargs="+", default=[0, 1024, 4096], help="shadow map sizes (0 = off)")
    ap.add_argument("--sizes", nargs="+", default=["320x240", "640x480"], help="image sizes, WxH")
    ap.add_argument("--scenes", nargs="+", default=["empty", "primitives", "libero"])
    ap.add_argument("--save-image", type=Path, default=None, help="also save the libero scene's close view here")
    ap.add_argument("--image-shadows", type=int, default=1024)
    args = ap.parse_args()
    sizes = [parse_size(s) for s in args.sizes]
    load = " ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"ms per camera frame (median of {args.frames}, best of {max(1, args.repeat)}), MUJOCO_GL={os.environ.get('MUJOCO_GL')}, "
          f"{os.cpu_count()} CPUs, load average {load} (other work inflates the times)")
    print(f"{'scene':11s} {'size':>8s} {'shadows':>8s} " + " ".join(f"{c:>12s}" for c in CAMERAS) + f" {'mean4':>8s}")
    for scene in args.scenes:
        for shadowsize in args.shadows:
            model = build(scene, shadowsize)
            for size in sizes:
                runs = [measure(model, args.frames, size) for _ in range(max(1, args.repeat))]
                res = {c: min(r[c] for r in runs) for c in CAMERAS}
                label = "off" if shadowsize == 0 else str(shadowsize)
                mean4 = statistics.mean(res[c] for c in ALL_CAMERAS)
                print(f"{scene:11s} {size[0]:>4d}x{size[1]:<3d} {label:>8s} "
                      + " ".join(f"{res[c]:12.1f}" for c in CAMERAS) + f" {mean4:8.1f}", flush=True)
    if args.save_image is not None:
        save_image(args.save_image, args.image_shadows)


if __name__ == "__main__":
    main()
