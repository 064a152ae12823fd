"""``binpick calibrate camera|stereo|handeye``: calibrations from photos of a chessboard, ChArUco board or
circle grid with OpenCV, each with its report (per-view residuals, outlier views dropped, expected error at
the bin floor); ``binpick calibrate color-depth``: seed 003's colour → depth pixel map, measured in the cell."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from binpick.cli.common import (
    SetOpt,
    console,
    ensure_offscreen_gl,
    friendly_errors,
    results,
)
from binpick.errors import ConfigError, UnknownNameError

if TYPE_CHECKING:
    from binpick.calibration import CalibrationReport, TargetSpec

calibrate_app = typer.Typer(help="Calibrate cameras from photos of a calibration target.", no_args_is_help=True)

ImagesOpt = Annotated[Path, typer.Option("--images", help="Folder of board photos.")]
PatternOpt = Annotated[str, typer.Option("--pattern", help="Which files of the folder to use (glob).")]
BoardOpt = Annotated[str, typer.Option("--board", help="COLSxROWS: a chessboard's inner corners (7x7, 9x6), a "
                                                       "ChArUco board's squares, a circle grid's circles.")]
SquareOpt = Annotated[float, typer.Option("--square", help="Square side (chessboard, ChArUco) or circle spacing "
                                                           "(circles; acircles: the row spacing), metres.")]
TargetOpt = Annotated[str, typer.Option("--target", help="Calibration target: chessboard, charuco, circles or "
                                                         "acircles (asymmetric circle grid).")]
MarkerOpt = Annotated[float | None, typer.Option("--marker", help="ChArUco marker side in metres.")]
DictionaryOpt = Annotated[str, typer.Option("--dictionary", help="ChArUco marker dictionary, e.g. DICT_5X5_100.")]
JsonOpt = Annotated[Path | None, typer.Option("--json", help="Write the numbers to this JSON file.")]
FixK3Opt = Annotated[bool, typer.Option("--fix-k3/--free-k3", help="Hold k3 at 0 (narrow lenses fit it badly).")]
WarnOpt = Annotated[float, typer.Option("--warn-mm", help="Warn when the expected error at the floor (95 %) "
                                                          "is above this, mm.")]
DrawsOpt = Annotated[int, typer.Option("--draws", help="Bootstrap draws of the expected floor error (0: skip).")]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
HAND_EYE_MODES = ("eye-in-hand", "eye-to-hand")


def parse_board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"--board {text!r} must be COLSxROWS inner corners, e.g. 7x7 or 9x6") from None
    return cols, rows


def parse_target(kind: str, board: str, square: float, marker: float | None, dictionary: str) -> TargetSpec:
    """The :class:`~binpick.calibration.TargetSpec` of the command-line options."""
    from binpick.calibration import TargetSpec

    if kind == "charuco" and marker is None:
        raise ConfigError("--target charuco needs --marker, the marker side in metres (smaller than --square)")
    cols, rows = parse_board(board)
    return TargetSpec(kind, cols, rows, square, marker if kind == "charuco" else None, dictionary)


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


def _print_report(report: CalibrationReport | None, what: str, warn_mm: float) -> None:
    """The dropped views, the expected floor error and, when it is too large, a warning line."""
    from binpick.calibration import floor_error_warning

    if report is None:
        return
    for d in report.dropped:
        console.print(f"{what}: dropped {d.view}: {d.reason}")
    fe = report.floor_error
    if fe is not None:
        results.print(f"{what}: expected error at {fe.distance_m:.2f} m: mean {fe.mean_mm:.2f} mm, "
                      f"95 % {fe.p95_mm:.2f} mm ({fe.draws} bootstrap draws)")
    warning = floor_error_warning(report, warn_mm, what)
    if warning is not None:
        console.print(f"[yellow]warning:[/yellow] {warning}")


@calibrate_app.command("camera")
@friendly_errors
def camera(
    images: ImagesOpt,
    out: Annotated[Path, typer.Option("--out", help="OpenCV FileStorage YAML to write (camera_matrix, …).")],
    board: BoardOpt = "7x7",
    square: SquareOpt = 0.025,
    target: TargetOpt = "chessboard",
    marker: MarkerOpt = None,
    dictionary: DictionaryOpt = "DICT_5X5_100",
    pattern: PatternOpt = "*",
    json_out: JsonOpt = None,
    fix_k3: FixK3Opt = False,
    floor_distance: Annotated[float, typer.Option("--floor-distance", help="Working distance of the expected "
                                                                           "error, metres.")] = 1.0,
    warn_mm: WarnOpt = 2.0,
    draws: DrawsOpt = 20,
) -> None:
    """Intrinsics and distortion (OpenCV), plus seed 000's least-squares k1, k2 (eq 3–5), and the report."""
    from binpick.calibration import calibrate_camera, calibration_summary, save_calibration

    spec = parse_target(target, board, square, marker, dictionary)
    files = image_files(images, pattern)
    with console.status(f"finding the {spec.kind} in {len(files)} photos and calibrating…"):
        cal = calibrate_camera(files, spec, flags=_flags(fix_k3), draws=draws, floor_distance_m=floor_distance)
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
    _print_report(cal.report, "camera", warn_mm)


