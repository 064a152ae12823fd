"""Radial distortion ``k1, k2`` by linear least squares over all board corners.

The paper's eq. (3)–(5) (after Zhang 2000): with distortion-free normalized
coordinates ``(x, y)`` and observed (distorted) ones ``(x̃, ỹ)``,

    x̃ = x (1 + k1 r² + k2 r⁴),   ỹ = y (1 + k1 r² + k2 r⁴),   r² = x² + y²,

so each corner gives two linear equations ``[x r², x r⁴] k = x̃ − x`` and
``[y r², y r⁴] k = ỹ − y``; stacked, ``D k = d`` and
``k = (DᵀD)⁻¹ Dᵀ d``. Tangential terms and ``k3`` are not modelled.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from binpick.errors import CalibrationError
from binpick.geometry.transforms import _as_shape, transform_points

__all__ = ["radial_k1k2_lsq", "normalized_corner_pairs"]


def radial_k1k2_lsq(xy_undistorted: np.ndarray, xy_distorted: np.ndarray) -> tuple[float, float]:
    """Solve eq. (5), ``k = (DᵀD)⁻¹ Dᵀ d``, for ``(k1, k2)``.

    Args:
        xy_undistorted: ``(N, 2)`` distortion-free normalized coordinates ``(x, y)``.
        xy_distorted: ``(N, 2)`` observed normalized coordinates ``(x̃, ỹ)``.

    Returns:
        ``(k1, k2)``, dimensionless.
    """
    xy = _as_shape(xy_undistorted, (None, 2), "xy_undistorted")
    xy_d = _as_shape(xy_distorted, (xy.shape[0], 2), "xy_distorted")
    r2 = np.sum(xy * xy, axis=1)
    D = np.concatenate([np.column_stack([xy[:, 0] * r2, xy[:, 0] * r2 * r2]),
                        np.column_stack([xy[:, 1] * r2, xy[:, 1] * r2 * r2])])
    d = np.concatenate([xy_d[:, 0] - xy[:, 0], xy_d[:, 1] - xy[:, 1]])
    DtD = D.T @ D
    if len(d) < 2 or not np.all(np.isfinite(DtD)) or np.linalg.cond(DtD) > 1e12:
        raise CalibrationError(
            f"cannot fit k1, k2 from {len(xy)} corners (all near the image centre); "
            "take views with the board reaching the image corners"
        )
    k = np.linalg.solve(DtD, D.T @ d)
    return float(k[0]), float(k[1])


def normalized_corner_pairs(
    object_points: np.ndarray | Sequence[np.ndarray],
    corners_px: Sequence[np.ndarray],
    T_camera_board: Sequence[np.ndarray],
    K: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Distortion-free and observed normalized coordinates of every corner of every view.

    The distortion-free ones come from the board points moved by each view's
    pose (``(X/Z, Y/Z)`` in the camera frame); the observed ones from the
    detected pixels with ``K`` removed: ``((u − cx)/fx, (v − cy)/fy)``.

    Args:
        object_points: ``(M, 3)`` board-frame corners, metres, the same in every view;
            or per view ``(M_i, 3)`` (a partly seen ChArUco board).
        corners_px: per view, ``(M, 2)`` (or ``(M_i, 2)``) detected pixels.
        T_camera_board: per view, ``(4, 4)`` board pose in the camera frame.
        K: ``(3, 3)`` camera matrix.

    Returns:
        ``(xy, xy_distorted)``, each ``(sum of M_i, 2)``.
    """
    if isinstance(object_points, np.ndarray):
        per_view = [_as_shape(object_points, (None, 3), "object_points")] * len(corners_px)
    else:
        per_view = [_as_shape(o, (None, 3), "object_points") for o in object_points]
    K = _as_shape(K, (3, 3), "K")
    und, dis = [], []
    for obj, uv, T in zip(per_view, corners_px, T_camera_board, strict=True):
        P = transform_points(T, obj)
        und.append(P[:, :2] / P[:, 2:3])
        uv = _as_shape(uv, (obj.shape[0], 2), "corners_px")
        dis.append(np.column_stack([(uv[:, 0] - K[0, 2]) / K[0, 0], (uv[:, 1] - K[1, 2]) / K[1, 1]]))
    return np.concatenate(und), np.concatenate(dis)
