"""``binpick photos``: shoot in the cell what a user would shoot with real cameras.

Seed 000 §3.1/§4.3.1: a few photos of the empty workspace and one of each part
are all the synthesis needs. Layout written under ``DIR``::

    manifest.json                      what was shot, the cameras' image sizes, the board, the plane distances
    backgrounds/<camera>/<light>.png   the empty bin (overhead; wrist pair 30 cm above the grasp height)
    parts/<part>/<camera>_<light>.png  one part alone in the bin, from exactly the background's pose
    calibration/overhead/view_NN.png   the board moved in front of the fixed overhead camera
    calibration/wrist/view_NN_<camera>.png + tool_poses.json
                                       the board fixed on the floor, the tool moved (stereo and hand-eye)
    sim_truth.json                     what calibration should recover (a real user has no such file)

A real user supplies the same folders from their own cameras.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from binpick.atomic_io import write_json_atomic, write_png_atomic
from binpick.cell.sim.board import BoardSpec
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.config import LIGHT_PRESETS, SimCellConfig
from binpick.errors import CellError, UnknownNameError
from binpick.geometry.transforms import R_TOOL_DOWN, make_T, rotation_about_axis

WRIST_CAMERAS = ("wrist_left", "wrist_right", "wrist_center")
BOARD_THICKNESS_M = 0.0052  # the backing plate's back face rests on the floor
BACKGROUND_CAMERAS = ("overhead", "wrist_left", "wrist_right")


@dataclass(frozen=True)
class PhotoSessionConfig:
    lights: tuple[str, ...] = ("strong",)
    parts: tuple[str, ...] = ("bracket",)
    board_views: int = 24
    wrist_height_m: float = 0.30  # tool above the grasp height for wrist photos (seed 000 §4.3.1)
    seed: int = 0

    def __post_init__(self) -> None:
        for light in self.lights:
            if light not in LIGHT_PRESETS:
                raise UnknownNameError("light preset", light, LIGHT_PRESETS)


def shoot_photos(out_dir: Path, cfg: PhotoSessionConfig, cell_cfg: SimCellConfig | None = None,
                 progress: Callable[[str], None] = lambda _msg: None) -> dict:
    """Shoot every photo of the session into ``out_dir``; returns the manifest."""
    out_dir = Path(out_dir)
    base = cell_cfg or SimCellConfig()
    files: dict[str, list[str]] = {"backgrounds": [], "parts": [], "calibration": []}
    for light in cfg.lights:
        progress(f"backgrounds under {light} light")
        cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light=light, seed=cfg.seed,
                                           contamination=False))
        files["backgrounds"] += _shoot_scene(cell, out_dir / "backgrounds", "{camera}/" + f"{light}.png", cfg)
        for part in cfg.parts:
            progress(f"part {part} under {light} light")
            cell = SimCell(dataclasses.replace(base, n_parts=1, parts=(part,), light=light, seed=cfg.seed,
                                               contamination=False))
            cell.place_part(1, cell.config.bin.center_xy_m)
            name = cell.part_types[cell.part_kind[1]].name
            files["parts"] += _shoot_scene(cell, out_dir / "parts" / name, "{camera}_" + f"{light}.png", cfg)
    progress("calibration board views")
    cell = SimCell(dataclasses.replace(base, n_parts=0, parts=cfg.parts[:1], light="strong", seed=cfg.seed))
    files["calibration"] = _shoot_overhead_board(cell, out_dir, cfg) + _shoot_wrist_board(cell, out_dir, cfg)
    write_json_atomic(out_dir / "sim_truth.json", _truth(cell))
    manifest = _manifest(cell, cfg, {k: [str(Path(p).relative_to(out_dir)) for p in v] for k, v in files.items()})
    write_json_atomic(out_dir / "manifest.json", manifest)
    return manifest


def _wrist_photo_pose(cell: SimCell, cfg: PhotoSessionConfig) -> np.ndarray:
    grasp_z = cell.config.bin.floor_thickness_m
    return make_T(R_TOOL_DOWN, np.r_[cell.config.bin.center_xy_m, grasp_z + cfg.wrist_height_m])


def _shoot_scene(cell: SimCell, folder: Path, pattern: str, cfg: PhotoSessionConfig) -> list[str]:
    """Overhead with the robot at home, then the wrist pair from the standard photo pose."""
    written = []
    cell.home()
    written.append(_save(folder / pattern.format(camera="overhead"), cell.capture("overhead").rgb))
    cell.move_tool(_wrist_photo_pose(cell, cfg))
    for cam in BACKGROUND_CAMERAS[1:]:
        written.append(_save(folder / pattern.format(camera=cam), cell.capture(cam).rgb))
    cell.home()
    return written


def _shoot_overhead_board(cell: SimCell, out_dir: Path, cfg: PhotoSessionConfig) -> list[str]:
    rng = np.random.default_rng(cfg.seed)
    b = cell.config.bin
    written = []
    cell.home()
    for _ in range(4 * cfg.board_views):
        if len(written) >= cfg.board_views:
            break
        tilt_axis = np.r_[rng.normal(size=2), 0.0]
        R = rotation_about_axis(tilt_axis, rng.uniform(0.15, 0.8)) @ rotation_about_axis(
            np.array([0.0, 0.0, 1.0]), rng.uniform(-np.pi, np.pi))
        p = np.array([b.center_xy_m[0] + rng.uniform(-0.24, 0.24), b.center_xy_m[1] + rng.uniform(-0.17, 0.17),
                      rng.uniform(0.05, 0.45)])
        cell.show_board(make_T(R, p))
        rgb = cell.capture("overhead").rgb
        if cell.board_unobstructed("overhead") and board_visible(rgb, cell_board()):  # shots a user keeps
            written.append(_save(out_dir / "calibration" / "overhead" / f"view_{len(written):02d}.png", rgb))
    cell.show_board(None)
    return written


def _shoot_wrist_board(cell: SimCell, out_dir: Path, cfg: PhotoSessionConfig) -> list[str]:
    """Board flat on the bin floor; the tool looks at it from varied tilts and heights."""
    rng = np.random.default_rng(cfg.seed + 1)
    b = cell.config.bin
    board_xy = np.asarray(b.center_xy_m)
    cell.show_board(make_T(np.eye(3), np.r_[board_xy, b.floor_thickness_m + BOARD_THICKNESS_M]))
    folder = out_dir / "calibration" / "wrist"
    written, poses = [], []
    cell.home()
    for _ in range(10 * cfg.board_views):
        if len(poses) >= cfg.board_views:
            break
        # Hand-eye calibration needs rotations about different axes: tilt up to 40°
        # in any direction and turn the tool about its axis by up to ±70°.
        height = rng.uniform(0.22, 0.42)
        tilt = rotation_about_axis(np.r_[rng.normal(size=2), 0.0], rng.uniform(0.2, 0.85))
        yaw = rotation_about_axis(np.array([0.0, 0.0, 1.0]), rng.uniform(-1.2, 1.2))
        R = tilt @ R_TOOL_DOWN @ yaw
        # Look past the suction rod, which hides the middle of both stereo images:
        # aim beside the board so that it lies off the tool's y = 0 line.
        side = R[:, 1] * rng.choice([-1.0, 1.0]) * rng.uniform(0.06, 0.14)
        target = np.r_[board_xy, b.floor_thickness_m] + side
        p = target - R[:, 2] * height  # look at the aim point from `height` along the tool axis
        T = cell.reachable_tool_pose(make_T(R, p), yaw_search=False)
        if T is None:
            continue
        try:
            cell.move_tool(T, 0.6)
        except CellError:  # no joint path from the last view: start the next one from home
            cell.home()
            continue
        if not all(cell.board_unobstructed(c) for c in ("wrist_left", "wrist_right")):
            continue  # the suction rod hides part of the board: a user would not keep this shot
        images = {cam: cell.capture(cam).rgb for cam in WRIST_CAMERAS}
        if not all(board_visible(images[c], cell_board()) for c in ("wrist_left", "wrist_right")):
            continue
        i = len(poses)
        poses.append(cell.tool_pose().tolist())
        for cam, rgb in images.items():
            written.append(_save(folder / f"view_{i:02d}_{cam}.png", rgb))
    write_json_atomic(folder / "tool_poses.json", {"T_base_tool": poses})
    cell.home()
    cell.show_board(None)
    return written


def cell_board() -> BoardSpec:
    return BoardSpec()


def board_visible(rgb: np.ndarray, board: BoardSpec) -> bool:
    """Whether OpenCV finds every inner corner of the board in the image."""
    import cv2

    found, _ = cv2.findChessboardCornersSB(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), (board.cols, board.rows))
    return bool(found)


def _truth(cell: SimCell) -> dict:
    truth = {"cameras": {n: s.intrinsics.to_dict() for n, s in cell.setups.items()}}
    truth["T_tool_camera"] = {cam: cell.T_tool_camera(cam).tolist() for cam in WRIST_CAMERAS}
    left, right = (np.asarray(truth["T_tool_camera"][c])[:3, 3] for c in ("wrist_left", "wrist_right"))
    truth["stereo_baseline_m"] = float(np.linalg.norm(right - left))
    return truth


def _manifest(cell: SimCell, cfg: PhotoSessionConfig, files: dict[str, list[str]]) -> dict:
    b = cell.config.bin
    board = cell_board()
    return {
        "source": "binpick sim",
        "session": dataclasses.asdict(cfg),
        "cell": cell.config.to_dict(),
        "board": {"cols": board.cols, "rows": board.rows, "square_m": board.square_m},
        "plane_distance_m": {  # camera to the bin floor along the optical axis, for metric sizes
            "overhead": 1.0,
            **{c: cfg.wrist_height_m + cell.tool.lip_offset_m - cell.tool.camera_offset_m for c in WRIST_CAMERAS},
        },
        "bin_floor_z_m": b.floor_thickness_m,
        "image_size": {n: [s.intrinsics.width, s.intrinsics.height] for n, s in cell.setups.items()},
        "files": files,
    }


def _save(path: Path, rgb: np.ndarray) -> str:
    write_png_atomic(path, rgb)
    return str(path)
