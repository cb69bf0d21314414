"""Render every camera of registered tasks' scenes into PNGs: what a model is shown.

    MUJOCO_GL=egl .venv/bin/python scripts/sample_images.py TASK_ID... --out docs/images/
        [--seed 0] [--size 640x480] [--max-side N] [--colours N] [--sheet] [--no-views]

For each task this builds the episode's scene (`sim.env.TaskEnv(task, seed)`, the layout a run
with that seed starts from) with every camera observed (sim.cameras.ALL_CAMERAS) and depth on,
takes one observation (`robot.observe()`), and writes `TASK_CAMERA.png` (RGB) for every camera
and `TASK_CAMERA_depth.png` (depth, colourised as the RealSense viewer does: histogram-equalised,
near red, far blue, black where there is no depth; the range in the file's `depth_range_m` text chunk) for the cameras that have depth (sim.cameras.DEPTH_CAMERAS).
Images are rendered at `--size` (default 640x480, the default image size) and written at that size
unless `--max-side` shrinks them; `--colours N` writes N-colour palette PNGs (much smaller files,
for committing); `--sheet` also writes `TASK_views.png`, every view in one image.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402
from PIL import Image, PngImagePlugin  # noqa: E402

from sim.cameras import ALL_CAMERAS, CAMERAS_ENV, IMAGE_SIZE_ENV, parse_size  # noqa: E402


def colourise_depth(depth: NDArray[np.float32]) -> tuple[NDArray[np.uint8], tuple[float, float]]:
    """Depth (m) -> RGB as the RealSense viewer's colouriser shows it by default: OpenCV's turbo
    map over the histogram-equalised depths (each colour covers as many pixels; near = red, far =
    blue), black where there is no depth (0); and the depth range in metres."""
    valid = np.isfinite(depth) & (depth > 0)
    out = np.zeros((*depth.shape, 3), np.uint8)
    if not valid.any():
        return out, (0.0, 0.0)
    values = depth[valid]
    ranks = np.searchsorted(np.sort(values), values, side="right") / values.size  # 0..1, the CDF
    bgr = cv2.applyColorMap((255 * (1.0 - ranks)).astype(np.uint8).reshape(-1, 1), cv2.COLORMAP_TURBO)
    out[valid] = bgr.reshape(-1, 3)[:, ::-1]
    return out, (float(values.min()), float(values.max()))


def _shrink(rgb: NDArray[np.uint8], max_side: int | None) -> NDArray[np.uint8]:
    h, w = rgb.shape[:2]
    if max_side is None or max(h, w) <= max_side:
        return rgb
    k = max_side / max(h, w)
    return np.asarray(cv2.resize(rgb, (round(w * k), round(h * k)), interpolation=cv2.INTER_AREA), dtype=np.uint8)


def write_png(path: Path, rgb: NDArray[np.uint8], colours: int | None, text: dict[str, str] | None = None) -> int:
    img = Image.fromarray(rgb)
    if colours is not None:
        img = img.quantize(colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    info = PngImagePlugin.PngInfo()
    for k, v in (text or {}).items():
        info.add_text(k, v)
    img.save(path, optimize=True, pnginfo=info)
    return path.stat().st_size


def _label(rgb: NDArray[np.uint8], text: str) -> NDArray[np.uint8]:
    out = rgb.copy()
    scale = max(out.shape[1] / 640.0, 0.4)
    cv2.putText(out, text, (6, int(22 * scale) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.7 * scale, (0, 0, 0), 4, cv2.LINE_AA)
    cv2.putText(out, text, (6, int(22 * scale) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.7 * scale, (255, 255, 255), 1,
                cv2.LINE_AA)
    return out


def sample(task_id: str, seed: int, out: Path, max_side: int | None, colours: int | None, sheet: bool,
           views: bool) -> list[tuple[Path, int]]:
    from sim.env import TaskEnv
    from sim.tasks.registry import get_task

    written: list[tuple[Path, int]] = []
    with TaskEnv(get_task(task_id), seed, depth=True) as env:
        obs = env.robot.observe()
    panels: list[tuple[str, NDArray[np.uint8]]] = []
    for name, frame in obs.frames.items():
        cam = frame.camera
        print(f"{task_id} {name}: {cam.width}x{cam.height} fx={cam.fx:.1f} fy={cam.fy:.1f} "
              f"eye_mm=({cam.pose[0, 3]:.0f}, {cam.pose[1, 3]:.0f}, {cam.pose[2, 3]:.0f}) {cam.mounted}"
              + (" +depth" if frame.depth is not None else ""))
        images: list[tuple[str, str, NDArray[np.uint8], dict[str, str]]] = [(f"{task_id}_{name}.png", name, frame.rgb, {})]
        if frame.depth is not None:
            rgb, (near, far) = colourise_depth(frame.depth)
            images.append((f"{task_id}_{name}_depth.png", f"{name} depth {near:.2f}-{far:.2f} m", rgb,
                           {"depth_range_m": f"{near:.3f} {far:.3f}",
                            "colour_map": "turbo over histogram-equalised depth, near red, far blue, black: none"}))
        for filename, label, rgb, text in images:
            small = _shrink(rgb, max_side)
            panels.append((label, small))
            if views:
                path = out / filename
                written.append((path, write_png(path, small, colours, text)))
    if sheet:
        tiles = [_label(p, label) for label, p in panels]
        h, w = tiles[0].shape[:2]
        tiles = [_shrink(t, max(w, h)) for t in tiles]  # every view has the same aspect ratio
        cols = 3 if len(tiles) > 4 else 2
        tiles += [np.full_like(tiles[0], 255)] * (-len(tiles) % cols)
        grid = np.vstack([np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)])
        path = out / f"{task_id}_views.png"
        written.append((path, write_png(path, grid, colours)))
    return written


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tasks", nargs="+", metavar="TASK_ID")
    ap.add_argument("--out", type=Path, default=Path("docs/images"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--size", default="640x480", help="render size WxH (default 640x480)")
    ap.add_argument("--max-side", type=int, default=None, help="shrink the written images to this longer side")
    ap.add_argument("--colours", type=int, default=None, help="write palette PNGs with this many colours")
    ap.add_argument("--sheet", action="store_true", help="also write TASK_views.png with every view")
    ap.add_argument("--no-views", action="store_true", help="write only the sheet")
    args = ap.parse_args()
    size = parse_size(args.size)
    os.environ[IMAGE_SIZE_ENV] = f"{size[0]}x{size[1]}"  # what TaskEnv's SimRobot renders at
    os.environ[CAMERAS_ENV] = ",".join(ALL_CAMERAS)  # and every camera, not only the default three
    args.out.mkdir(parents=True, exist_ok=True)
    total = 0
    for task_id in args.tasks:
        for path, nbytes in sample(task_id, args.seed, args.out, args.max_side, args.colours,
                                   args.sheet or args.no_views, not args.no_views):
            print(f"wrote {path} ({nbytes / 1024:.0f} KB)")
            total += nbytes
    print(f"{total / 1024:.0f} KB in all")


if __name__ == "__main__":
    main()
