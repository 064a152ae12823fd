"""``binpick calibrate camera|stereo|handeye``: checkerboard calibrations with OpenCV;
``binpick calibrate color-depth``: seed 003's colour → depth pixel map, measured in the cell."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from binpick.cli.common import (
    SetOpt,
    console,
    ensure_offscreen_gl,
    friendly_errors,
    results,
)
from binpick.errors import ConfigError

calibrate_app = typer.Typer(help="Calibrate cameras from checkerboard photos.", no_args_is_help=True)

ImagesOpt = Annotated[Path, typer.Option("--images", help="Folder of board photos.")]
PatternOpt = Annotated[str, typer.Option("--pattern", help="Which files of the folder to use (glob).")]
BoardOpt = Annotated[str, typer.Option("--board", help="Inner corners COLSxROWS, e.g. 7x7 or 9x6.")]
SquareOpt = Annotated[float, typer.Option("--square", help="Square side in metres.")]
JsonOpt = Annotated[Path | None, typer.Option("--json", help="Write the numbers to this JSON file.")]
FixK3Opt = Annotated[bool, typer.Option("--fix-k3/--free-k3", help="Hold k3 at 0 (narrow lenses fit it badly).")]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def parse_board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--board {text!r} must be COLSxROWS inner corners, e.g. 7x7 or 9x6") from None
    return cols, rows


def image_files(folder: Path, pattern: str) -> list[Path]:
    if not folder.is_dir():
        raise ConfigError(f"--images {folder} is not a folder of board photos")
    files = sorted(p for p in folder.glob(pattern) if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise ConfigError(f"no images matching {pattern!r} in {folder}")
    return files


def _write_json(path: Path | None, obj: dict) -> None:
    if path is not None:
        from binpick.atomic_io import write_json_atomic

        write_json_atomic(path, obj)


def _flags(fix_k3: bool) -> int:
    import cv2

    return cv2.CALIB_FIX_K3 if fix_k3 else 0


@calibrate_app.command("camera")
@friendly_errors
def camera(
    images: ImagesOpt,
    out: Annotated[Path, typer.Option("--out", help="OpenCV FileStorage YAML to write (camera_matrix, …).")],
    board: BoardOpt = "7x7",
    square: SquareOpt = 0.025,
    pattern: PatternOpt = "*",
    json_out: JsonOpt = None,
    fix_k3: FixK3Opt = False,
) -> None:
    """Intrinsics and distortion (OpenCV), plus seed 000's least-squares k1, k2 (eq 3–5)."""
    from binpick.calibration import calibrate_camera, calibration_summary, save_calibration

    files = image_files(images, pattern)
    with console.status(f"finding the board in {len(files)} photos and calibrating…"):
        cal = calibrate_camera(files, parse_board(board), square, flags=_flags(fix_k3))
    save_calibration(out, cal)
    summary = calibration_summary(cal)
    _write_json(json_out, summary)
    k = cal.intrinsics
    results.print(
        f"rms {cal.rms_px:.3f} px over {cal.views_used} views ({cal.views_skipped} skipped); "
        f"fx {k.fx:.2f} fy {k.fy:.2f} cx {k.cx:.2f} cy {k.cy:.2f}; k1 {k.dist[0]:.4f} k2 {k.dist[1]:.4f} "
        f"(least squares: k1 {cal.k1_lsq:.4f} k2 {cal.k2_lsq:.4f}) → {out}"
    )
    for s in cal.skipped:
        console.print(f"skipped {s.name}: {s.reason}")


@calibrate_app.command("stereo")
@friendly_errors
def stereo(
    images: ImagesOpt,
    left: Annotated[str, typer.Option("--left", help="Glob of the left camera's photos in the folder.")],
    right: Annotated[str, typer.Option("--right", help="Glob of the right camera's photos in the folder.")],
    board: BoardOpt = "9x6",
    square: SquareOpt = 0.025,
    json_out: JsonOpt = None,
    fix_k3: FixK3Opt = True,
) -> None:
    """Rotation, translation and baseline of a stereo pair (each camera calibrated first)."""
    from binpick.calibration import calibrate_camera, calibrate_stereo

    lf, rf = image_files(images, left), image_files(images, right)
    if len(lf) != len(rf):
        raise ConfigError(f"{len(lf)} left and {len(rf)} right photos: the pair needs one of each per view")
    b = parse_board(board)
    with console.status("calibrating both cameras and the pair…"):
        lc = calibrate_camera(lf, b, square, flags=_flags(fix_k3))
        rc = calibrate_camera(rf, b, square, flags=_flags(fix_k3))
        st = calibrate_stereo(lf, rf, b, square, lc, rc)
    out = {"R": st.R.tolist(), "t_m": st.t.ravel().tolist(), "baseline_m": st.baseline_m, "rms": st.rms_px,
           "pairs_used": len(st.used), "pairs_skipped": len(st.skipped),
           "left": {"fx": lc.intrinsics.fx, "rms": lc.rms_px}, "right": {"fx": rc.intrinsics.fx, "rms": rc.rms_px}}
    _write_json(json_out, out)
    results.print(f"baseline {1e3 * st.baseline_m:.2f} mm, rms {st.rms_px:.3f} px over {len(st.used)} pairs")


