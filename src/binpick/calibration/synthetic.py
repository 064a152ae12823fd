"""Photo-like renders of a checkerboard through a known camera (for tests and demos).

Each output pixel is traced back exactly: pixel → distorted normalized
coordinates → :func:`undistort_normalized` → ray → board plane → square
colour, on a supersampled grid that is then box-averaged (anti-aliasing).
"""

from __future__ import annotations

import numpy as np

from collections.abc import Sequence

from binpick.calibration.board import board_object_points, check_board
from binpick.geometry.camera import CameraIntrinsics, project_points, undistort_normalized
from binpick.geometry.transforms import _check_T, compose, make_T, rotation_about_axis, transform_points

__all__ = ["undistorted_rays", "render_board", "sample_board_poses"]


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
    T = _check_T(T_camera_board, "T_camera_board")
    R, t = T[:3, :3], T[:3, 3]
    n = R[:, 2]
    d = np.concatenate([rays_xy, np.ones(rays_xy.shape[:2] + (1,))], axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (n @ t) / (d @ n)
        P = d * lam[..., None] - t
        X = P @ R[:, 0] / square_m + 1.0  # in squares, 0 at the board's outer square corner
        Y = P @ R[:, 1] / square_m + 1.0
    ok = np.isfinite(lam) & (lam > 0)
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
