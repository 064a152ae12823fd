"""One shot of a photo session: the wrist pair's photo pose, a scene from every background camera, a PNG.

The overhead camera shoots with the robot at home (out of its view); the wrist
pair from :func:`wrist_photo_pose`, the tool pointing straight down
``wrist_height_m`` above the grasp height (the bin floor) over the bin centre, or
offset from it. Frames: base (= world) frame, metres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from binpick.atomic_io import write_png_atomic
from binpick.cell.sim.cell import SimCell
from binpick.cell.sim.photo_config import PhotoSessionConfig
from binpick.geometry.transforms import R_TOOL_DOWN, make_T

__all__ = ["BACKGROUND_CAMERAS", "WRIST_CAMERAS", "save_png", "shoot_scene", "wrist_photo_pose"]

WRIST_CAMERAS = ("wrist_left", "wrist_right", "wrist_center")
BACKGROUND_CAMERAS = ("overhead", "wrist_left", "wrist_right")


def wrist_photo_pose(cell: SimCell, cfg: PhotoSessionConfig, offset_xy_m: np.ndarray | None = None) -> np.ndarray:
    """``(4, 4)`` tool pose for the wrist photos: straight down, ``cfg.wrist_height_m`` above the bin floor,
    over the bin centre plus ``offset_xy_m`` (metres)."""
    grasp_z = cell.config.bin.floor_thickness_m
    xy = np.asarray(cell.config.bin.center_xy_m) + (0.0 if offset_xy_m is None else offset_xy_m)
    return make_T(R_TOOL_DOWN, np.r_[xy, grasp_z + cfg.wrist_height_m])


def shoot_scene(cell: SimCell, folder: Path, pattern: str, cfg: PhotoSessionConfig) -> list[str]:
    """Overhead with the robot at home, then the wrist pair from the standard photo pose."""
    written = []
    cell.home()
    written.append(save_png(folder / pattern.format(camera="overhead"), cell.capture("overhead").rgb))
    cell.move_tool(wrist_photo_pose(cell, cfg))
    for cam in BACKGROUND_CAMERAS[1:]:
        written.append(save_png(folder / pattern.format(camera=cam), cell.capture(cam).rgb))
    cell.home()
    return written


def save_png(path: Path, rgb: np.ndarray) -> str:
    """Write ``rgb`` (H, W, 3) uint8 to ``path`` atomically; returns the path as text."""
    write_png_atomic(path, rgb)
    return str(path)