@calibrate_app.command("handeye")
@friendly_errors
def handeye(
    images: ImagesOpt,
    poses: Annotated[Path, typer.Option("--poses", help="JSON with T_base_tool: one 4x4 per photo, in order.")],
    pattern: PatternOpt = "*",
    board: BoardOpt = "9x6",
    square: SquareOpt = 0.025,
    method: Annotated[str, typer.Option("--method", help="OpenCV method: tsai, park, horaud, andreff, daniilidis.")]
    = "park",
    json_out: JsonOpt = None,
    fix_k3: FixK3Opt = True,
) -> None:
    """Camera-to-tool transform of an eye-in-hand camera (OpenCV calibrateHandEye)."""
    import numpy as np

    from binpick.calibration import calibrate_camera, calibrate_hand_eye

    files = image_files(images, pattern)
    try:
        T_list = [np.asarray(T, float) for T in json.loads(poses.read_text())["T_base_tool"]]
    except (OSError, ValueError, KeyError) as e:
        raise ConfigError(f"--poses {poses}: cannot read T_base_tool from it ({e})") from None
    if len(T_list) != len(files):
        raise ConfigError(f"{len(files)} photos but {len(T_list)} tool poses in {poses}: give one pose per photo")
    b = parse_board(board)
    with console.status("calibrating the camera and the hand-eye transform…"):
        cal = calibrate_camera(files, b, square, flags=_flags(fix_k3))
        he = calibrate_hand_eye(T_list, files, b, square, cal, method=method)
    out = {"T_tool_camera": he.T.tolist(), "method": he.method, "views_used": len(he.used),
           "residual_translation_m_max": float(max(he.residual_translation_m, default=0.0)),
           "residual_rotation_rad_max": float(max(he.residual_rotation_rad, default=0.0))}
    _write_json(json_out, out)
    t = he.T[:3, 3]
    results.print(f"T_tool_camera translation ({', '.join(f'{1e3 * v:.1f}' for v in t)}) mm over {len(he.used)} views")


@calibrate_app.command("color-depth")
@friendly_errors(cell="--set")
def color_depth(
    out: Annotated[Path, typer.Option("--out", help="JSON file to write the map (l_x, l_y, b_x, b_y) to.")],
    camera: Annotated[str, typer.Option("--camera", help="The RGB-D camera of the cell.")] = "overhead",
    measurements: Annotated[int, typer.Option("--measurements", help="Placements of the plate (the paper: 10).")]
    = 10,
    method: Annotated[str, typer.Option("--method", help="Fit: paper (seed 003 §III-C) or lstsq.")] = "paper",
    tilt_deg: Annotated[float, typer.Option("--tilt-deg", help="Turn the plate this far off the image axes "
                                                               "(0: parallel, as the paper; 1.5 is more accurate).")]
    = 0.0,
    seed: Annotated[int, typer.Option("--seed", help="Draws the plate's placements.")] = 0,
    overrides: SetOpt = None,
) -> None:
    """Seed 003 eq (1) in the simulated cell: a white plate held over the empty bin, its corners found in the
    colour and the depth image at each placement (e.g. --set cameras.overhead.depth_size_px=[512,424])."""
    ensure_offscreen_gl()
    import dataclasses

    from binpick.calibration.color_depth_storage import save_color_depth_calibration
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.config import SimCellConfig
    from binpick.cell.sim.stager import SimStager
    from binpick.collect.color_depth_views import calibrate_color_depth
    from binpick.config_override import apply_overrides

    cfg = apply_overrides(dataclasses.replace(SimCellConfig(), n_parts=0), list(overrides or []))
    cell = SimCell(cfg)
    try:
        with console.status(f"measuring the plate at {measurements} placements…"):
            cal = calibrate_color_depth(cell, SimStager(cell), camera, measurements, method, seed=seed,
                                        tilt_deg=tilt_deg)
    finally:
        cell.rig.close()
    save_color_depth_calibration(out, cal)
    m = cal.cmap
    results.print(f"l_x {m.l_x:.5f} l_y {m.l_y:.5f} b_x {m.b_x:.3f} b_y {m.b_y:.3f} (depth px per undistorted colour "
                  f"px); residual rms {cal.residual_rms_px:.3f} max {cal.residual_max_px:.3f} depth px over "
                  f"{len(cal.uv_color_px)} corners → {out}")
