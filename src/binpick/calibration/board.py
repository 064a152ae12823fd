"""Checkerboard geometry and corner detection.

Conventions
-----------
* ``board_cols_rows = (cols, rows)`` counts *inner* corners, as OpenCV's
  ``patternSize``: a board of 8×8 squares has ``(7, 7)``.
* Board frame: origin at the first inner corner, x along a row (``cols``
  corners), y along a column (``rows`` corners), z = x × y (into the board
  when seen from the camera in the usual pose); metres.
* Corners are returned in OpenCV's order (row by row, x fastest), as pixels
  ``(u, v)`` with pixel centres at integers.
* A board with both counts odd (e.g. 7×7) looks the same turned by 180°, so
  its corner order (and the board pose) may flip between views; use a board
  with one even and one odd count (e.g. 9×6) for stereo and hand–eye work.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["board_object_points", "check_board", "find_board_corners"]

_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
_CLASSIC_FLAGS = cv2.CALIB_CB_ADAPTIVE_THRESH + cv2.CALIB_CB_NORMALIZE_IMAGE


def check_board(board_cols_rows: tuple[int, int]) -> tuple[int, int]:
    """``(cols, rows)`` as ints, else ``ValueError`` (each needs ≥ 2 inner corners)."""
    try:
        cols, rows = (int(v) for v in board_cols_rows)
    except (TypeError, ValueError):
        raise ValueError(f"board must be (cols, rows) inner corners, e.g. (7, 7); got {board_cols_rows!r}") from None
    if cols < 2 or rows < 2:
        raise ValueError(f"board needs at least 2x2 inner corners, got {cols}x{rows}")
    return cols, rows


def board_object_points(cols: int, rows: int, square_m: float) -> np.ndarray:
    """Inner-corner positions on the board, in OpenCV's detection order.

    Args:
        cols, rows: inner corners per row and per column.
        square_m: side of one square in metres (> 0).

    Returns:
        ``(cols*rows, 3)`` float64 points in the board frame, metres, ``z = 0``;
        point ``j*cols + i`` is at ``(i*square_m, j*square_m, 0)``.
    """
    cols, rows = check_board((cols, rows))
    if not float(square_m) > 0.0:
        raise ValueError(f"square_m must be a positive length in metres, got {square_m!r}")
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2).astype(np.float64)
    return np.column_stack([grid * float(square_m), np.zeros(len(grid))])


def _to_gray(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if img.ndim != 2 or img.size == 0:
        raise ValueError(f"image must be (H, W) grey or (H, W, 3|4) colour, got shape {img.shape}")
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


#: Largest cornerSubPix half window (px): an 11×11 window, as in OpenCV's tutorial.
MAX_SUBPIX_HALF_WINDOW = 5
#: A refined corner that lands farther than this fraction of the window's half
#: size from the detector's estimate has been pulled off by something else in
#: its window (an occluder, the board's edge): the estimate is kept for it.
#: (On blurred real photos SB's estimate and the refined corner differ by up to
#: ≈2.5 px; an occluder in the window moves the corner by 5 px and more.)
MAX_SUBPIX_SHIFT_FRACTION = 0.5


def _subpix_half_window(corners: np.ndarray, cols: int, rows: int) -> int:
    """Half size of the cornerSubPix window.

    At most :data:`MAX_SUBPIX_HALF_WINDOW`, and 1 px short of half the closest
    corner spacing, so that the window holds only the two edges crossing at
    its corner (the next edges, blur included, stay outside it).
    """
    grid = corners.reshape(rows, cols, 2)
    spacing = min(
        float(np.linalg.norm(np.diff(grid, axis=0), axis=2).min()),
        float(np.linalg.norm(np.diff(grid, axis=1), axis=2).min()),
    )
    return int(np.clip(np.floor(0.5 * spacing) - 1, 2, MAX_SUBPIX_HALF_WINDOW))


def _refine(gray: np.ndarray, corners: np.ndarray, cols: int, rows: int) -> np.ndarray:
    """``cv2.cornerSubPix`` refinement of ``(N, 2)`` corners, guarded by :data:`MAX_SUBPIX_SHIFT_FRACTION`."""
    w = _subpix_half_window(corners, cols, rows)
    start = corners.astype(np.float32).reshape(-1, 1, 2)
    refined = cv2.cornerSubPix(gray, start.copy(), (w, w), (-1, -1), _SUBPIX_CRITERIA).reshape(-1, 2)
    refined = refined.astype(np.float64)
    off = np.linalg.norm(refined - corners, axis=1) > max(1.0, MAX_SUBPIX_SHIFT_FRACTION * w)
    refined[off] = corners[off]
    return refined


def find_board_corners(image: np.ndarray, board_cols_rows: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners of a checkerboard, or None when it is not found.

    Finds the board with ``cv2.findChessboardCornersSB`` (``CALIB_CB_ACCURACY``),
    else with the classic ``cv2.findChessboardCorners``, and refines every
    corner with ``cv2.cornerSubPix`` (gradient orthogonality; window up to
    11×11 px, smaller when the corners are closer than 12 px, so that only the
    corner's own two edges are inside it).

    Why SB's own sub-pixel corners are not kept: their error depends on the
    sub-pixel phase at which the image was resampled. Shifting an image by
    0.1–0.25 px with bilinear interpolation moves SB's corners by ≈0.08 px
    *against* the shift (the [1−φ, φ] interpolation kernel is asymmetric and
    SB's model fit does not follow its centroid); the gradient-based cornerSubPix
    follows the shift to ≈0.03 px. A resampled image whose phase varies
    smoothly — a lens-distortion warp (the cell's renders), a digital zoom or
    rectification — thus gets corners pulled coherently inwards by ≈0.1 px,
    which calibrateCamera absorbs as a 0.2–0.6 % focal length error and a k1
    off by 0.02+ (see tests/calibration/test_calibration_cell_truth.py).
    A refined corner farther than :data:`MAX_SUBPIX_SHIFT_FRACTION` of the
    window's half size from the detector's estimate (its window saw an
    occluder) keeps the estimate.

    OpenCV may return a board's corners starting from either end. When one
    count is odd and the other even, the board's two far corner squares have
    different colours, and the order is made canonical: the first inner
    square is the darker end. Then the pose is the same in every view
    and in both cameras of a stereo pair.

    Args:
        image: ``(H, W)`` grey or ``(H, W, 3)`` BGR uint8 image.
        board_cols_rows: inner corners ``(cols, rows)``.

    Returns:
        ``(cols*rows, 2)`` float64 pixels ``(u, v)`` in OpenCV order, or None.
    """
    cols, rows = check_board(board_cols_rows)
    gray = _to_gray(image)
    corners = None
    found, sb = cv2.findChessboardCornersSB(gray, (cols, rows), None,
                                            cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_ACCURACY)
    if found and sb is not None and len(sb) == cols * rows:
        corners = sb.reshape(-1, 2).astype(np.float64)
    else:
        found, classic = cv2.findChessboardCorners(gray, (cols, rows), None, _CLASSIC_FLAGS)
        if found and classic is not None and len(classic) == cols * rows:
            corners = classic.reshape(-1, 2).astype(np.float64)
    if corners is None:
        return None
    corners = _refine(gray, corners, cols, rows)
    return _canonical_order(gray, corners, cols, rows)


def _canonical_order(gray: np.ndarray, corners: np.ndarray, cols: int, rows: int) -> np.ndarray:
    """Reverse the corner order when the first inner square is lighter than the last one.

    The first inner square (between corners 0, 1, cols and cols+1) and the last
    one have different colours exactly when cols + rows is odd; inner squares
    are in view whenever the corners are, unlike the board's outer squares.
    """
    if (cols + rows) % 2 == 0:
        return corners  # both odd or both even: the board is symmetric, nothing tells the ends apart
    grid = corners.reshape(rows, cols, 2)
    first = _square_intensity(gray, grid[:2, :2].reshape(-1, 2))
    last = _square_intensity(gray, grid[-2:, -2:].reshape(-1, 2))
    if first is None or last is None or first <= last:
        return corners
    return corners[::-1].copy()


def _square_intensity(gray: np.ndarray, square_corners: np.ndarray) -> float | None:
    """Mean grey level at the centre of the square spanned by 4 corners (4,2)."""
    u, v = np.round(square_corners.mean(axis=0)).astype(int)
    h, w = gray.shape
    if not (1 <= u < w - 1 and 1 <= v < h - 1):
        return None
    return float(gray[v - 1 : v + 2, u - 1 : u + 2].mean())
