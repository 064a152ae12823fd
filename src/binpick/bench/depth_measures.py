"""How a depth image fails: pure measures over depth arrays, for comparing simulated with real depth.

Every function takes ``(H, W)`` float depth images in metres along the optical axis, 0 = missing
(:attr:`binpick.cell.interface.Frame.depth_m`), and optional ``(H, W)`` bool regions; nothing here
reads files or knows the cell. numpy + OpenCV only.

* **hole fraction**: the share of pixels that are 0 (in a region);
* **edge band**: pixels within ``radius_px`` of a depth discontinuity of more than ``step_m``, found
  with the holes filled from their nearest valid pixels (a hole between a near and a far surface,
  a shadow, holds the step halfway across it, so its pixels count as near that edge);
* **flying pixels**: valid pixels on a discontinuity (their 3×3 window spans more than ``step_m``)
  whose depth lies between the near and the far side of their 5×5 window by more than ``tol_m``
  each way, as a share of those edge pixels;
* **floor region**: the bin's (or table's) floor in an empty frame: the largest connected patch
  of the dominant plane, its holes filled (:func:`floor_region`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from binpick.geometry.plane_fit import fit_plane

__all__ = [
    "EdgeParams",
    "depth_measures",
    "edge_band",
    "edge_pixels",
    "filled_nearest",
    "floor_region",
    "flying_pixel_share",
    "hole_fraction",
]


@dataclass(frozen=True)
class EdgeParams:
    """What counts as a depth edge and as a flying pixel (metres, pixels)."""

    step_m: float = 0.02  # a discontinuity: valid depths this far apart inside a window
    band_radius_px: int = 4  # "near an edge": within this many pixels of a discontinuity
    flying_tol_m: float = 0.008  # a flying pixel is this far from both sides' depths at least


def _valid(depth_m: np.ndarray) -> np.ndarray:
    d = np.asarray(depth_m)
    if d.ndim != 2:
        raise ValueError(f"depth_m must be (H, W) metres, got shape {d.shape}")
    return np.isfinite(d) & (d > 0)


def _window_max_min(depth_m: np.ndarray, radius_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest valid depth in each pixel's ``(2r+1)²`` window (−inf / +inf: none valid)."""
    valid = _valid(depth_m)
    d = np.asarray(depth_m, np.float32)
    k = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    hi = cv2.dilate(np.where(valid, d, -np.inf).astype(np.float32), k, borderType=cv2.BORDER_REPLICATE)
    lo = cv2.erode(np.where(valid, d, np.inf).astype(np.float32), k, borderType=cv2.BORDER_REPLICATE)
    return hi, lo


def hole_fraction(depth_m: np.ndarray, region: np.ndarray | None = None) -> float:
    """Share of missing (0 or non-finite) pixels, in ``region`` when given (NaN for an empty region)."""
    missing = ~_valid(depth_m)
    if region is None:
        return float(missing.mean())
    r = np.asarray(region, bool)
    return float(missing[r].mean()) if r.any() else float("nan")


def filled_nearest(depth_m: np.ndarray) -> np.ndarray:
    """``depth_m`` with every missing pixel given its nearest valid pixel's depth (Euclidean; all 0
    when none is valid): a hole between a near and a far surface splits halfway between them."""
    valid = _valid(depth_m)
    d = np.asarray(depth_m, np.float32)
    if valid.all() or not valid.any():
        return np.where(valid, d, 0.0).astype(np.float32)
    iv, iu = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
    return d[iv, iu]


def edge_band(depth_m: np.ndarray, step_m: float = 0.02, radius_px: int = 4) -> np.ndarray:
    """``(H, W)`` bool: pixels (valid or not) within ``radius_px`` of a depth discontinuity: a 3×3
    window spanning more than ``step_m`` metres in the depth with its holes filled from their nearest
    valid pixels (:func:`filled_nearest`; a shadow against a step holds the step halfway across it)."""
    f = filled_nearest(depth_m)
    k3 = np.ones((3, 3), np.uint8)
    disc = (cv2.dilate(f, k3) - cv2.erode(f, k3)) > step_m
    k = np.ones((2 * radius_px + 1, 2 * radius_px + 1), np.uint8)
    return cv2.dilate(disc.astype(np.uint8), k).astype(bool)


