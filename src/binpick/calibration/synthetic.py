"""Photo-like renders of calibration targets through a known camera (for tests and demos).

Each output pixel is traced back exactly: pixel → distorted normalized
coordinates → :func:`undistort_normalized` → ray → target plane → the
target's printed grey level there, on a supersampled grid that is then
box-averaged (anti-aliasing). Chessboards (:func:`render_board`), and every
:class:`~binpick.calibration.target.TargetSpec` kind (:func:`render_target`:
ChArUco boards with their ArUco markers, symmetric and asymmetric circle
grids), optionally with parts of the target hidden by grey rectangles
(:func:`occluders_hiding`).
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from binpick.calibration.board import board_object_points, check_board
from binpick.calibration.target import TargetSpec, aruco_dictionary, charuco_board, target_extent_m
from binpick.geometry.camera import CameraIntrinsics, project_points, undistort_normalized
from binpick.geometry.transforms import _check_T, compose, make_T, rotation_about_axis, transform_points

__all__ = ["undistorted_rays", "render_board", "sample_board_poses", "render_target", "sample_target_poses",
           "occluders_hiding", "CIRCLE_RADIUS_PITCH"]

_BLACK, _WHITE, _BACKGROUND = 20.0, 235.0, 90.0
#: Printed circle radius of the circle grids, in pitches (symmetric; asymmetric grids).
CIRCLE_RADIUS_PITCH = {"circles": 0.3, "acircles": 0.35}


def undistorted_rays(intr: CameraIntrinsics, supersample: int = 3) -> np.ndarray:
    """Camera-frame rays ``(x, y, 1)`` of a supersampled pixel grid.

    Args:
        intr: camera intrinsics (distortion included).
        supersample: sub-pixels per pixel side.

    Returns:
        ``(H*s, W*s, 2)`` undistorted normalized coordinates (the ray's x, y at z = 1).
    """
    s = int(supersample)
    offs = (np.arange(s) + 0.5) / s - 0.5
    u = (np.arange(intr.width)[:, None] + offs[None, :]).ravel()
    v = (np.arange(intr.height)[:, None] + offs[None, :]).ravel()
    uu, vv = np.meshgrid(u, v)
    xy_d = np.column_stack([((uu - intr.cx) / intr.fx).ravel(), ((vv - intr.cy) / intr.fy).ravel()])
    return undistort_normalized(xy_d, intr.dist).reshape(len(v), len(u), 2)


def render_board(
    rays_xy: np.ndarray,
    T_camera_board: np.ndarray,
    board_cols_rows: tuple[int, int],
    square_m: float,
    supersample: int = 3,
    margin_squares: float = 1.0,
    noise_sigma: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Grey uint8 image of a checkerboard (black/white squares, white margin) on a grey background.

    Args:
        rays_xy: output of :func:`undistorted_rays` for the camera.
        T_camera_board: ``(4, 4)`` board pose in the camera frame (board frame as
            :func:`board_object_points`: first inner corner at the origin, z = 0 plane).
        board_cols_rows: inner corners ``(cols, rows)``.
        square_m: square side in metres.
        supersample: the ``supersample`` used for ``rays_xy``.
        margin_squares: white border around the squares, in squares.
        noise_sigma: Gaussian pixel noise (grey levels) added after averaging.
        rng: random generator for the noise.

    Returns:
        ``(H, W)`` uint8 image.
    """
    cols, rows = check_board(board_cols_rows)
    X, Y, ok = _plane_coords_m(rays_xy, _check_T(T_camera_board, "T_camera_board"))
    X, Y = X / square_m + 1.0, Y / square_m + 1.0  # in squares, 0 at the board's outer square corner
    inside = ok & (X >= 0) & (X < cols + 1) & (Y >= 0) & (Y < rows + 1)
    on_card = ok & (X >= -margin_squares) & (X < cols + 1 + margin_squares) & \
        (Y >= -margin_squares) & (Y < rows + 1 + margin_squares)
    parity = (np.floor(np.where(inside, X, 0)) + np.floor(np.where(inside, Y, 0))) % 2
    img = np.full(rays_xy.shape[:2], 90.0)
    img[on_card] = 235.0
    img[inside & (parity == 0)] = 20.0
    s = int(supersample)
    H, W = img.shape[0] // s, img.shape[1] // s
    img = img.reshape(H, s, W, s).mean(axis=(1, 3))
    if noise_sigma > 0:
        img = img + (rng or np.random.default_rng(0)).normal(0.0, noise_sigma, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def _plane_coords_m(rays_xy: np.ndarray, T_camera_plane: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each ray ``(H, W, 2)`` (normalised image coordinates, z = 1) meets the plane ``z = 0`` of the frame
    ``T_camera_plane``: ``(X, Y, hit)``, the plane's x and y in metres and whether the ray meets it in front."""
    R, t = T_camera_plane[:3, :3], T_camera_plane[:3, 3]
    n = R[:, 2]
    d = np.concatenate([rays_xy, np.ones(rays_xy.shape[:2] + (1,))], axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (n @ t) / (d @ n)
        P = d * lam[..., None] - t
        X, Y = P @ R[:, 0], P @ R[:, 1]
    return X, Y, np.isfinite(lam) & (lam > 0)


def _card_outline(cols: int, rows: int, square_m: float, margin_squares: float) -> np.ndarray:
    """``(4*k, 3)`` points on the outline of the white card, board frame, metres."""
    lo, hi = -(1.0 + margin_squares), np.array([cols, rows]) + margin_squares
    a = np.linspace(0.0, 1.0, 9)
    xs, ys = lo + a * (hi[0] - lo), lo + a * (hi[1] - lo)
    edge = np.concatenate([np.column_stack([xs, np.full(9, lo)]), np.column_stack([xs, np.full(9, hi[1])]),
                           np.column_stack([np.full(9, lo), ys]), np.column_stack([np.full(9, hi[0]), ys])])
    return np.column_stack([edge * square_m, np.zeros(len(edge))])


def _max_ray_radius(intr: CameraIntrinsics) -> float:
    """Largest ``sqrt(x² + y²)`` of an undistorted ray through an image corner (the lens model may fold beyond)."""
    w, h = intr.width - 1.0, intr.height - 1.0
    uv = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]])
    xy_d = np.column_stack([(uv[:, 0] - intr.cx) / intr.fx, (uv[:, 1] - intr.cy) / intr.fy])
    return float(np.max(np.hypot(*undistort_normalized(xy_d, intr.dist).T)))


def sample_board_poses(
    n: int,
    board_cols_rows: tuple[int, int],
    square_m: float,
    cameras: Sequence[tuple[CameraIntrinsics, np.ndarray]],
    rng: np.random.Generator,
    distance_m: tuple[float, float] = (0.3, 0.5),
    tilt_deg: tuple[float, float] = (10.0, 40.0),
    border_px: float = 8.0,
    margin_squares: float = 1.0,
) -> list[np.ndarray]:
    """Random board poses ``T_ref_board`` that every camera sees whole.

    Args:
        n: number of poses.
        board_cols_rows, square_m, margin_squares: the board (as :func:`render_board`).
        cameras: ``(intrinsics, T_camera_ref)`` per camera; the first is usually
            the reference itself (``T_camera_ref = I``).
        rng: random generator.
        distance_m: range of the board centre's depth in the reference frame, metres.
        tilt_deg: range of the board's tilt away from facing the reference camera, degrees.
        border_px: the card must stay this far inside every image, pixels.

    Returns:
        ``n`` ``(4, 4)`` poses of the board in the reference frame.
    """
    cols, rows = check_board(board_cols_rows)
    centre = board_object_points(cols, rows, square_m).mean(axis=0)
    outline = _card_outline(cols, rows, square_m, margin_squares)
    return _sample_poses(n, centre, outline, cameras, rng, distance_m, tilt_deg, border_px)


def _sample_poses(
    n: int, centre: np.ndarray, outline: np.ndarray, cameras: Sequence[tuple[CameraIntrinsics, np.ndarray]],
    rng: np.random.Generator, distance_m: tuple[float, float], tilt_deg: tuple[float, float], border_px: float,
) -> list[np.ndarray]:
    poses: list[np.ndarray] = []
    for _ in range(1000 * n):
        if len(poses) == n:
            break
        axis = np.array([*rng.normal(size=2), 0.0])
        R = rotation_about_axis(axis, np.deg2rad(rng.uniform(*tilt_deg))) @ \
            rotation_about_axis(np.array([0.0, 0.0, 1.0]), rng.uniform(-0.4, 0.4))
        z = rng.uniform(*distance_m)
        centre_ref = np.array([rng.uniform(-0.3, 0.3) * z, rng.uniform(-0.25, 0.25) * z, z])
        T = make_T(R, centre_ref - R @ centre)
        fits = True
        for intr, T_cam_ref in cameras:
            P = transform_points(compose(T_cam_ref, T), outline)
            uv = project_points(P, intr)
            r = np.hypot(P[:, 0], P[:, 1]) / np.maximum(P[:, 2], 1e-9)
            if not (np.all(P[:, 2] > 0) and np.all(r <= _max_ray_radius(intr)) and np.all(uv >= border_px)
                    and np.all(uv[:, 0] <= intr.width - 1 - border_px)
                    and np.all(uv[:, 1] <= intr.height - 1 - border_px)):
                fits = False
                break
        if fits:
            poses.append(T)
    if len(poses) < n:
        raise ValueError(f"found only {len(poses)} of {n} board poses visible in every camera; widen distance_m")
    return poses


def _card_rect_m(spec: TargetSpec, margin_m: float | None) -> tuple[float, float, float, float]:
    """The white card's rectangle: the pattern's extent grown by ``margin_m`` (default one pitch)."""
    m = spec.pitch_m if margin_m is None else float(margin_m)
    x0, y0, x1, y1 = target_extent_m(spec)
    return x0 - m, y0 - m, x1 + m, y1 + m


def sample_target_poses(
    n: int,
    spec: TargetSpec,
    cameras: Sequence[tuple[CameraIntrinsics, np.ndarray]],
    rng: np.random.Generator,
    distance_m: tuple[float, float] = (0.3, 0.5),
    tilt_deg: tuple[float, float] = (10.0, 40.0),
    border_px: float = 8.0,
    margin_m: float | None = None,
) -> list[np.ndarray]:
    """Random target poses ``T_ref_target`` that every camera sees whole (card included).

    Same as :func:`sample_board_poses` for any :class:`TargetSpec`; ``margin_m`` is the
    card's white margin around the pattern (as :func:`render_target`).
    """
    x0, y0, x1, y1 = _card_rect_m(spec, margin_m)
    a = np.linspace(0.0, 1.0, 9)
    xs, ys = x0 + a * (x1 - x0), y0 + a * (y1 - y0)
    edge = np.concatenate([np.column_stack([xs, np.full(9, y0)]), np.column_stack([xs, np.full(9, y1)]),
                           np.column_stack([np.full(9, x0), ys]), np.column_stack([np.full(9, x1), ys])])
    outline = np.column_stack([edge, np.zeros(len(edge))])
    centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0])
    return _sample_poses(n, centre, outline, cameras, rng, distance_m, tilt_deg, border_px)


