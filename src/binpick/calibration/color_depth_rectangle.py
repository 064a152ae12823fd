"""A rectangle's four corners, in a colour image (a bright plate) and in a depth image (a depth step).

Seed 003 §III-C measures the colour → depth map with a rectangle; this finds it:

* colour: the bright plate (the brightest thing in view), its largest contour;
  sub-pixel edge crossings along the rows and columns of each side's middle;
  those points *undistorted* with the colour intrinsics, a line fitted to each
  side, the corners where the lines meet. Eq (1) is affine only between
  undistorted pixels (lens distortion bends the colour image's lines; the
  depth image is delivered undistorted), so the corners are undistorted pixels
  (:func:`binpick.geometry.camera.undistort_pixels`).
* depth: the pixels within a few centimetres of the plate's distance, their
  largest contour, then the same edge crossings and line fits.

The sides must stay near the image axes: within :data:`MAX_TILT_DEG` (the paper
keeps them parallel). Corners come in the order top-left, top-right,
bottom-right, bottom-left, as ``(u, v)`` pixels.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics, undistort_pixels

__all__ = ["MAX_TILT_DEG", "find_rectangle_color", "find_rectangle_depth"]

#: The sides of the rectangle may turn this far from the image axes (the paper keeps them parallel).
MAX_TILT_DEG = 2.0
_SCAN_OUT_PX = 4  # each edge scan starts this far outside the rectangle's bounding box
_INSIDE_PX = (2, 6)  # the level inside the rectangle: the median of these pixels past the rough crossing


def _largest_box(mask: np.ndarray, what: str) -> tuple[int, int, int, int]:
    """Inclusive ``(u0, v0, u1, v1)`` bounds of the largest blob of ``mask``, checked to be a rectangle."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise CalibrationError(f"no calibration rectangle in the {what} image")
    c = max(contours, key=cv2.contourArea)
    area = cv2.contourArea(c)
    (_, _), (rw, rh), _ = cv2.minAreaRect(c)
    if area < 400 or area < 0.9 * rw * rh:
        raise CalibrationError(f"the largest blob in the {what} image ({area:.0f} px) is not a rectangle: keep the "
                               "plate wholly in view, in front of an empty bin, and the robot out of the view")
    x, y, w, h = cv2.boundingRect(c)
    H, W = mask.shape
    if x < _SCAN_OUT_PX or y < _SCAN_OUT_PX or x + w > W - _SCAN_OUT_PX or y + h > H - _SCAN_OUT_PX:
        raise CalibrationError(f"the calibration rectangle touches the {what} image's border: it must lie wholly "
                               "inside both images")
    return x, y, x + w - 1, y + h - 1


def _first_at_or_above(p: np.ndarray, level: float) -> int | None:
    """The first index ``i >= 1`` with ``p[i] >= level``, the profile below it before; None when there is none."""
    above = np.nonzero(p >= level)[0]
    return None if len(above) == 0 or above[0] == 0 else int(above[0])


def _side_points(img: np.ndarray, box: tuple[int, int, int, int], side: str) -> np.ndarray:
    """``(N, 2)`` sub-pixel ``(u, v)`` points of one side where the rows (columns) cross it, scanned from
    outside: at the level halfway between the outside and the inside of each scan line."""
    u0, v0, u1, v1 = box
    H, W = img.shape
    # view the image so that the side is a "left" side, scanned along rows from low column to high
    if side == "left":
        view, c0, r0, r1 = img, u0, v0, v1
    elif side == "right":
        view, c0, r0, r1 = img[:, ::-1], W - 1 - u1, v0, v1
    elif side == "top":
        view, c0, r0, r1 = img.T, v0, u0, u1
    else:
        view, c0, r0, r1 = img.T[:, ::-1], H - 1 - v1, u0, u1
    k = max(3, int(0.12 * (r1 - r0)))  # keep away from the corners
    rows = np.arange(r0 + k, r1 - k + 1)
    slack = math.ceil(math.tan(math.radians(MAX_TILT_DEG)) * (r1 - r0)) + 2  # a tilted side's edge moves inwards
    start = c0 - _SCAN_OUT_PX
    prof = view[rows, start:min(c0 + slack + _INSIDE_PX[1] + 1, view.shape[1])].astype(np.float64)
    pts = []
    for r, p in zip(rows, prof, strict=True):
        lo = p[0]
        i0 = _first_at_or_above(p, (lo + p.max()) / 2)  # rough crossing; then the level inside, just past it
        if i0 is None:
            continue
        inside = p[i0 + _INSIDE_PX[0]:i0 + _INSIDE_PX[1] + 1]
        hi = float(np.median(inside if len(inside) else p[i0:]))
        lev = (lo + hi) / 2
        i = _first_at_or_above(p, lev)
        if not hi > lo or i is None:
            continue
        pts.append((r, start + i - 1 + (lev - p[i - 1]) / (p[i] - p[i - 1])))
    pts = np.asarray(pts, float).reshape(-1, 2)
    r, pos = pts[:, 0], pts[:, 1]
    if side == "left":
        return np.column_stack([pos, r])
    if side == "right":
        return np.column_stack([W - 1 - pos, r])
    if side == "top":
        return np.column_stack([r, pos])
    return np.column_stack([r, H - 1 - pos])


