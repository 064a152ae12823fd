"""Straight-line Cartesian tool paths with trapezoidal speed profiles."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def trapezoid_progress(t: np.ndarray, duration: float) -> np.ndarray:
    """Normalised progress u(t) ∈ [0, 1] of a symmetric trapezoid that lasts ``duration``.

    The profile accelerates for the first quarter, cruises, and decelerates for
    the last quarter, so peak speed is 4/3 of the mean speed.
    """
    if duration <= 0.0:
        return np.ones_like(np.asarray(t, float))
    tau = np.clip(np.asarray(t, float) / duration, 0.0, 1.0)
    ta = 0.25
    v = 1.0 / (1.0 - ta)  # cruise speed in u per unit tau
    a = v / ta
    u = np.where(
        tau < ta,
        0.5 * a * tau**2,
        np.where(
            tau <= 1.0 - ta,
            0.5 * a * ta**2 + v * (tau - ta),
            1.0 - 0.5 * a * (1.0 - tau) ** 2,
        ),
    )
    return np.clip(u, 0.0, 1.0)


def cartesian_path(
    T_start: np.ndarray,
    T_goal: np.ndarray,
    v_max_m_s: float,
    a_max_m_s2: float,
    w_max_rad_s: float,
    alpha_max_rad_s2: float,
    dt_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Poses along the straight line T_start → T_goal, sampled every ``dt_s``.

    Position moves on the segment, orientation by slerp, both on one shared
    progress profile whose duration satisfies the linear and angular limits
    (the fixed-shape profile peaks at 4/3 of its mean speed and 16/3 of its
    mean acceleration-per-duration², which the duration accounts for).

    Returns:
        times_s (N,) starting at 0 and ending at the duration, and poses (N,4,4).
    """
    p0, p1 = T_start[:3, 3], T_goal[:3, 3]
    dist = float(np.linalg.norm(p1 - p0))
    rots = Rotation.from_matrix(np.stack([T_start[:3, :3], T_goal[:3, :3]]))
    angle = float((rots[0].inv() * rots[1]).magnitude())
    duration = max(
        _profile_duration(dist, v_max_m_s, a_max_m_s2),
        _profile_duration(angle, w_max_rad_s, alpha_max_rad_s2),
    )
    n = max(2, int(math.ceil(duration / dt_s)) + 1)
    times = np.linspace(0.0, duration, n)
    u = trapezoid_progress(times, duration)
    slerp = Slerp([0.0, 1.0], rots)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, 3] = p0 + u[:, None] * (p1 - p0)
    poses[:, :3, :3] = slerp(u).as_matrix()
    return times, poses


def _profile_duration(distance: float, v_max: float, a_max: float) -> float:
    # For the fixed-shape profile: peak speed 4/3 · d/T ≤ v_max, peak
    # acceleration (16/3) · d/T² ≤ a_max.
    if distance <= 0.0:
        return 0.0
    return max(4.0 / 3.0 * distance / v_max, math.sqrt(16.0 / 3.0 * distance / a_max))
