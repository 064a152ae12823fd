"""Finding a calibration target (:class:`~binpick.calibration.target.TargetSpec`) in one image.

:func:`detect_target` returns, per image, the point ids it found, their
target-frame positions (metres) and their pixels ``(u, v)`` (OpenCV
convention, pixel centres at integers):

* chessboard: :func:`~binpick.calibration.board.find_board_corners` (whole board only);
* ChArUco: ``cv2.aruco.CharucoDetector`` and a guarded ``cv2.cornerSubPix``;
  any subset of at least :data:`~binpick.calibration.target.MIN_CHARUCO_CORNERS`
  corners that do not lie on one line;
* circle grids: ``cv2.findCirclesGrid`` (whole grid only), with a blob
  detector sized to the image.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from binpick.calibration.board import MAX_SUBPIX_HALF_WINDOW, MAX_SUBPIX_SHIFT_FRACTION, _to_gray, find_board_corners
from binpick.calibration.target import MIN_CHARUCO_CORNERS, TargetSpec, charuco_board, target_object_points

__all__ = ["TargetDetection", "detect_target", "spread_ok", "refine_corners"]

_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
#: Points whose spread across their main line (RMS distance to it) is below this fraction
#: of the pitch count as collinear: a homography (and a pose) needs them off one line.
MIN_CROSS_SPREAD_PITCH = 0.25


@dataclass(frozen=True, eq=False)
class TargetDetection:
    """The target points found in one image.

    Attributes:
        ids: ``(N,)`` int point ids, rows of :func:`~binpick.calibration.target.target_object_points`, ascending
            for ChArUco, ``0..N-1`` in OpenCV order for whole-board targets.
        object_points_m: ``(N, 3)`` target-frame positions, metres.
        image_points_px: ``(N, 2)`` float64 pixels ``(u, v)``.
    """

    ids: np.ndarray
    object_points_m: np.ndarray
    image_points_px: np.ndarray


def spread_ok(object_points_m: np.ndarray, pitch_m: float) -> bool:
    """True when the points do not lie (nearly) on one line: their RMS distance from the best line
    is at least :data:`MIN_CROSS_SPREAD_PITCH` pitches."""
    xy = np.asarray(object_points_m, dtype=np.float64)[:, :2]
    if len(xy) < 3:
        return False
    s = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False)
    return bool(s[-1] / np.sqrt(len(xy)) >= MIN_CROSS_SPREAD_PITCH * pitch_m)


def refine_corners(gray: np.ndarray, corners_px: np.ndarray) -> np.ndarray:
    """``cv2.cornerSubPix`` of ``(N, 2)`` chessboard-like corners with a window that fits between them.

    The half window is at most :data:`~binpick.calibration.board.MAX_SUBPIX_HALF_WINDOW`, and 1 px
    short of half the closest distance between two corners; a corner that moves farther than
    :data:`~binpick.calibration.board.MAX_SUBPIX_SHIFT_FRACTION` of the half window (something
    else was in its window) keeps its estimate.
    """
    c = np.asarray(corners_px, dtype=np.float64).reshape(-1, 2)
    if len(c) < 2:
        return c.copy()
    d = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    w = int(np.clip(np.floor(0.5 * float(d.min())) - 1, 2, MAX_SUBPIX_HALF_WINDOW))
    refined = cv2.cornerSubPix(gray, c.astype(np.float32).reshape(-1, 1, 2), (w, w), (-1, -1),
                               _SUBPIX_CRITERIA).reshape(-1, 2).astype(np.float64)
    off = np.linalg.norm(refined - c, axis=1) > max(1.0, MAX_SUBPIX_SHIFT_FRACTION * w)
    refined[off] = c[off]
    return refined


@functools.lru_cache(maxsize=16)
def _charuco_detector(spec: TargetSpec) -> cv2.aruco.CharucoDetector:
    params = cv2.aruco.DetectorParameters()
    charuco = cv2.aruco.CharucoParameters()
    charuco.minMarkers = 1  # a corner next to one seen marker is interpolated; _refine_charuco checks it
    return cv2.aruco.CharucoDetector(charuco_board(spec), charuco, params)


@functools.lru_cache(maxsize=16)
def _white_squares(spec: TargetSpec) -> frozenset[tuple[int, int]]:
    """``(column, row)`` of the ChArUco board's white squares (those holding a marker)."""
    centres = [np.asarray(c, dtype=np.float64).reshape(4, 3)[:, :2].mean(axis=0) for c in
               charuco_board(spec).getObjPoints()]
    return frozenset((int(x // spec.pitch_m), int(y // spec.pitch_m)) for x, y in centres)


def _bilinear(gray: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Grey levels at sub-pixel ``(N, 2)`` points (edge-clamped)."""
    m = uv.astype(np.float32).reshape(1, -1, 2)
    return cv2.remap(gray, m[..., 0], m[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).ravel()


#: A ChArUco corner is kept when, inside its refinement window, its lightest dark-square sample and
#: darkest light-square sample are at least this fraction of the view's median such contrast apart.
MIN_SADDLE_CONTRAST = 0.7


def _local_scale_px_per_m(H: np.ndarray, obj_xy: np.ndarray) -> np.ndarray:
    """``(N,)`` smallest image length per target-frame metre at each point (the homography's Jacobian)."""
    x, y = obj_xy[:, 0], obj_xy[:, 1]
    w = H[2, 0] * x + H[2, 1] * y + H[2, 2]
    u = (H[0, 0] * x + H[0, 1] * y + H[0, 2]) / w
    v = (H[1, 0] * x + H[1, 1] * y + H[1, 2]) / w
    J = np.empty((len(x), 2, 2))
    J[:, 0, 0], J[:, 0, 1] = (H[0, 0] - u * H[2, 0]) / w, (H[0, 1] - u * H[2, 1]) / w
    J[:, 1, 0], J[:, 1, 1] = (H[1, 0] - v * H[2, 0]) / w, (H[1, 1] - v * H[2, 1]) / w
    return np.linalg.svd(J, compute_uv=False)[:, -1]


def _refine_charuco(gray: np.ndarray, spec: TargetSpec, ids: np.ndarray,
                    uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Refined ChArUco corners ``(N, 2)``, and which of them show a clean saddle in their window.

    Each corner's ``cv2.cornerSubPix`` window stays inside the marker-free part of its four
    squares (within ``(pitch − marker) / 2`` of the corner, 1 px of blur spared; half size 2–5 px),
    so that no marker edge pulls on it. A corner whose window is partly hidden (an occluder over
    one of its squares) is refined off its true position by up to pixels; its dark and light
    quadrants, sampled over the window in the target's local frame (a homography of the found
    corners), then no longer differ by the view's usual contrast, and it is dropped.
    """
    obj = target_object_points(spec)[ids][:, :2]
    H, _ = cv2.findHomography(obj, uv, cv2.LMEDS) if len(ids) >= 4 else (None, None)
    if H is None:
        return uv, np.ones(len(ids), dtype=bool)
    gap_m = 0.5 * (spec.pitch_m - spec.marker_m)
    scale = _local_scale_px_per_m(H, obj)
    half = np.clip(np.floor(gap_m * scale) - 1, 2, MAX_SUBPIX_HALF_WINDOW).astype(int)
    refined = uv.copy()
    for w in np.unique(half):
        sel = half == w
        out = cv2.cornerSubPix(gray, uv[sel].astype(np.float32).reshape(-1, 1, 2), (int(w), int(w)), (-1, -1),
                               _SUBPIX_CRITERIA).reshape(-1, 2).astype(np.float64)
        moved = np.linalg.norm(out - uv[sel], axis=1) > max(1.0, MAX_SUBPIX_SHIFT_FRACTION * w)
        out[moved] = uv[sel][moved]
        refined[sel] = out
    reach_m = np.minimum(gap_m, (half + 1) / scale)  # the window's half size in the target frame
    t = np.array([0.4, 0.7, 1.0])
    a, b = np.meshgrid(t, t)
    offs = np.column_stack([a.ravel(), b.ravel()])
    white = _white_squares(spec)
    here = cv2.perspectiveTransform(obj.reshape(-1, 1, 2), H).reshape(-1, 2)
    light, dark = np.full(len(ids), np.inf), np.full(len(ids), -np.inf)
    for sa in (-1, 1):
        for sb in (-1, 1):
            pts = obj[:, None, :] + offs[None, :, :] * np.array([sa, sb]) * reach_m[:, None, None]
            img = cv2.perspectiveTransform(pts.reshape(-1, 1, 2), H).reshape(len(ids), -1, 2)
            img += (refined - here)[:, None, :]  # the homography misses the lens distortion: follow the corner
            g = _bilinear(gray, img.reshape(-1, 2)).reshape(len(ids), -1)
            col = np.round(obj[:, 0] / spec.pitch_m).astype(int) - (sa < 0)  # corners sit at whole pitches
            row = np.round(obj[:, 1] / spec.pitch_m).astype(int) - (sb < 0)
            is_white = np.array([(c, r) in white for c, r in zip(col, row)])
            light = np.where(is_white, np.minimum(light, g.min(axis=1)), light)
            dark = np.where(is_white, dark, np.maximum(dark, g.max(axis=1)))
    contrast = light - dark
    return refined, contrast >= MIN_SADDLE_CONTRAST * max(float(np.median(contrast)), 1.0)


def _detect_charuco(gray: np.ndarray, spec: TargetSpec) -> tuple[TargetDetection | None, str]:
    corners, ids, _marker_corners, _marker_ids = _charuco_detector(spec).detectBoard(gray)
    n = 0 if ids is None else len(ids)
    if n < MIN_CHARUCO_CORNERS:
        return None, f"{spec.describe()}: {n} corner(s) found, need at least {MIN_CHARUCO_CORNERS}"
    ids = np.asarray(ids, dtype=np.int64).ravel()
    order = np.argsort(ids)
    ids = ids[order]
    uv, keep = _refine_charuco(gray, spec, ids, np.asarray(corners, dtype=np.float64).reshape(-1, 2)[order])
    ids, uv = ids[keep], uv[keep]
    n = len(ids)
    if n < MIN_CHARUCO_CORNERS:
        return None, f"{spec.describe()}: {n} unhidden corner(s) found, need at least {MIN_CHARUCO_CORNERS}"
    obj = target_object_points(spec)[ids]
    if not spread_ok(obj, spec.pitch_m):
        return None, f"{spec.describe()}: the {n} corners found lie on one line; show more of the board"
    return TargetDetection(ids, obj, uv), ""


def _blob_detector(gray: np.ndarray, spec: TargetSpec) -> cv2.SimpleBlobDetector:
    p = cv2.SimpleBlobDetector_Params()
    p.minArea = 12.0
    p.maxArea = max(100.0, 0.5 * gray.size / spec.point_count)  # a circle covers far less than its share
    p.minDistBetweenBlobs = 3.0
    return cv2.SimpleBlobDetector_create(p)


def _detect_circles(gray: np.ndarray, spec: TargetSpec) -> tuple[TargetDetection | None, str]:
    flags = cv2.CALIB_CB_SYMMETRIC_GRID if spec.kind == "circles" else cv2.CALIB_CB_ASYMMETRIC_GRID
    found, centres = cv2.findCirclesGrid(gray, spec.board, None, flags, _blob_detector(gray, spec))
    if not found or centres is None or len(centres) != spec.point_count:
        found, centres = cv2.findCirclesGrid(gray, spec.board, None, flags | cv2.CALIB_CB_CLUSTERING,
                                             _blob_detector(gray, spec))
    if not found or centres is None or len(centres) != spec.point_count:
        return None, f"{spec.describe()} not found"
    ids = np.arange(spec.point_count)
    return TargetDetection(ids, target_object_points(spec), centres.reshape(-1, 2).astype(np.float64)), ""


def detect_target(image: np.ndarray, spec: TargetSpec) -> tuple[TargetDetection | None, str]:
    """The target's points in one image.

    Args:
        image: ``(H, W)`` grey or ``(H, W, 3)`` BGR uint8 image.
        spec: the target.

    Returns:
        ``(detection, "")``, or ``(None, reason)`` when the target (or, for ChArUco,
        enough of it) is not in the image; the reason is one line.
    """
    gray = _to_gray(image)
    if spec.kind == "chessboard":
        corners = find_board_corners(gray, spec.board)
        if corners is None:
            return None, f"{spec.cols}x{spec.rows} board not found"
        return TargetDetection(np.arange(spec.point_count), target_object_points(spec), corners), ""
    if spec.kind == "charuco":
        return _detect_charuco(gray, spec)
    return _detect_circles(gray, spec)