def _fit_side(pts: np.ndarray, vertical: bool, what: str) -> tuple[float, float]:
    """``(a, b)`` of ``u = a v + b`` (vertical side) or ``v = a u + b``, one pass of outlier rejection."""
    if len(pts) < 5:
        raise CalibrationError(f"too few edge points on a side of the {what} rectangle ({len(pts)})")
    x, y = (pts[:, 1], pts[:, 0]) if vertical else (pts[:, 0], pts[:, 1])
    a, b = np.polyfit(x, y, 1)
    res = np.abs(y - (a * x + b))
    keep = res <= max(1.0, 4.0 * float(np.median(res)))
    if keep.sum() >= 5 and not keep.all():
        a, b = np.polyfit(x[keep], y[keep], 1)
    if math.degrees(abs(math.atan(a))) > MAX_TILT_DEG:
        raise CalibrationError(f"a side of the {what} rectangle is {math.degrees(math.atan(a)):.1f}° off the image "
                               f"axes: hold the rectangle parallel to the image borders (seed 003), within "
                               f"{MAX_TILT_DEG}°")
    return float(a), float(b)


def _corners(img: np.ndarray, mask: np.ndarray, what: str, undistort: CameraIntrinsics | None) -> np.ndarray:
    box = _largest_box(mask, what)
    lines = {}
    for side in ("left", "right", "top", "bottom"):
        pts = _side_points(img, box, side)
        if undistort is not None and len(pts):
            pts = undistort_pixels(pts, undistort)
        lines[side] = _fit_side(pts, side in ("left", "right"), what)

    def meet(vert: str, horiz: str) -> tuple[float, float]:
        (a1, b1), (a2, b2) = lines[vert], lines[horiz]  # u = a1 v + b1, v = a2 u + b2
        u = (a1 * b2 + b1) / (1.0 - a1 * a2)
        return u, a2 * u + b2

    return np.array([meet("left", "top"), meet("right", "top"), meet("right", "bottom"), meet("left", "bottom")])


def find_rectangle_color(rgb: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """``(4, 2)`` undistorted colour pixels of a bright rectangle's corners (top-left, top-right,
    bottom-right, bottom-left): the brightest blob (> 75 % of the 99.5th percentile grey level), its
    sides' edge crossings undistorted with ``intrinsics`` and fitted with lines."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[:2] != (intrinsics.height, intrinsics.width):
        raise CalibrationError(f"rgb must be ({intrinsics.height}, {intrinsics.width}, 3) like the intrinsics, "
                               f"got {rgb.shape}")
    grey = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2GRAY).astype(np.float64)
    mask = grey > 0.75 * np.percentile(grey, 99.5)
    return _corners(grey, mask, "colour", intrinsics)


def find_rectangle_depth(depth_m: np.ndarray, near_m: float, far_m: float) -> np.ndarray:
    """``(4, 2)`` depth pixels of the corners (top-left, top-right, bottom-right, bottom-left) of the
    rectangle whose pixels read between ``near_m`` and ``far_m``: a depth step all round."""
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim != 2:
        raise CalibrationError(f"depth_m must be an (H, W) depth image, got shape {depth.shape}")
    measured = np.isfinite(depth) & (depth > 0)
    mask = measured & (depth >= near_m) & (depth <= far_m)
    # the sensor's holes along the outline (dropouts, speckle) are notches, not the plate's edge: close them,
    # over pixels without a reading only (a measured floor pixel stays floor, so the edge does not move)
    closed = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8)).astype(bool)
    mask |= closed & ~measured
    return _corners(mask.astype(np.float64), mask, "depth", None)
