"""XYZ image of a depth camera and a robust 3D point at a pixel (paper 6.1).

Camera frame: OpenCV, x right, y down, z forward, metres. Depth is *planar* (the z
coordinate of the point, as Azure Kinect / RealSense depth images give), not the
distance along the ray. Pixels ``(u, v) = (column, row)``, centres at integers.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from binpick.errors import ConfigError, ImageError
from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays

__all__ = ["point_at", "xyz_image"]

_MIN_VALID = 5
_GROWTH = (1, 2, 4)  # window radius factors tried in turn


@lru_cache(maxsize=2)
def _ray_grid(intr: CameraIntrinsics) -> np.ndarray:
    """``(H, W, 3)`` read-only undistorted rays ``(x, y, 1)`` of every pixel."""
    v, u = np.mgrid[0:intr.height, 0:intr.width]
    rays = pixels_to_rays(np.column_stack([u.ravel(), v.ravel()]).astype(np.float64), intr)
    rays = rays.reshape(intr.height, intr.width, 3)
    rays.setflags(write=False)
    return rays


def xyz_image(depth_m: np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    """Camera-frame point of every pixel.

    Args:
        depth_m: ``(H, W)`` planar depth in metres (convert a uint16 millimetre image
            first); 0, negative or non-finite = no measurement.
        intr: intrinsics of the depth image (``height`` x ``width`` = ``H`` x ``W``);
            its distortion is removed from each pixel's ray.

    Returns:
        ``(H, W, 3)`` float32 ``(X, Y, Z)`` metres in the camera frame; NaN where
        there is no measurement.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.shape != (intr.height, intr.width):
        raise ImageError(f"depth image is {depth.shape}, but the intrinsics are for "
                         f"{(intr.height, intr.width)} (H, W): use the depth camera's own intrinsics")
    valid = np.isfinite(depth) & (depth > 0)
    xyz = _ray_grid(intr) * np.where(valid, depth, np.nan)[..., None]
    return xyz.astype(np.float32)


def point_at(xyz: np.ndarray, uv: tuple[float, float], radius_px: int = 3) -> np.ndarray | None:
    """Robust 3D point at a pixel of an XYZ image: per-axis median of a window.

    The window is ``(2r + 1)²`` pixels around the nearest pixel to ``uv``, clipped to
    the image; while it holds fewer than 5 valid (finite) points, ``r`` grows to
    ``2 radius_px`` and then ``4 radius_px`` (holes in the depth).

    Args:
        xyz: ``(H, W, 3)`` points (:func:`xyz_image`), NaN = invalid.
        uv: ``(u, v)`` pixel.
        radius_px: initial window radius in pixels, >= 1.

    Returns:
        ``(3,)`` float64 point in the frame and units of ``xyz``, or None when even
        the largest window has no valid point.
    """
    xyz = np.asarray(xyz)
    if xyz.ndim != 3 or xyz.shape[2] != 3:
        raise ImageError(f"xyz must be an (H, W, 3) point image, got {xyz.shape}")
    if isinstance(radius_px, bool) or int(radius_px) != radius_px or radius_px < 1:
        raise ConfigError(f"radius_px must be an integer >= 1 pixels, got {radius_px!r}")
    h, w = xyz.shape[:2]
    u, v = round(float(uv[0])), round(float(uv[1]))
    if not (0 <= u < w and 0 <= v < h):
        raise ImageError(f"pixel {tuple(uv)} lies outside the {w} x {h} (W x H) XYZ image")
    pts = np.zeros((0, 3))
    for f in _GROWTH:
        r = int(radius_px) * f
        win = xyz[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1].reshape(-1, 3).astype(np.float64)
        pts = win[np.all(np.isfinite(win), axis=1)]
        if len(pts) >= _MIN_VALID:
            break
    return np.median(pts, axis=0) if len(pts) else None


def surface_normal(points: np.ndarray, towards: np.ndarray | None = None) -> np.ndarray | None:
    """Unit normal of the least-squares plane through ``(N, 3)`` points (NaN rows ignored), or None
    for fewer than 6 points or points on a line. It is flipped to point towards ``towards`` (a
    direction in the points' frame, e.g. ``(0, 0, -1)``: towards the camera in a camera frame)."""
    pts = np.asarray(points, float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 6:
        return None
    _, sv, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
    if sv[1] < 1e-9:
        return None
    n = vt[2] / np.linalg.norm(vt[2])
    if towards is not None and float(n @ np.asarray(towards, float)) < 0:
        n = -n
    return n


def normal_image(xyz: np.ndarray, step_px: int = 2) -> np.ndarray:
    """``(H, W, 3)`` unit surface normals of an XYZ image (camera frame), pointing towards the camera.

    From the cross product of central differences ``step_px`` pixels apart along v and u;
    NaN where a neighbour has no depth or at the image edge.
    """
    if xyz.ndim != 3 or xyz.shape[2] != 3:
        raise ImageError(f"expected an (H, W, 3) XYZ image, got shape {xyz.shape}")
    s = int(step_px)
    if s < 1:
        raise ConfigError(f"step_px must be >= 1, got {step_px}")
    du = np.full_like(xyz, np.nan)
    dv = np.full_like(xyz, np.nan)
    du[:, s:-s] = xyz[:, 2 * s:] - xyz[:, :-2 * s]
    dv[s:-s] = xyz[2 * s:] - xyz[:-2 * s]
    n = np.cross(dv, du)  # x right × y down would point away from the camera; dv × du points to it
    norm = np.linalg.norm(n, axis=2, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / norm
    flip = n[..., 2] > 0
    n[flip] = -n[flip]
    return n.astype(np.float32)


def smooth_xyz(xyz: np.ndarray, sigma_px: float) -> np.ndarray:
    """``(H, W, 3)`` XYZ image Gaussian-smoothed over its valid pixels (normalised convolution: holes
    neither spread NaN nor pull points towards zero); holes stay NaN. ``sigma_px <= 0``: unchanged."""
    if sigma_px <= 0:
        return xyz
    import cv2

    valid = np.isfinite(xyz).all(axis=2)
    w = cv2.GaussianBlur(valid.astype(np.float32), (0, 0), sigma_px)
    out = np.full_like(xyz, np.nan)
    filled = np.where(valid[..., None], xyz, 0.0).astype(np.float32)
    for k in range(3):
        s = cv2.GaussianBlur(filled[..., k], (0, 0), sigma_px)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[..., k] = np.where(valid, s / w, np.nan)
    return out
