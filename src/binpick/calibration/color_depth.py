"""Seed 003 §III-C: the plate placements and measurements of the colour → depth pixel map (eq 1).

The paper holds a rectangle with its sides parallel to the image borders,
measures a side's length in the colour and in the depth frame ten times for the
scales ``l_x, l_y``, and takes the offsets ``b_x, b_y`` from ten corresponding
pixels (:func:`binpick.geometry.color_depth_map.fit_color_depth_map`,
``method="paper"``). Here the rectangle is the calibration board's white
backing plate, which a stager holds facing the camera in front of the bin
(:func:`binpick.collect.color_depth_views.calibrate_color_depth` runs the measurements): its outline is a colour edge (white plate over the
dark bin) and a depth step. Each measurement places it elsewhere, at another
distance (:func:`target_poses`), and finds its four corners in both images
(:mod:`binpick.calibration.color_depth_rectangle`: colour corners *undistorted*
with the colour intrinsics, since eq (1) is affine only between undistorted
pixels; depth corners as the depth image delivers them).

The sides stay parallel to the image axes (the paper's condition; the finder
allows :data:`~binpick.calibration.color_depth_rectangle.MAX_TILT_DEG`): the
paper's ``l_x, l_y`` are length ratios along the axes. The four corners of
every measurement are the correspondences of the fit; ``tilt_deg`` (off by
default) turns the plate slightly, which locates its sides far better in the
coarse depth image. The result, a
:class:`~binpick.calibration.color_depth_storage.ColorDepthCalibration`, is
saved as JSON for a recipe to load (:mod:`binpick.calibration.color_depth_storage`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from binpick.calibration.color_depth_rectangle import MAX_TILT_DEG
from binpick.errors import CalibrationError, ConfigError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import rotation_about_axis

__all__ = ["BORDER_PX", "FLIP", "RectangleView", "target_poses"]

#: Pixels kept between the rectangle and the image border in both images (room for the edge scans).
BORDER_PX = 8
FLIP = np.diag([1.0, -1.0, -1.0])  # target frame → camera frame of a target facing the camera: x, −y, −z


@dataclass(frozen=True)
class RectangleView:
    """One measurement: the rectangle's corners, top-left, top-right, bottom-right, bottom-left.

    Attributes:
        uv_color_px: ``(4, 2)`` undistorted colour pixels.
        uv_depth_px: ``(4, 2)`` depth pixels.
        distance_m: the plate's distance from the camera (its planar depth).
    """

    uv_color_px: np.ndarray
    uv_depth_px: np.ndarray
    distance_m: float

    @property
    def side_scales(self) -> tuple[float, float]:
        """The paper's measurement: depth over colour length of the horizontal, and of the vertical sides."""
        def lengths(q: np.ndarray) -> tuple[float, float]:
            w = (q[1, 0] - q[0, 0] + q[2, 0] - q[3, 0]) / 2
            h = (q[3, 1] - q[0, 1] + q[2, 1] - q[1, 1]) / 2
            return w, h
        (wc, hc), (wd, hd) = lengths(self.uv_color_px), lengths(self.uv_depth_px)
        return wd / wc, hd / hc


def _fits(corners_camera: np.ndarray, intr: CameraIntrinsics, distort: bool) -> bool:
    uv = project_points(corners_camera, intr, distort=distort)
    return bool(np.all(np.isfinite(uv)) and uv.min() >= BORDER_PX and np.all(uv[:, 0] <= intr.width - 1 - BORDER_PX)
                and np.all(uv[:, 1] <= intr.height - 1 - BORDER_PX))


def target_poses(T_world_camera: np.ndarray, color: CameraIntrinsics, depth: CameraIntrinsics,
                 size_m: tuple[float, float], background_m: float, n: int,
                 rng: np.random.Generator, tilt_deg: float = 0.0) -> list[tuple[np.ndarray, float]]:
    """``n`` placements ``(T_world_target, distance_m)`` of a ``size_m`` rectangle facing the camera with its
    sides along the image axes (target frame: z towards the camera, x along the image's u), wholly inside
    both images with :data:`BORDER_PX` to spare, at least 10 cm in front of the background, at distances
    spread evenly from where it just fits. ``tilt_deg`` turns each about the optical axis by that angle,
    either way (drawn)."""
    if not 0.0 <= tilt_deg <= MAX_TILT_DEG - 0.5:
        raise ConfigError(f"tilt_deg must be within 0..{MAX_TILT_DEG - 0.5}° (the sides stay near the image axes), "
                          f"got {tilt_deg}")
    T = np.asarray(T_world_camera, float)
    hw, hh = size_m[0] / 2, size_m[1] / 2
    flat = np.array([[-hw, -hh, 0.0], [hw, -hh, 0.0], [hw, hh, 0.0], [-hw, hh, 0.0]])

    def reach(K: CameraIntrinsics) -> float:  # metres of half-width per metre of distance, in the narrower axis
        return min((min(K.cx, K.width - 1 - K.cx) - BORDER_PX) / K.fx / hw,
                   (min(K.cy, K.height - 1 - K.cy) - BORDER_PX) / K.fy / hh)

    d_min = 1.08 / min(reach(color), reach(depth))
    d_max = min(1.6 * d_min, background_m - 0.1)
    if not d_max > d_min:
        raise CalibrationError(f"the {size_m[0]:.3f} x {size_m[1]:.3f} m calibration plate fits in both images only "
                               f"nearer than {d_min:.2f} m, but the background is {background_m:.2f} m away: no room "
                               "for a depth step")
    out = []
    for d in rng.permutation(np.linspace(d_min, d_max, n)):
        # the largest offsets that keep the plate in both (ideal) images; drawn, then checked with distortion
        room_x = min((min(K.cx, K.width - 1 - K.cx) - BORDER_PX) / K.fx for K in (color, depth)) * d - hw
        room_y = min((min(K.cy, K.height - 1 - K.cy) - BORDER_PX) / K.fy for K in (color, depth)) * d - hh
        turn = rotation_about_axis(np.array([0.0, 0.0, 1.0]), math.radians(tilt_deg) * rng.choice([-1.0, 1.0]))
        outline = flat @ turn.T
        p_cam = np.array([0.0, 0.0, d])  # the centred placement fits (d >= d_min)
        for shrink in np.linspace(1.0, 0.0, 21):
            trial = np.array([*(rng.uniform(-1.0, 1.0, 2) * shrink * np.maximum([room_x, room_y], 0.0)), d])
            if _fits(outline + trial, color, distort=True) and \
                    _fits(outline + trial, depth, distort=False):
                p_cam = trial
                break
        T_world_target = np.eye(4)
        T_world_target[:3, :3], T_world_target[:3, 3] = T[:3, :3] @ turn @ FLIP, T[:3, :3] @ p_cam + T[:3, 3]
        out.append((T_world_target, float(d)))
    return out