@calibrate_app.command("stereo")
@friendly_errors
def stereo(
    images: ImagesOpt,
    left: Annotated[str, typer.Option("--left", help="Glob of the left camera's photos in the folder.")],
    right: Annotated[str, typer.Option("--right", help="Glob of the right camera's photos in the folder.")],
    board: BoardOpt = "9x6",
    square: SquareOpt = 0.025,
    target: TargetOpt = "chessboard",
    marker: MarkerOpt = None,
    dictionary: DictionaryOpt = "DICT_5X5_100",
    json_out: JsonOpt = None,
    fix_k3: FixK3Opt = True,
    floor_distance: Annotated[float, typer.Option("--floor-distance", help="Working distance of the expected "
                                                                           "error, metres.")] = 1.0,
    warn_mm: WarnOpt = 2.0,
    draws: DrawsOpt = 20,
) -> None:
    """Rotation, translation and baseline of a stereo pair (each camera calibrated first), and the reports."""
    from binpick.calibration import calibrate_camera, calibrate_stereo, report_summary, stereo_summary

    lf, rf = image_files(images, left), image_files(images, right)
    if len(lf) != len(rf):
        raise ConfigError(f"{len(lf)} left and {len(rf)} right photos: the pair needs one of each per view")
    spec = parse_target(target, board, square, marker, dictionary)
    options = {"draws": draws, "floor_distance_m": floor_distance}
    with console.status("calibrating both cameras and the pair…"):
        lc = calibrate_camera(lf, spec, flags=_flags(fix_k3), **options)
        rc = calibrate_camera(rf, spec, flags=_flags(fix_k3), **options)
        st = calibrate_stereo(lf, rf, spec, None, lc, rc, **options)
    out = stereo_summary(st)
    out["left"] = {"fx": lc.intrinsics.fx, "rms": lc.rms_px, "report": report_summary(lc.report)}
    out["right"] = {"fx": rc.intrinsics.fx, "rms": rc.rms_px, "report": report_summary(rc.report)}
    _write_json(json_out, out)
    results.print(f"baseline {1e3 * st.baseline_m:.2f} mm, rms {st.rms_px:.3f} px over {len(st.used)} pairs")
    for what, rep in (("left camera", lc.report), ("right camera", rc.report), ("stereo", st.report)):
        _print_report(rep, what, warn_mm)


@calibrate_app.command("handeye")
@friendly_errors
def handeye(
    images: ImagesOpt,
    poses: Annotated[Path, typer.Option("--poses", help="JSON with T_base_tool: one 4x4 per photo, in order.")],
    pattern: PatternOpt = "*",
    board: BoardOpt = "9x6",
    square: SquareOpt = 0.025,
    target: TargetOpt = "chessboard",
    marker: MarkerOpt = None,
    dictionary: DictionaryOpt = "DICT_5X5_100",
    mode: Annotated[str, typer.Option("--mode", help="eye-in-hand: camera on the tool, board fixed (gives "
                                                     "T_tool_camera); eye-to-hand: camera fixed, board held by "
                                                     "the tool (gives T_base_camera).")] = "eye-in-hand",
    camera: Annotated[Path | None, typer.Option("--camera", help="The camera's calibration YAML (as `calibrate "
                                                                 "camera --out` writes); default: calibrate it "
                                                                 "from these photos.")] = None,
    method: Annotated[str, typer.Option("--method", help="OpenCV method: tsai, park, horaud, andreff, daniilidis.")]
    = "park",
    json_out: JsonOpt = None,
    pose_out: Annotated[Path | None, typer.Option("--out", help="Write the transform as OpenCV FileStorage YAML "
                                                                "(T_tool_camera or T_base_camera), the pose file "
                                                                "of a camera in cell.yaml.")] = None,
    fix_k3: FixK3Opt = True,
    floor_distance: Annotated[float | None, typer.Option("--floor-distance", help="Working distance of the "
                                                                                  "expected error, metres "
                                                                                  "(default: the mean board "
                                                                                  "distance).")] = None,
    warn_mm: WarnOpt = 2.0,
    draws: DrawsOpt = 20,
) -> None:
    """Camera-to-tool (eye-in-hand) or camera-to-base (eye-to-hand) transform (OpenCV calibrateHandEye)."""
    import numpy as np

    from binpick.calibration import (
        calibrate_camera,
        calibrate_eye_to_hand,
        calibrate_hand_eye,
        calibration_summary,
        hand_eye_summary,
        load_intrinsics,
    )

    if mode not in HAND_EYE_MODES:
        raise UnknownNameError("hand-eye mode", mode, HAND_EYE_MODES)
    spec = parse_target(target, board, square, marker, dictionary)
    files = image_files(images, pattern)
    try:
        T_list = [np.asarray(T, float) for T in json.loads(poses.read_text())["T_base_tool"]]
    except (OSError, ValueError, KeyError) as e:
        raise ConfigError(f"--poses {poses}: cannot read T_base_tool from it ({e})") from None
    if len(T_list) != len(files):
        raise ConfigError(f"{len(files)} photos but {len(T_list)} tool poses in {poses}: give one pose per photo")
    solve = calibrate_hand_eye if mode == "eye-in-hand" else calibrate_eye_to_hand
    cal = None
    with console.status(f"calibrating the {mode} transform…"):
        if camera is not None:
            intr = load_intrinsics(camera)
        else:
            cal = calibrate_camera(files, spec, flags=_flags(fix_k3), draws=draws)
            intr = cal.intrinsics
        he = solve(T_list, files, spec, None, intr, method=method, draws=draws, floor_distance_m=floor_distance)
    out = hand_eye_summary(he)
    out["mode"] = mode
    if cal is not None:
        out["camera"] = calibration_summary(cal)
    _write_json(json_out, out)
    if pose_out is not None:
        from binpick.cell.camera_files import write_pose

        write_pose(pose_out, he.frame, he.T)
    t = he.T[:3, 3]
    results.print(f"{he.frame} translation ({', '.join(f'{1e3 * v:.1f}' for v in t)}) mm over {len(he.used)} views "
                  f"({len(he.skipped)} skipped)")
    if cal is not None:
        _print_report(cal.report, "camera", warn_mm)
    _print_report(he.report, mode, warn_mm)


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
