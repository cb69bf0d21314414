"""`motormind calibrate`: a hand-eye calibration from recorded board images and robot poses (or a
synthetic data set with `--synthetic`), every figure printed; exit 1 when a threshold is exceeded
(nothing is written then). Capturing live by driving the arm is not part of this command."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any

from hardware.calibration import (
    DEFAULT_BOARD,
    METHODS,
    MODES,
    BoardSpec,
    CalibrationError,
    CalibrationReport,
    Thresholds,
    calibrate,
    make_synthetic,
    read_images,
    read_poses,
    write_synthetic,
)
from hardware.calibration.transforms import difference
from hardware.cameras import CameraError, Intrinsics, read_camera_info
from hardware.cameras.recording import INTRINSICS_FILE
from server.commands.errors import CLIError

EPILOG = f"""\
examples:
  motormind calibrate --synthetic --mode eye-to-hand --out /tmp/front.json     see it work on generated images
  motormind calibrate --camera front --mode eye-to-hand --board {DEFAULT_BOARD} \\
      --poses capture/poses.json --images capture/images --out calib/front.json
  motormind calibrate --camera wrist --mode eye-in-hand --poses wrist/poses.json --images wrist/images \\
      --out calib/wrist.json --max-spread-mm 2

--images holds the images the poses file names and, unless --intrinsics is given, intrinsics.json (the
camera recording format); with neither, intrinsics are solved from the same images. docs/calibration.md
has the board, the capture procedure and every figure.
"""


def register(sub: Any) -> None:
    p = sub.add_parser("calibrate", help="hand-eye calibration of a camera from board images and robot poses",
                       description=__doc__, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--camera", default=None, help="the camera's name (default: intrinsics.json's, else 'camera')")
    p.add_argument("--mode", required=True, choices=MODES,
                   help="eye-to-hand: fixed camera, board on the gripper; eye-in-hand: wrist camera, board fixed")
    p.add_argument("--board", default=DEFAULT_BOARD, help=f"COLSxROWS:SQUARE_MM:MARKER_MM[:DICT][:legacy] (default {DEFAULT_BOARD})")
    p.add_argument("--poses", type=Path, default=None, help="the poses file (JSON; docs/calibration.md)")
    p.add_argument("--images", type=Path, default=None, help="the folder of images the poses file names")
    p.add_argument("--intrinsics", type=Path, default=None, help="intrinsics JSON (default: IMAGES/intrinsics.json)")
    p.add_argument("--serial", default=None, help="the camera's serial (default: intrinsics.json's)")
    p.add_argument("--method", default=None, choices=tuple(METHODS),
                   help="the solver whose answer is kept (default: the lowest chain reprojection RMS)")
    p.add_argument("--out", type=Path, default=None, help="where to write the calibration JSON")
    p.add_argument("--synthetic", action="store_true",
                   help="generate a synthetic data set (into --images' parent when given, else a temporary folder)")
    p.add_argument("--seed", type=int, default=0, help="the synthetic data set's seed")
    p.add_argument("--poses-count", type=int, default=14, help="synthetic poses (default 14)")
    t = p.add_argument_group("thresholds (a calibration outside any is refused)")
    for name, value in Thresholds().to_dict().items():
        t.add_argument("--" + name.replace("_", "-"), type=type(getattr(Thresholds(), name)), default=value,
                       dest=name, metavar="N", help=f"default {value:g}")
    p.set_defaults(handler=handle)


def _inputs(args: argparse.Namespace, tmp: Path) -> tuple[Path, Path, Path | None]:
    if args.synthetic:
        folder = args.images.parent if args.images is not None else tmp
        data = make_synthetic(args.mode, spec=BoardSpec.parse(args.board), n_poses=args.poses_count, seed=args.seed)
        poses, images = write_synthetic(data, folder, args.camera or "synthetic")
        print(f"synthetic {args.mode} data set: {len(data.images)} images in {images}, poses in {poses}, "
              f"truth in {folder / 'truth.json'}")
        return poses, images, None
    if args.poses is None or args.images is None:
        raise CLIError("calibrate: --poses and --images are required (or --synthetic)")
    return args.poses, args.images, args.intrinsics


def _print(report: CalibrationReport) -> None:
    r = report.result
    print(f"camera {r.camera} (serial {r.serial or '-'}), {r.mode}, board {r.board}")
    for v in report.views:
        status = "board not found (skipped)" if v.rms_px is None else f"{v.corners:3d} corners, PnP RMS {v.rms_px:.3f} px"
        print(f"  {v.image}: {status}")
    if report.intrinsics_rms_px is not None:
        i = r.intrinsics
        print(f"intrinsics solved from the images: fx {i.fx:.2f} fy {i.fy:.2f} cx {i.cx:.2f} cy {i.cy:.2f}, "
              f"RMS {report.intrinsics_rms_px:.3f} px")
    print("methods (chain reprojection RMS px; difference from the chosen in mm / deg):")
    for m, x in r.methods.items():
        d = difference(x, r.transform)
        mark = "  <- chosen" if m == r.method else ""
        print(f"  {m:<11} {report.per_method[m]['chain_rms_px']:7.3f} px   {d[0]:7.3f} mm {d[1]:7.4f} deg{mark}")
    f, th = r.figures, r.thresholds
    rows = [("usable poses", f"{f['n_poses']:.0f}", f">= {th['min_poses']:g}"),
            ("board reprojection RMS", f"{f['board_rms_px']:.3f} px", f"<= {th['max_board_rms_px']:g}"),
            ("chain reprojection RMS", f"{f['chain_rms_px']:.3f} px", f"<= {th['max_chain_rms_px']:g}"),
            ("spread between methods", f"{f['spread_mm']:.3f} mm, {f['spread_deg']:.4f} deg",
             f"<= {th['max_spread_mm']:g} mm, {th['max_spread_deg']:g} deg"),
            ("leave-one-out deviation", f"{f['loo_mm']:.3f} mm, {f['loo_deg']:.4f} deg",
             f"<= {th['max_loo_mm']:g} mm, {th['max_loo_deg']:g} deg"),
            ("largest rotation between poses", f"{f['rotation_deg']:.1f} deg", f">= {th['min_rotation_deg']:g}"),
            ("spread of rotation axes", f"{f['axis_spread_deg']:.1f} deg", f">= {th['min_axis_spread_deg']:g}"),
            ("board pose scatter (info)", f"{f['partner_spread_mm']:.3f} mm, {f['partner_spread_deg']:.4f} deg", "")]
    for name, value, limit in rows:
        print(f"  {name:<32} {value:<28} {limit}")
    print(f"{r.frame} ({r.method}), mm:")
    for row in r.transform:
        print("  [" + ", ".join(f"{v:10.4f}" for v in row) + "]")


def handle(args: argparse.Namespace) -> int:
    try:
        thresholds = Thresholds(**{k: getattr(args, k) for k in Thresholds.names()})
        spec = BoardSpec.parse(args.board)
        with tempfile.TemporaryDirectory(prefix="motormind-calib-") as tmp:
            poses_file, images_dir, intr_file = _inputs(args, Path(tmp))
            poses = read_poses(poses_file)
            images = read_images(images_dir, [name for name, _ in poses])
            camera, serial, intrinsics = args.camera or "camera", args.serial or "", None
            if intr_file is not None:
                intrinsics = Intrinsics.load(intr_file)
            elif (images_dir / INTRINSICS_FILE).is_file():
                info = read_camera_info(images_dir)
                camera, serial, intrinsics = args.camera or info.name, args.serial or info.serial, info.intrinsics
            report = calibrate(images, [t for _, t in poses], spec, args.mode, intrinsics, thresholds=thresholds,
                               camera=camera, serial=serial, method=args.method)
            _print(report)
            truth = images_dir.parent / "truth.json"
            if args.synthetic and truth.is_file():
                _print_truth(report, truth)
    except (CalibrationError, CameraError) as err:
        raise CLIError(f"calibrate: {err}") from err
    if report.failures:
        print("REFUSED (nothing written):")
        for line in report.failures:
            print(f"  - {line}")
        return 1
    if args.out is not None:
        print(f"accepted; written to {report.result.save(args.out)}")
    else:
        print("accepted (no --out: nothing written)")
    return 0


def _print_truth(report: CalibrationReport, path: Path) -> None:
    import json

    import numpy as np

    truth = np.asarray(json.loads(path.read_text())[report.result.frame], dtype=np.float64)
    print("error against the synthetic truth:")
    for m, x in report.result.methods.items():
        d = difference(x, truth)
        print(f"  {m:<11} {d[0]:.3f} mm {d[1]:.4f} deg")
