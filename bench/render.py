"""Cost of one camera frame at 640x480: today's primitive objects against the converted LIBERO
assets (six HOPE packages on the wood table), shadows off and on.

Scenes: `empty` (sim.scene's table, arm and cameras, no objects), `primitives` (sim.scene with six
catalog primitives where the HOPE packages stand), `libero` (sim.libero_table: the same scene
with the six converted packages and the wood texture). Each camera renders `--frames` frames after
one warm-up; the median is printed in ms per frame. Shadows: the top light casts them with a
`shadowsize` map (0 = off, sim.scene's default).

Run: `MUJOCO_GL=egl .venv/bin/python bench/render.py [--frames 10] [--shadows 0 1024 4096]
[--save-image docs/images/libero_hope_table.png]`.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

from sim.cameras import CameraRig  # noqa: E402
from sim.libero_table import CLOSE_CAMERA, HOPE_SIX, build_libero_spec, set_shadows  # noqa: E402
from sim.scene import Placement, build_spec  # noqa: E402

SIZE = (640, 480)
CAMERAS = ("front", "side", "wrist", CLOSE_CAMERA)
PRIMITIVE_FOR = {"ketchup": "ketchup_bottle", "milk": "milk", "alphabet_soup": "alphabet_soup",
                 "bbq_sauce": "bbq_sauce", "cream_cheese": "cream_cheese", "butter": "butter"}


def _with_close_camera(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    from sim.cameras import look_at_quat
    from sim.libero_table import CLOSE_EYE_M, CLOSE_FOVY, CLOSE_TARGET_M

    spec.worldbody.add_camera(name=CLOSE_CAMERA, pos=list(CLOSE_EYE_M),
                              quat=look_at_quat(CLOSE_EYE_M, CLOSE_TARGET_M, (0, 0, 1)), fovy=CLOSE_FOVY)
    return spec


def build(scene: str, shadowsize: int) -> mujoco.MjModel:
    if scene == "libero":
        spec = build_libero_spec(HOPE_SIX, shadowsize=shadowsize)
    else:
        placements = [] if scene == "empty" else [
            Placement(PRIMITIVE_FOR[m], inst, x, y, 0.0) for m, inst, x, y, _ in HOPE_SIX]
        spec = _with_close_camera(build_spec(placements))
        set_shadows(spec, shadowsize)
    return spec.compile()


def measure(model: mujoco.MjModel, frames: int) -> dict[str, float]:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rig = CameraRig(model)
    out = {}
    try:
        for cam in CAMERAS:
            rig.rgb(data, cam, SIZE)  # warm-up (texture upload, shadow map allocation)
            times = []
            for _ in range(frames):
                t0 = time.perf_counter()
                rig.rgb(data, cam, SIZE)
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
        rgb = rig.rgb(data, CLOSE_CAMERA, SIZE)
    finally:
        rig.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), rgb[:, :, ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"saved {path} ({CLOSE_CAMERA}, shadowsize {shadowsize})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--shadows", type=int, nargs="+", default=[0, 1024, 4096], help="shadow map sizes (0 = off)")
    ap.add_argument("--scenes", nargs="+", default=["empty", "primitives", "libero"])
    ap.add_argument("--save-image", type=Path, default=None, help="also save the libero scene's close view here")
    ap.add_argument("--image-shadows", type=int, default=1024)
    args = ap.parse_args()
    print(f"ms per frame at {SIZE[0]}x{SIZE[1]} (median of {args.frames}), MUJOCO_GL={os.environ.get('MUJOCO_GL')}")
    print(f"{'scene':12s} {'shadows':>8s} " + " ".join(f"{c:>13s}" for c in CAMERAS))
    for scene in args.scenes:
        for shadowsize in args.shadows:
            model = build(scene, shadowsize)
            res = measure(model, args.frames)
            label = "off" if shadowsize == 0 else str(shadowsize)
            print(f"{scene:12s} {label:>8s} " + " ".join(f"{res[c]:13.1f}" for c in CAMERAS), flush=True)
    if args.save_image is not None:
        save_image(args.save_image, args.image_shadows)


if __name__ == "__main__":
    main()
