"""Seed 003 §III-C in the cell: the rectangle views that calibrate the colour → depth pixel map (eq 1).

The paper holds a rectangle with its sides parallel to the image borders and
measures it ten times in the colour and the depth frame. Here the rectangle is
the calibration board's white backing plate, which the stager holds facing the
camera over the empty bin (:meth:`~binpick.collect.stager.Stager.show_board`):
its outline is a colour edge (white plate over the dark bin) and a depth step.
Each view places it elsewhere, at another distance
(:func:`~binpick.calibration.color_depth.target_poses`), and finds its four
corners in both images; :func:`calibrate_color_depth` fits eq (1) to all of
them. The finding is :mod:`binpick.calibration.color_depth_rectangle`'s.

Frames and units: base frame, metres; colour pixels undistorted, depth pixels
as delivered.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from binpick.calibration.color_depth import RectangleView, target_poses
from binpick.calibration.color_depth_rectangle import (
    find_rectangle_color,
    find_rectangle_depth,
)
from binpick.calibration.color_depth_storage import ColorDepthCalibration
from binpick.cell.interface import Cell, depth_intrinsics
from binpick.collect.stager import Stager
from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.color_depth_map import fit_color_depth_map

__all__ = ["RectangleViews", "calibrate_color_depth", "rectangle_views"]


@dataclass(frozen=True, eq=False)
class RectangleViews:
    """The measurements of one camera: each view's corners, and the models they are pixels of.

    Attributes:
        views: one :class:`RectangleView` per placement.
        color_intrinsics: the colour camera model the colour corners were undistorted with.
        depth_intrinsics: the depth sensor's pinhole (its own pixels).
    """

    views: tuple[RectangleView, ...]
    color_intrinsics: CameraIntrinsics
    depth_intrinsics: CameraIntrinsics


def rectangle_views(cell: Cell, stager: Stager, camera: str = "overhead", n_measurements: int = 10,
                    color_intrinsics: CameraIntrinsics | None = None, seed: int = 0,
                    size_m: tuple[float, float] | None = None, tilt_deg: float = 0.0,
                    light: str = "strong") -> RectangleViews:
    """Show the plate at ``n_measurements`` placements over an empty bin and find its corners in both images.

    The stager first stages an empty bin (``seed``, ``light``; the arm home, out of the view), then holds the
    board's backing plate (``size_m``; None: :attr:`~binpick.collect.stager.Stager.board_size_m`) facing
    ``camera``, sides along the image axes (or ``tilt_deg`` off them), at distances and offsets drawn with
    ``seed`` (:func:`~binpick.calibration.color_depth.target_poses`). The board is put away at the end.

    Raises:
        ConfigError: ``camera`` has no depth, or no separate depth sensor (its depth is registered to the
            colour pixels and needs no map); ``n_measurements`` < 2; a light the stager lacks.
        CalibrationError: the plate is not found in an image, or does not fit in front of the bin.
    """
    if n_measurements < 2:
        raise ConfigError(f"n_measurements must be >= 2, got {n_measurements}")
    if light not in stager.light_presets:
        raise ConfigError(f"light {light!r} is not one of the stager's light presets {list(stager.light_presets)}")
    size_m = tuple(stager.board_size_m) if size_m is None else size_m
    stager.new_bin(seed, 0, light)
    stager.show_board(None)
    frame = cell.capture(camera)
    if frame.depth_m is None:
        raise ConfigError(f"camera {camera!r} gives no depth: the colour-depth map is of an RGB-D camera "
                          f"(set has_depth of camera {camera!r} in the cell's cameras)",
                          setting=(f"cameras.{camera}.has_depth", "true"))
    depth_intr = depth_intrinsics(frame)
    if depth_intr is frame.intrinsics:
        raise ConfigError(f"camera {camera!r} has no separate depth sensor: its depth is registered to the colour "
                          f"pixels and needs no map; give it one with depth_size_px of camera {camera!r} in the "
                          "cell's cameras (e.g. 512,424)", setting=(f"cameras.{camera}.depth_size_px", "512,424"))
    color = color_intrinsics or frame.intrinsics
    valid = frame.depth_m[np.isfinite(frame.depth_m) & (frame.depth_m > 0)]
    background = float(np.percentile(valid, 5)) if valid.size else 10.0
    poses = target_poses(frame.T_base_camera, color.without_distortion(), depth_intr, size_m, background,
                         n_measurements, np.random.default_rng(seed), tilt_deg)
    views = []
    try:
        for T_base_target, d in poses:
            stager.show_board(T_base_target)
            f = cell.capture(camera)
            views.append(RectangleView(find_rectangle_color(f.rgb, color),
                                       find_rectangle_depth(f.depth_m, d - 0.05, max(d + 0.03, 0.5 * (d + background))),
                                       d))
    finally:
        stager.show_board(None)
    return RectangleViews(tuple(views), color, depth_intr)


def calibrate_color_depth(cell: Cell, stager: Stager, camera: str = "overhead", n_measurements: int = 10,
                          method: Literal["paper", "lstsq"] = "paper",
                          color_intrinsics: CameraIntrinsics | None = None, seed: int = 0,
                          size_m: tuple[float, float] | None = None, tilt_deg: float = 0.0,
                          light: str = "strong") -> ColorDepthCalibration:
    """Eq (1) of ``camera`` measured the paper's way: :func:`rectangle_views`, then
    :func:`~binpick.geometry.color_depth_map.fit_color_depth_map` of all their corners.

    Args:
        cell, stager: the cell and what holds the plate in front of its camera.
        camera: an RGB-D camera with a separate depth sensor.
        n_measurements: placements (the paper measures 10 times).
        method: ``"paper"`` or ``"lstsq"``.
        color_intrinsics: the colour camera model to undistort with (e.g. a camera calibration's result);
            None: the frame's.
        seed: the empty bin and the placements.
        size_m: the plate's outline, metres; None: the stager's board.
        tilt_deg: 0 keeps the sides parallel to the image borders, as the paper does; a small turn
            (e.g. 1.5°) makes each side cross many pixel rows, which locates it to a fraction of a pixel
            in the blocky depth image too (the slanted-edge trick).
        light: the light of the empty bin (one of the stager's presets).
    """
    measured = rectangle_views(cell, stager, camera, n_measurements, color_intrinsics, seed, size_m, tilt_deg, light)
    views = measured.views
    uv_c = np.concatenate([v.uv_color_px for v in views])
    uv_d = np.concatenate([v.uv_depth_px for v in views])
    cmap = fit_color_depth_map(uv_c, uv_d, method=method)
    res = np.linalg.norm(cmap.apply(uv_c) - uv_d, axis=1)
    depth_intr = measured.depth_intrinsics
    return ColorDepthCalibration(camera, cmap, measured.color_intrinsics, (depth_intr.width, depth_intr.height),
                                 method, float(np.sqrt(np.mean(res ** 2))), float(res.max()), uv_c, uv_d,
                                 np.array([v.side_scales for v in views]))
