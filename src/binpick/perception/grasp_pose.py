"""Seed 003 §III-C: a grasp pixel of the colour image → a 3-D point in the robot's base frame.

1. Eq (1): the colour pixel's place in the depth image. A Kinect's depth frame
   has a lower resolution than its colour frame; the two are related by
   ``x_d = l_x · x_c + b_x`` (:class:`~binpick.geometry.color_depth_map.ColorDepthMap`),
   valid for undistorted colour pixels. Without a calibrated map, a frame whose
   depth comes from its own sensor (``frame.meta["depth_intrinsics"]``) uses the
   exact map of the two pinhole models; a frame whose depth is registered to its
   colour pixels needs none.
2. The depth there: the median of the valid readings in a small window (a single
   depth pixel on a part's edge may read the floor, or nothing).
3. Eq (2)–(3): back-projection along the colour pixel's ray with that planar depth
   (both sensors share the camera frame).
4. Eq (4) is a special case (a camera frame translated along two axes from the
   robot's) of the general ``T_base_camera`` the frame carries.
"""

from __future__ import annotations

import numpy as np

from binpick.cell.interface import Frame, depth_intrinsics
from binpick.geometry.camera import backproject, undistort_pixels
from binpick.geometry.color_depth_map import (
    ColorDepthMap,
    color_depth_map_from_intrinsics,
)
from binpick.geometry.transforms import transform_points

__all__ = ["depth_at", "frame_color_depth_map", "surface_point"]


def frame_color_depth_map(frame: Frame) -> ColorDepthMap | None:
    """The exact eq (1) map of a frame with a separate depth sensor (None when depth is registered to
    the colour pixels): from the undistorted colour model and the depth sensor's model."""
    depth_intr = depth_intrinsics(frame)
    if depth_intr is frame.intrinsics:
        return None
    return color_depth_map_from_intrinsics(frame.intrinsics.without_distortion(), depth_intr)


def depth_at(frame: Frame, uv_px: np.ndarray, cmap: ColorDepthMap | None = None, window_px: int = 2) -> float | None:
    """Planar depth (m) seen at colour pixel ``uv_px``: the median of the valid readings (> 0, finite)
    within ``window_px`` of the depth pixel it maps to (eq 1); None when there are none.

    ``cmap``: a calibrated map (``binpick.calibration``); None takes :func:`frame_color_depth_map`.
    """
    if frame.depth_m is None:
        raise ValueError(f"camera {frame.camera!r} gives no depth: a grasp needs an RGB-D camera")
    uv = np.asarray(uv_px, float).reshape(1, 2)
    m = cmap if cmap is not None else frame_color_depth_map(frame)
    if m is not None:
        uv = m.apply(undistort_pixels(uv, frame.intrinsics))
    H, W = frame.depth_m.shape
    u, v = (int(round(c)) for c in uv[0])
    win = frame.depth_m[max(v - window_px, 0):min(v + window_px + 1, H), max(u - window_px, 0):min(u + window_px + 1, W)]
    valid = win[np.isfinite(win) & (win > 0)]
    return float(np.median(valid)) if valid.size else None


def surface_point(frame: Frame, uv_px: np.ndarray, cmap: ColorDepthMap | None = None,
                  window_px: int = 2) -> np.ndarray | None:
    """``(3,)`` base-frame point (m) the colour pixel ``uv_px`` sees (eq 1–4), None without depth there."""
    z = depth_at(frame, uv_px, cmap, window_px)
    if z is None:
        return None
    p_cam = backproject(np.asarray(uv_px, float).reshape(1, 2), np.array([z]), frame.intrinsics)
    return transform_points(frame.T_base_camera, p_cam)[0]
