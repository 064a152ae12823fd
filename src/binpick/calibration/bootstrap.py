"""Bootstrap of a calibration over its views, and what it moves at the working distance.

:func:`bootstrap` repeats a solve on view sets drawn with replacement (seeded);
:func:`floor_points` is a grid of camera-frame points at the working distance;
:func:`intrinsics_displacements` and :func:`pose_displacements` give how far each
draw moves those points (metres), for :meth:`~binpick.calibration.report.FloorError.from_displacements`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

import cv2
import numpy as np

from binpick.errors import CalibrationError
from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays
from binpick.geometry.transforms import transform_points

__all__ = ["DEFAULT_DRAWS", "FLOOR_GRID", "resample_views", "bootstrap", "floor_points",
           "intrinsics_displacements", "pose_displacements"]

#: Bootstrap draws by default (a camera's 13 views: well under a second).
DEFAULT_DRAWS = 20
#: Pixel grid ``(columns, rows)`` spread over 5–95 % of the image.
FLOOR_GRID = (9, 7)

R = TypeVar("R")


def resample_views(n_views: int, draws: int, seed: int = 0, min_distinct: int = 3) -> list[np.ndarray]:
    """``draws`` sorted index sets of ``n_views`` indices drawn with replacement, each with at
    least ``min_distinct`` different views (sets with fewer are drawn again)."""
    if n_views < min_distinct:
        return []
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    for _ in range(100 * max(draws, 1)):
        if len(out) == draws:
            break
        idx = np.sort(rng.integers(0, n_views, n_views))
        if len(np.unique(idx)) >= min_distinct:
            out.append(idx)
    return out


def bootstrap(solve: Callable[[np.ndarray], R], n_views: int, draws: int, seed: int = 0,
              min_distinct: int = 3) -> list[R]:
    """Results of ``solve(indices)`` over :func:`resample_views`; draws whose solve raises
    :class:`CalibrationError` or ``cv2.error`` (a degenerate set) are left out."""
    results: list[R] = []
    for idx in resample_views(n_views, draws, seed, min_distinct):
        try:
            results.append(solve(idx))
        except (CalibrationError, cv2.error, np.linalg.LinAlgError):
            continue
    return results


def floor_points(intr: CameraIntrinsics, distance_m: float, grid: tuple[int, int] = FLOOR_GRID) -> np.ndarray:
    """``(cols*rows, 3)`` camera-frame points at depth ``distance_m`` seen through a pixel grid (metres)."""
    return _grid_rays(intr, grid) * float(distance_m)


def _grid_pixels(intr: CameraIntrinsics, grid: tuple[int, int]) -> np.ndarray:
    u = np.linspace(0.05, 0.95, grid[0]) * (intr.width - 1)
    v = np.linspace(0.05, 0.95, grid[1]) * (intr.height - 1)
    uu, vv = np.meshgrid(u, v)
    return np.column_stack([uu.ravel(), vv.ravel()])


def _grid_rays(intr: CameraIntrinsics, grid: tuple[int, int]) -> np.ndarray:
    return pixels_to_rays(_grid_pixels(intr, grid), intr)


def intrinsics_displacements(intr: CameraIntrinsics, draws: Sequence[CameraIntrinsics], distance_m: float,
                             grid: tuple[int, int] = FLOOR_GRID) -> np.ndarray:
    """``(len(draws), points)`` distance, metres, between the back-projections at depth ``distance_m``
    of each grid pixel through ``intr`` and through each draw's intrinsics (camera pose held)."""
    uv = _grid_pixels(intr, grid)
    P = pixels_to_rays(uv, intr) * float(distance_m)
    return np.stack([np.linalg.norm(pixels_to_rays(uv, d) * float(distance_m) - P, axis=1) for d in draws])


def pose_displacements(T: np.ndarray, draws: Sequence[np.ndarray], points: np.ndarray) -> np.ndarray:
    """``(len(draws), points)`` distance, metres, between ``T · p`` and ``T_draw · p`` for each point
    (``points`` ``(M, 3)`` in the transform's source frame, metres)."""
    P = transform_points(T, points)
    return np.stack([np.linalg.norm(transform_points(D, points) - P, axis=1) for D in draws])
