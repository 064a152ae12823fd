"""A plane through 3-D points: RANSAC over 3-point samples, refined by least squares on its inliers.

Points are ``(N, 3)`` in one camera frame (OpenCV: z forward), metres; the plane's normal is turned to
face the camera (``n_z < 0``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PlaneFit", "fit_plane"]


@dataclass(frozen=True)
class PlaneFit:
    """A plane ``n · P = n · point`` fitted to camera-frame points; ``normal`` faces the camera."""

    point: np.ndarray  # (3,) centroid of the inliers, metres
    normal: np.ndarray  # (3,) unit, n_z < 0 (towards the camera)
    inliers: int
    rms_m: float


def fit_plane(P: np.ndarray, rng: np.random.Generator, iterations: int = 60, tol_m: float = 0.002,
              min_points: int = 30) -> PlaneFit | None:
    """RANSAC plane through ``(N, 3)`` points (metres): the 3-point sample with the most points within
    ``tol_m`` over ``iterations`` draws from ``rng``, refined by least squares (SVD) on its inliers; None
    with fewer than ``min_points`` points or inliers."""
    if len(P) < min_points:
        return None
    best = None
    for _ in range(iterations):
        a, b, c = P[rng.choice(len(P), 3, replace=False)]
        n = np.cross(b - a, c - a)
        if np.linalg.norm(n) < 1e-12:
            continue
        n /= np.linalg.norm(n)
        inl = np.abs((P - a) @ n) < tol_m
        if best is None or inl.sum() > best.sum():
            best = inl
    if best is None or best.sum() < min_points:
        return None
    Q = P[best]
    c = Q.mean(axis=0)
    _, _, vt = np.linalg.svd(Q - c, full_matrices=False)
    n = vt[2] if vt[2][2] < 0 else -vt[2]
    rms = float(np.sqrt(np.mean(((Q - c) @ n) ** 2)))
    return PlaneFit(c, n, int(best.sum()), rms)