def edge_pixels(depth_m: np.ndarray, step_m: float = 0.02) -> np.ndarray:
    """``(H, W)`` bool: valid pixels on a discontinuity (their 3×3 window's valid depths span > ``step_m``)."""
    hi, lo = _window_max_min(depth_m, 1)
    return _valid(depth_m) & (hi - lo > step_m)


def flying_pixel_share(depth_m: np.ndarray, step_m: float = 0.02, tol_m: float = 0.008,
                       region: np.ndarray | None = None) -> float:
    """Share of the edge pixels (:func:`edge_pixels`, in ``region``) whose depth is more than ``tol_m``
    from both the nearest and the farthest valid depth of their 5×5 window: neither side's surface,
    but in between (NaN without edge pixels)."""
    edges = edge_pixels(depth_m, step_m)
    if region is not None:
        edges &= np.asarray(region, bool)
    if not edges.any():
        return float("nan")
    hi, lo = _window_max_min(depth_m, 2)
    d = np.asarray(depth_m, np.float32)
    between = (d - lo > tol_m) & (hi - d > tol_m)
    return float(between[edges].mean())


def _points(depth_m: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """``(H, W, 3)`` pinhole back-projection (camera frame, metres; 0 where depth is missing)."""
    h, w = depth_m.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    z = np.where(_valid(depth_m), depth_m, 0.0).astype(np.float64)
    return np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z], axis=-1)


def floor_region(empty_depth_m: np.ndarray, fx: float, fy: float, cx: float, cy: float, tol_m: float = 0.01,
                 iterations: int = 300, seed: int = 0) -> np.ndarray:
    """``(H, W)`` bool: the floor of an empty bin (or a table top) seen in ``empty_depth_m``.

    The plane with the most valid points within ``tol_m`` (RANSAC over ``iterations`` 3-point
    samples drawn with ``seed``, then refit to its inliers); the largest 8-connected patch of
    inliers, closed by 5 px and its holes filled (the floor's dropouts and specks belong to it).
    ``fx, fy, cx, cy``: pinhole intrinsics, pixels (lens distortion is ignored).
    """
    valid = _valid(empty_depth_m)
    if valid.sum() < 100:
        return np.zeros(valid.shape, bool)
    P = _points(empty_depth_m, fx, fy, cx, cy)
    pts = P[valid][:: max(1, int(valid.sum()) // 20000)]
    fit = fit_plane(pts, np.random.default_rng(seed), iterations, tol_m, min_points=3)
    if fit is None:
        return np.zeros(valid.shape, bool)
    n, off = fit.normal, float(fit.normal @ fit.point)
    on = valid & (np.abs(P @ n - off) < tol_m)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(on.astype(np.uint8), connectivity=8)
    if count < 2:
        return np.zeros(valid.shape, bool)
    patch = (labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8)
    patch = cv2.morphologyEx(patch, cv2.MORPH_CLOSE, np.ones((11, 11), np.uint8))
    contours, _ = cv2.findContours(patch, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(patch)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled.astype(bool)


def depth_measures(depth_m: np.ndarray, region: np.ndarray | None = None, params: EdgeParams = EdgeParams()
                   ) -> dict[str, float]:
    """All the measures of one depth image: hole fractions of the whole image and of ``region``,
    near edges and on flat areas (inside ``region`` when given), and the flying-pixel share."""
    band = edge_band(depth_m, params.step_m, params.band_radius_px)
    inside = np.ones(band.shape, bool) if region is None else np.asarray(region, bool)
    return {
        "hole_fraction": hole_fraction(depth_m),
        "hole_fraction_region": hole_fraction(depth_m, inside),
        "hole_fraction_near_edges": hole_fraction(depth_m, inside & band),
        "hole_fraction_flat": hole_fraction(depth_m, inside & ~band),
        "edge_band_share": float(band[inside].mean()) if inside.any() else float("nan"),
        "flying_pixel_share": flying_pixel_share(depth_m, params.step_m, params.flying_tol_m,
                                                 None if region is None else inside),
    }