def occluders_hiding(
    spec: TargetSpec, fraction: float, rng: np.random.Generator, pieces: int = 2,
) -> tuple[tuple[float, float, float, float], ...]:
    """Random non-overlapping rectangles that together hide ``fraction`` of the target's pattern.

    Args:
        spec: the target; the hidden share is of its pattern's extent (:func:`target_extent_m`).
        fraction: share of the pattern's area to hide, in ``(0, 0.9]``.
        rng: random generator.
        pieces: number of rectangles, each ``fraction / pieces`` of the area.

    Returns:
        ``pieces`` rectangles ``(x0, y0, x1, y1)`` in the target frame, metres, inside the pattern.
    """
    if not 0.0 < fraction <= 0.9:
        raise ValueError(f"fraction must be in (0, 0.9], got {fraction}")
    X0, Y0, X1, Y1 = target_extent_m(spec)
    W, H = X1 - X0, Y1 - Y0
    area = fraction * W * H / pieces
    for _ in range(1000):
        rects: list[tuple[float, float, float, float]] = []
        for _ in range(pieces):
            w = float(np.clip(np.sqrt(area) * np.exp(rng.uniform(-0.5, 0.5)), area / H, W))
            h = area / w
            x, y = rng.uniform(X0, X1 - w), rng.uniform(Y0, Y1 - h)
            rects.append((x, y, x + w, y + h))
        overlap = any(a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
                      for i, a in enumerate(rects) for b in rects[i + 1:])
        if not overlap:
            return tuple(rects)
    raise ValueError(f"could not place {pieces} rectangles hiding {fraction:.0%} without overlap; use fewer pieces")


