"""A photo session's calibration views: the board in front of the overhead camera, and under the wrist cameras.

Overhead: the board moved and tilted in front of the fixed camera, kept when
every inner corner is in view, unhidden and found by OpenCV (the shots a user
keeps). Wrist: the board flat on the bin floor, the tool looking at it from
varied tilts, turns and heights (stereo and hand-eye), with the tool poses.
:func:`calibration_truth` is what those calibrations should recover (a real user
has no such file). Frames: base (= world) frame, metres; ``(4, 4)`` poses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from binpick.atomic_io import write_json_atomic
from binpick.cell.sim.board import BoardSpec
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.photo_config import PhotoSessionConfig
from binpick.cell.sim.photo_shots import WRIST_CAMERAS, save_png
from binpick.errors import CellError
from binpick.geometry.transforms import R_TOOL_DOWN, make_T, rotation_about_axis

__all__ = ["BOARD_THICKNESS_M", "T_TOOL_BOARD", "board_visible", "calibration_truth", "cell_board",
           "shoot_overhead_board", "shoot_tool_board", "shoot_wrist_board"]

BOARD_THICKNESS_M = 0.0052  # the backing plate's back face rests on the floor

#: Where the board sits on the tool for eye-to-hand calibration: on an L-bracket 0.2 m out along the tool's
#: x axis, 2 cm behind the cup's plane, its printed face against the tool's +z (up, when the tool points down),
#: so that the arm does not hide it from the overhead camera. Unknown to the solver (it solves T_tool_board).
T_TOOL_BOARD = make_T(rotation_about_axis(np.array([1.0, 0.0, 0.0]), np.pi), np.array([0.20, 0.0, -0.02]))


def shoot_overhead_board(cell: SimCell, out_dir: Path, cfg: PhotoSessionConfig) -> list[str]:
    rng = np.random.default_rng(cfg.seed)
    b = cell.config.bin
    written = []
    cell.home()
    for _ in range(10 * cfg.board_views):  # only one pose in three or four keeps the whole board in view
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
            written.append(save_png(out_dir / "calibration" / "overhead" / f"view_{len(written):02d}.png", rgb))
    cell.show_board(None)
    return written


def shoot_wrist_board(cell: SimCell, out_dir: Path, cfg: PhotoSessionConfig) -> list[str]:
    """Board flat on the bin floor; the tool looks at it from varied tilts and heights."""
    rng = np.random.default_rng(cfg.seed + 1)
    b = cell.config.bin
    board_xy = np.asarray(b.center_xy_m)
    cell.show_board(make_T(np.eye(3), np.r_[board_xy, b.floor_thickness_m + BOARD_THICKNESS_M]))
    folder = out_dir / "calibration" / "wrist"
    written, poses = [], []
    cell.home()
    # The board must lie on the off-axis camera's side of the rod (tool y): seen from
    # the other side, the rod stands between that camera and the board.
    y_off = float(np.mean([cell.T_tool_camera(c)[1, 3] for c in WRIST_CAMERAS]))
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
        # aim beside the board so that it lies off the tool's y = 0 line, at tool
        # y = -sign·offset, on the side of the cameras' mean y offset.
        sign = -np.sign(y_off) if abs(y_off) > 1e-6 else rng.choice([-1.0, 1.0])
        side = R[:, 1] * sign * rng.uniform(0.06, 0.14)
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
        # Every wrist camera's photo of the view is used (stereo, hand-eye of each camera):
        # keep the view only when the whole board is clear in all of them.
        if not all(cell.board_unobstructed(c) for c in WRIST_CAMERAS):
            continue  # the suction rod hides part of the board: a user would not keep this shot
        images = {cam: cell.capture(cam).rgb for cam in WRIST_CAMERAS}
        if not all(board_visible(images[c], cell_board()) for c in WRIST_CAMERAS):
            continue
        i = len(poses)
        poses.append(cell.tool_pose().tolist())
        for cam, rgb in images.items():
            written.append(save_png(folder / f"view_{i:02d}_{cam}.png", rgb))
    write_json_atomic(folder / "tool_poses.json", {"T_base_tool": poses})
    cell.home()
    cell.show_board(None)
    return written


def shoot_tool_board(cell: SimCell, out_dir: Path, cfg: PhotoSessionConfig) -> list[str]:
    """Eye-to-hand views: the board held by the tool (:data:`T_TOOL_BOARD`) over the bin, seen by the fixed
    overhead camera from varied tool tilts, turns and heights; ``calibration/tool_board/view_NN.png`` and
    ``tool_poses.json`` (``T_base_tool`` per kept view, as the robot reports it)."""
    rng = np.random.default_rng(cfg.seed + 2)
    b = cell.config.bin
    folder = out_dir / "calibration" / "tool_board"
    written, poses = [], []
    cell.home()
    for _ in range(12 * cfg.board_views):
        if len(poses) >= cfg.board_views:
            break
        tilt = rotation_about_axis(np.r_[rng.normal(size=2), 0.0], rng.uniform(0.15, 0.6))
        yaw = rotation_about_axis(np.array([0.0, 0.0, 1.0]), rng.uniform(-np.pi, np.pi))
        R = tilt @ R_TOOL_DOWN @ yaw
        board_at = np.array([b.center_xy_m[0] + rng.uniform(-0.15, 0.15), b.center_xy_m[1] + rng.uniform(-0.1, 0.1),
                             rng.uniform(0.18, 0.45)])
        T_want = make_T(R, board_at - R @ T_TOOL_BOARD[:3, 3])
        T = cell.reachable_tool_pose(T_want, yaw_search=False)
        if T is None:
            continue
        try:
            cell.move_tool(T, 0.6)
        except CellError:
            cell.home()
            continue
        T_base_tool = cell.tool_pose()
        cell.show_board(T_base_tool @ T_TOOL_BOARD)
        if not cell.board_unobstructed("overhead"):
            continue
        rgb = cell.capture("overhead").rgb
        if not board_visible(rgb, cell_board()):
            continue
        written.append(save_png(folder / f"view_{len(poses):02d}.png", rgb))
        poses.append(T_base_tool.tolist())
    write_json_atomic(folder / "tool_poses.json", {"T_base_tool": poses})
    cell.show_board(None)
    cell.home()
    return written


def cell_board() -> BoardSpec:
    return BoardSpec()


def board_visible(rgb: np.ndarray, board: BoardSpec) -> bool:
    """Whether OpenCV finds every inner corner of the board in the image."""
    import cv2

    found, _ = cv2.findChessboardCornersSB(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), (board.cols, board.rows))
    return bool(found)


def calibration_truth(cell: SimCell) -> dict:
    """What calibration should recover: every camera's intrinsics, the wrist cameras' ``T_tool_camera`` and
    the stereo baseline (metres)."""
    truth = {"cameras": {n: s.intrinsics.to_dict() for n, s in cell.setups.items()}}
    truth["T_tool_camera"] = {cam: cell.T_tool_camera(cam).tolist() for cam in WRIST_CAMERAS}
    left, right = (np.asarray(truth["T_tool_camera"][c])[:3, 3] for c in ("wrist_left", "wrist_right"))
    truth["stereo_baseline_m"] = float(np.linalg.norm(right - left))
    return truth
