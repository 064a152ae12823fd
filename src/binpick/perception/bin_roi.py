"""The bin's region of interest in a fixed overhead image (seed 002 §3.1: crop to the bin, pad to ×32)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from binpick.errors import ConfigError
from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import invert_T, transform_points

__all__ = ["Roi", "bin_roi_px", "crop_padded"]


@dataclass(frozen=True)
class Roi:
    """A pixel rectangle ``x, y, w, h`` of the full image; it may reach past the image (padded with zeros)."""

    x: int
    y: int
    w: int
    h: int

    def to_crop(self, uv_px: np.ndarray) -> np.ndarray:
        """Full-image pixels ``(..., 2)`` → crop pixels."""
        return np.asarray(uv_px, float) - (self.x, self.y)

    def to_full(self, uv_px: np.ndarray) -> np.ndarray:
        """Crop pixels ``(..., 2)`` → full-image pixels."""
        return np.asarray(uv_px, float) + (self.x, self.y)


def bin_roi_px(intr: CameraIntrinsics, T_base_camera: np.ndarray, center_xy_m: tuple[float, float],
               inner_size_m: tuple[float, float], floor_z_m: float, rim_z_m: float, multiple: int = 32,
               margin_px: int = 4) -> Roi:
    """The smallest rectangle, a multiple of ``multiple`` px each way, holding the bin's inside.

    The inner floor and rim corners (base frame, metres) are projected through the
    camera (distortion included); the rectangle is centred on their bounding box.
    """
    if multiple < 1:
        raise ConfigError(f"multiple must be >= 1, got {multiple}")
    cx, cy = center_xy_m
    hx, hy = inner_size_m[0] / 2, inner_size_m[1] / 2
    corners = np.array([[cx + sx * hx, cy + sy * hy, z] for sx in (-1, 1) for sy in (-1, 1)
                        for z in (floor_z_m, rim_z_m)])
    P_cam = transform_points(invert_T(T_base_camera), corners)
    if np.any(P_cam[:, 2] <= 0):
        raise ConfigError("the bin is behind the camera: check the camera pose (hand-eye calibration)")
    uv = project_points(P_cam, intr)
    lo, hi = uv.min(axis=0) - margin_px, uv.max(axis=0) + margin_px
    w = int(np.ceil((hi[0] - lo[0]) / multiple)) * multiple
    h = int(np.ceil((hi[1] - lo[1]) / multiple)) * multiple
    mid = (lo + hi) / 2
    return Roi(int(round(mid[0] - w / 2)), int(round(mid[1] - h / 2)), w, h)


def crop_padded(image: np.ndarray, roi: Roi) -> np.ndarray:
    """``image[roi]`` with zeros where the rectangle leaves the image. Shape ``(roi.h, roi.w, …)``."""
    out = np.zeros((roi.h, roi.w, *image.shape[2:]), dtype=image.dtype)
    H, W = image.shape[:2]
    x0, y0, x1, y1 = max(roi.x, 0), max(roi.y, 0), min(roi.x + roi.w, W), min(roi.y + roi.h, H)
    if x1 > x0 and y1 > y0:
        out[y0 - roi.y:y1 - roi.y, x0 - roi.x:x1 - roi.x] = image[y0:y1, x0:x1]
    return out
