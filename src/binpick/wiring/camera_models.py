"""The simulated cell's cameras, calibrated as a user calibrates a real cell, and the models it then reports.

Onboarding shoots calibration photos in the empty cell and calibrates every camera from them, with the same
functions ``binpick calibrate`` runs on a user's photos:

* the fixed overhead camera: intrinsics from a board moved in front of it (``calibrate camera``), then its
  pose in the base frame from a board held by the tool (``calibrate handeye --mode eye-to-hand``);
* each wrist camera: intrinsics and ``T_tool_camera`` from a board on the bin floor seen from varied tool
  poses (``calibrate camera`` and ``calibrate handeye``).

The results are written as a ``cell.yaml`` with calibration files (:mod:`binpick.cell.cell_file`), cached
under ``cell/cameras-<key>``; a cell whose config names that file (``SimCellConfig.calibration``) reports
those models in :meth:`describe` and in every frame instead of the simulator's own. ``models="truth"``
(``--set cameras.models=truth``) keeps the simulator's own models, for comparison.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from binpick.cell.sim.config import FaultConfig, SimCellConfig

__all__ = ["CameraModelsConfig", "CAMERA_FILE", "calibrate_sim_cameras", "with_camera_models", "reporting"]

CAMERA_FILE = "cameras.yaml"
MODELS = ("calibrated", "truth")
MIN_TOOL_VIEWS = 6


@dataclass(frozen=True)
class CameraModelsConfig:
    """Which camera models the cell reports (``--set cameras.models=truth``), and the calibration session.

    Attributes:
        models: ``"calibrated"``: what calibration measured (the default, as a real cell); ``"truth"``:
            the simulator's own models.
        board_views: photos per calibration (overhead; board on the tool; wrist).
        seed: draws the board's and the tool's poses.
        cell_file: a ``cell.yaml`` whose cameras' calibration files the cell reports instead of calibrating
            (``models="calibrated"`` only); None: calibrate in the cell.
    """

    models: Literal["calibrated", "truth"] = "calibrated"
    board_views: int = 15
    seed: int = 0
    cell_file: str | None = None

    def __post_init__(self) -> None:
        if self.models not in MODELS:
            from binpick.errors import UnknownNameError

            raise UnknownNameError("camera model source (cameras.models)", self.models, MODELS)
        if self.board_views < 6:
            from binpick.errors import ConfigError

            raise ConfigError(f"cameras.board_views = {self.board_views}: calibration needs at least 6 views")


def _session_cell(cfg: SimCellConfig, cam: CameraModelsConfig) -> SimCellConfig:
    return dataclasses.replace(cfg, n_parts=0, light="strong", contamination=False, faults=FaultConfig(),
                               calibration=None, seed=cam.seed)


def _calibrate(folder: Path, cfg: SimCellConfig, cam: CameraModelsConfig, say: Callable[[str], None]) -> None:
    import cv2

    from binpick.atomic_io import write_bytes_atomic, write_json_atomic
    from binpick.calibration import calibrate_camera, calibrate_eye_to_hand, calibrate_hand_eye
    from binpick.cell.camera_files import write_intrinsics, write_pose
    from binpick.cell.cell_file import cell_file_text
    from binpick.cell.sim.board_photos import cell_board, shoot_overhead_board, shoot_tool_board, shoot_wrist_board
    from binpick.cell.sim.cell import SimCell
    from binpick.cell.sim.photo_config import PhotoSessionConfig
    from binpick.cell.sim.photo_shots import WRIST_CAMERAS

    board = cell_board()
    b, sq = (board.cols, board.rows), board.square_m
    session = PhotoSessionConfig(board_views=cam.board_views, seed=cam.seed)
    cell = SimCell(_session_cell(cfg, cam))
    try:
        say(f"calibrating the cameras: {cam.board_views} board photos per camera")
        overhead = [Path(p) for p in shoot_overhead_board(cell, folder, session)]
        held = [Path(p) for p in shoot_tool_board(cell, folder, session)]
        wrist = [Path(p) for p in shoot_wrist_board(cell, folder, session)]
    finally:
        cell.rig.close()
    fix_k3 = cv2.CALIB_FIX_K3
    report: dict[str, dict] = {}
    entries: dict[str, dict[str, str]] = {}

    def tool_poses(sub: str) -> list[np.ndarray]:
        doc = json.loads((folder / "calibration" / sub / "tool_poses.json").read_text())
        return [np.asarray(T, float) for T in doc["T_base_tool"]]

    def record(name: str, cal, he, mount: str) -> None:
        key = "T_base_camera" if mount == "fixed" else "T_tool_camera"
        write_intrinsics(folder / f"{name}.yaml", cal.intrinsics, {"rms": cal.rms_px, "views_used": cal.views_used})
        write_pose(folder / f"{name}.pose.yaml", key, he.T)
        entries[name] = {"driver": "sim", "intrinsics": f"{name}.yaml", "pose": f"{name}.pose.yaml", "mount": mount}
        report[name] = {"calibrated": True, "rms_px": cal.rms_px, "views_used": cal.views_used, "hand_eye_views": len(he.used),
                        "hand_eye_residual_mm_max": 1e3 * max(he.residual_translation_m, default=0.0),
                        "hand_eye_residual_deg_max": float(np.degrees(max(he.residual_rotation_rad, default=0.0)))}

    cal = calibrate_camera(overhead, b, sq, flags=fix_k3)
    record("overhead", cal, calibrate_eye_to_hand(tool_poses("tool_board"), held, b, sq, cal), "fixed")
    T_wrist = tool_poses("wrist")
    for name in WRIST_CAMERAS:
        files = [p for p in wrist if p.stem.endswith(name)]
        if len(files) < MIN_TOOL_VIEWS:  # e.g. a jaw's fingers hide the board from most tool poses
            report[name] = {"calibrated": False, "reason": f"only {len(files)} clear board views "
                            f"(need {MIN_TOOL_VIEWS}); the camera keeps the cell's own model"}
            say(f"camera {name} not calibrated: {report[name]['reason']}")
            continue
        cal = calibrate_camera(files, b, sq, flags=fix_k3)
        record(name, cal, calibrate_hand_eye(T_wrist, files, b, sq, cal), "tool")
    write_json_atomic(folder / "report.json", report)
    write_bytes_atomic(folder / CAMERA_FILE, cell_file_text(entries).encode())
    say("calibrated: " + "; ".join(f"{n} rms {r['rms_px']:.2f} px" for n, r in report.items() if r["calibrated"]))


def calibrate_sim_cameras(cfg: SimCellConfig, cam: CameraModelsConfig = CameraModelsConfig(),
                          say: Callable[[str], None] = lambda _m: None, root: Path | None = None) -> Path:
    """The ``cameras.yaml`` of the cell of ``cfg``'s cameras, tool and bin: from the cache, or shot and
    calibrated now (about a minute)."""
    from binpick.cell.sim.cell import SimCell
    from binpick.pipeline.cache import cached_step

    probe = SimCell(_session_cell(cfg, cam))
    try:
        identity = probe.describe().identity()
    finally:
        probe.rig.close()
    key = {"cell": identity, "session": {"board_views": cam.board_views, "seed": cam.seed}}
    folder = cached_step("cell", "cameras", key, lambda f: _calibrate(f, cfg, cam, say), say,
                         root, what="camera calibration")
    return folder / CAMERA_FILE


def with_camera_models(cfg: SimCellConfig, cam: CameraModelsConfig = CameraModelsConfig(),
                       say: Callable[[str], None] = lambda _m: None, root: Path | None = None) -> SimCellConfig:
    """``cfg`` reporting the camera models ``cam`` asks for: calibrated (calibrating now if not cached) or
    the simulator's own. A config that already names a calibration keeps it."""
    if cam.models == "truth":
        return dataclasses.replace(cfg, calibration=None)
    if cfg.calibration is not None:
        return cfg
    if cam.cell_file is not None:
        from binpick.cell.cell_file import load_cell_file

        load_cell_file(cam.cell_file)  # a bad file fails here, in one line, before any work
        return dataclasses.replace(cfg, calibration=str(Path(cam.cell_file).resolve()))
    return dataclasses.replace(cfg, calibration=str(calibrate_sim_cameras(cfg, cam, say, root)))


def reporting(calibration: str | None,
              prepare: Callable[[SimCellConfig], SimCellConfig] | None = None) -> Callable[[SimCellConfig], SimCellConfig]:
    """A ``prepare_cell`` for the benches: ``prepare`` (e.g. the recipe's tool), then report the camera
    models of ``calibration`` (a ``cameras.yaml``; None: the simulator's own)."""
    return lambda c: dataclasses.replace(prepare(c) if prepare else c, calibration=calibration)
