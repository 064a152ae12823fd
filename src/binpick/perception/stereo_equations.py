"""Depth of a matched point in a binocular pair: seed 000 eq (19)–(24).

Image coordinates ``X, Y`` are *ideal* (undistorted) pixels measured from the
principal point, ``X = u − c_x`` and ``Y = v − c_y``; focal lengths are in pixels.
The left camera frame is the reference (eq 19); a left-frame point ``P`` is
``R·P + t`` in the right camera frame (eq 21).

The printed eq (23) has two typos, fixed here: its first denominator reads
``r_l`` where the derivation gives ``r_7``, and its second form repeats ``t_x``
and ``r_3`` where the derivation gives ``t_y`` and ``r_6``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["depth_parallel", "point_parallel", "depth_general", "point_general", "is_parallel_pair"]


def depth_parallel(X_l: float, X_r: float, f_px: float, baseline_m: float) -> float:
    """Eq (24): ``z = B·f / d`` with disparity ``d = X_l − X_r`` (pixels); metres.

    Raises:
        ValueError: when the disparity is not positive (the point would lie behind the pair).
    """
    d = X_l - X_r
    if d <= 0:
        raise ValueError(f"disparity {d:.3f} px must be positive (is the pair left/right swapped?)")
    return baseline_m * f_px / d


def point_parallel(X_l: float, Y_l: float, X_r: float, f_px: float, baseline_m: float) -> np.ndarray:
    """Eq (24): ``(x, y, z) = (B·X_l/d, B·Y_l/d, B·f/d)`` in the left camera frame, metres."""
    z = depth_parallel(X_l, X_r, f_px, baseline_m)
    return np.array([X_l * z / f_px, Y_l * z / f_px, z])


def depth_general(X_l: float, Y_l: float, X_r: float, Y_r: float, f_l: float, f_r: float,
                  R_right_left: np.ndarray, t_right_left: np.ndarray) -> float:
    """Eq (23): depth ``z`` in the left frame for any relative pose of the pair; metres.

    Both forms of eq (23) (from the right image's X and from its Y) are
    evaluated; the one with the larger denominator is better conditioned and is used.
    """
    R = np.asarray(R_right_left, float).reshape(3, 3)
    t = np.asarray(t_right_left, float).reshape(3)
    (r1, r2, r3), (r4, r5, r6), (r7, r8, r9) = R
    third = r7 * X_l + r8 * Y_l + f_l * r9
    den_x = X_r * third - f_r * (r1 * X_l + r2 * Y_l + f_l * r3)
    den_y = Y_r * third - f_r * (r4 * X_l + r5 * Y_l + f_l * r6)
    if abs(den_x) >= abs(den_y):
        num, den = f_l * (f_r * t[0] - X_r * t[2]), den_x
    else:
        num, den = f_l * (f_r * t[1] - Y_r * t[2]), den_y
    if abs(den) < 1e-12:
        raise ValueError("the two rays are parallel: no depth (zero disparity)")
    z = num / den
    if z <= 0:
        raise ValueError(f"the rays meet behind the cameras (z = {z:.3f} m): check the pair's extrinsics")
    return float(z)


def point_general(X_l: float, Y_l: float, X_r: float, Y_r: float, f_l: float, f_r: float,
                  R_right_left: np.ndarray, t_right_left: np.ndarray) -> np.ndarray:
    """Eq (23): ``(x, y, z) = (z·X_l/f_l, z·Y_l/f_l, z)`` in the left camera frame, metres."""
    z = depth_general(X_l, Y_l, X_r, Y_r, f_l, f_r, R_right_left, t_right_left)
    return np.array([z * X_l / f_l, z * Y_l / f_l, z])


def is_parallel_pair(R_right_left: np.ndarray, t_right_left: np.ndarray, tol_rad: float = 1e-3,
                     tol_m: float = 1e-4) -> bool:
    """Whether eq (24)'s assumptions hold: ``R = I`` and ``t_y = t_z = 0`` (within tolerances)."""
    R = np.asarray(R_right_left, float)
    angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))
    t = np.asarray(t_right_left, float)
    return bool(angle <= tol_rad and abs(t[1]) <= tol_m and abs(t[2]) <= tol_m and t[0] < 0)