def _charuco_albedo(spec: TargetSpec, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grey level of a ChArUco board at target-frame points; and where the board is."""
    board, p = charuco_board(spec), spec.pitch_m
    inside = (X >= 0) & (X < spec.cols * p) & (Y >= 0) & (Y < spec.rows * p)
    sx = np.clip(np.floor(np.where(inside, X, 0) / p), 0, spec.cols - 1).astype(int)
    sy = np.clip(np.floor(np.where(inside, Y, 0) / p), 0, spec.rows - 1).astype(int)
    corners = [np.asarray(c, dtype=np.float64).reshape(4, 3) for c in board.getObjPoints()]
    ids = np.asarray(board.getIds()).ravel()
    bits = aruco_dictionary(spec.dictionary).markerSize + 2  # marker cells per side, black border included
    cells = np.stack([cv2.aruco.generateImageMarker(aruco_dictionary(spec.dictionary), int(i), bits, borderBits=1)
                      for i in ids]).astype(np.float64)
    which = np.full((spec.rows, spec.cols), -1)
    origin = np.zeros((len(ids), 2))
    for k, c in enumerate(corners):
        origin[k] = c[:, :2].min(axis=0)
        cx, cy = np.floor(c[:, :2].mean(axis=0) / p).astype(int)
        which[cy, cx] = k
    marker_parity = int((np.argwhere(which >= 0)[0].sum()) % 2)
    img = np.where((sx + sy) % 2 == marker_parity, _WHITE, _BLACK)
    k = which[sy, sx]
    has = inside & (k >= 0)
    kk = np.where(has, k, 0)
    u = np.floor((np.where(has, X, 0) - origin[kk, 0]) / spec.marker_m * bits).astype(int)
    v = np.floor((np.where(has, Y, 0) - origin[kk, 1]) / spec.marker_m * bits).astype(int)
    in_marker = has & (u >= 0) & (u < bits) & (v >= 0) & (v < bits)
    level = cells[kk, np.clip(v, 0, bits - 1), np.clip(u, 0, bits - 1)]
    img = np.where(in_marker, np.where(level > 127, _WHITE, _BLACK), img)
    return np.where(inside, img, _WHITE), inside


def _circles_albedo(spec: TargetSpec, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Grey level of a circle grid at target-frame points (black discs on white)."""
    p, r = spec.pitch_m, CIRCLE_RADIUS_PITCH[spec.kind] * spec.pitch_m
    dark = np.zeros(X.shape, dtype=bool)
    i0 = np.round(Y / p)
    for di in (-1.0, 0.0, 1.0):
        i = np.clip(i0 + di, 0, spec.rows - 1)
        shift = 0.0 if spec.kind == "circles" else i % 2
        step = 1.0 if spec.kind == "circles" else 2.0
        j = np.clip(np.round((X / p - shift) / step), 0, spec.cols - 1)
        dx, dy = X - (step * j + shift) * p, Y - i * p
        dark |= dx * dx + dy * dy < r * r
    return np.where(dark, _BLACK, _WHITE)


def render_target(
    rays_xy: np.ndarray,
    T_camera_target: np.ndarray,
    spec: TargetSpec,
    supersample: int = 3,
    margin_m: float | None = None,
    noise_sigma: float = 0.0,
    rng: np.random.Generator | None = None,
    occluders_m: Sequence[tuple[float, float, float, float]] = (),
    occluder_grey: float = 150.0,
) -> np.ndarray:
    """Grey uint8 image of a calibration target on a white card, on a grey background.

    Args:
        rays_xy: output of :func:`undistorted_rays` for the camera.
        T_camera_target: ``(4, 4)`` target pose in the camera frame (target frame as
            :func:`~binpick.calibration.target.target_object_points`).
        spec: the target.
        supersample: the ``supersample`` used for ``rays_xy``.
        margin_m: white card margin around the pattern, metres (default one pitch).
        noise_sigma: Gaussian pixel noise (grey levels) added after averaging.
        rng: random generator for the noise.
        occluders_m: rectangles ``(x0, y0, x1, y1)`` in the target frame, metres, painted
            ``occluder_grey`` over the target (something lying in front of it).
        occluder_grey: grey level of the occluders.

    Returns:
        ``(H, W)`` uint8 image.
    """
    X, Y, ok = _plane_coords_m(rays_xy, _check_T(T_camera_target, "T_camera_target"))
    X, Y = np.where(ok, X, 1e9), np.where(ok, Y, 1e9)
    x0, y0, x1, y1 = _card_rect_m(spec, margin_m)
    on_card = ok & (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
    if spec.kind == "chessboard":
        Xs, Ys = X / spec.pitch_m + 1.0, Y / spec.pitch_m + 1.0
        inside = (Xs >= 0) & (Xs < spec.cols + 1) & (Ys >= 0) & (Ys < spec.rows + 1)
        parity = (np.floor(np.where(inside, Xs, 0)) + np.floor(np.where(inside, Ys, 0))) % 2
        albedo = np.where(inside & (parity == 0), _BLACK, _WHITE)
    elif spec.kind == "charuco":
        albedo, _ = _charuco_albedo(spec, X, Y)
    else:
        albedo = _circles_albedo(spec, X, Y)
    img = np.where(on_card, albedo, _BACKGROUND)
    for ox0, oy0, ox1, oy1 in occluders_m:
        img[ok & (X >= ox0) & (X < ox1) & (Y >= oy0) & (Y < oy1)] = occluder_grey
    s = int(supersample)
    H, W = img.shape[0] // s, img.shape[1] // s
    img = img.reshape(H, s, W, s).mean(axis=(1, 3))
    if noise_sigma > 0:
        img = img + (rng or np.random.default_rng(0)).normal(0.0, noise_sigma, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)
