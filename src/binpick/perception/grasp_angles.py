"""Grasp-attitude discretisation of seed 003 (§III-B, §IV-B): 18 angle bins of 10°.

The pose-estimation network of §III-B scores every sampled patch at ``180/θ``
grasp attitudes, an ``(180/θ)``-way binary classification; §IV-B sets the step
``θ = 10°``, so :data:`N_ANGLE_BINS` ``= 18``. At inference (end of §III-B) the
grasp is the (patch, attitude) with the highest score: :func:`best_grasp`.

Angle convention
----------------
* ``theta_rad`` is the direction in which the parallel jaws close, in the image
  plane, measured from the image's ``+u`` axis (columns, right) towards ``+v``
  (rows, down). In the OpenCV camera frame of :mod:`binpick.geometry.camera`
  (x right, y down, z forward) that is a right-handed rotation about the optical
  axis ``+z``, i.e. the tool's yaw about the viewing direction (§III-C: the
  gripper's z axis is kept perpendicular to the image plane).
* A parallel-jaw grasp at ``θ`` equals the one at ``θ + π`` (Fig. 2: the attitude
  "ranges from 0° to 180°, whose period is 180°"), so every angle is taken
  modulo ``π``.

Bins are *centred* on the network's attitudes ``k · 10°`` (``k = 0 … 17``): bin
``k`` covers ``[k·10° − 5°, k·10° + 5°)`` modulo 180°, so bin 0 holds
``[175°, 180°) ∪ [0°, 5°)``. Centred bins make :func:`bin_to_angle` return the
attitude the network was asked about (``0°`` and ``90°`` exactly), keep the
quantisation error at most 5° and treat the wrap at 180° like any other edge.
Angles exactly on a bin edge go to the upper bin, up to floating-point rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from binpick.errors import ConfigError

__all__ = [
    "ANGLE_STEP_RAD",
    "N_ANGLE_BINS",
    "GraspChoice",
    "angle_difference_rad",
    "angle_to_bin",
    "best_grasp",
    "ranked_grasps",
    "bin_to_angle",
    "wrap_grasp_angle_rad",
]

N_ANGLE_BINS = 18
ANGLE_STEP_RAD = math.pi / N_ANGLE_BINS  # 10°


def _finite_angles(theta_rad: ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(theta_rad, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be finite angles in radians, got {np.asarray(theta_rad).tolist()}")
    return a


def _out(a: np.ndarray, scalar: bool) -> float | int | np.ndarray:
    return a.item() if scalar else a


def wrap_grasp_angle_rad(theta_rad: ArrayLike) -> float | np.ndarray:
    """Any real grasp angle(s) wrapped into ``[0, π)`` radians (the 180° period of a parallel-jaw grasp).

    Args:
        theta_rad: scalar or array of finite angles, radians.

    Returns:
        ``float`` for a scalar input, else a float64 array of the input's shape.
    """
    a = _finite_angles(theta_rad, "theta_rad")
    w = np.mod(a, math.pi)
    w = np.where(w >= math.pi, 0.0, w)  # mod of a tiny negative angle can round up to π
    return _out(w, a.ndim == 0)


def angle_to_bin(theta_rad: ArrayLike) -> int | np.ndarray:
    """Angle bin(s) ``0 … 17`` of grasp angle(s): the nearest attitude ``k · 10°`` modulo 180°.

    Args:
        theta_rad: scalar or array of finite angles in radians, any range
            (``θ``, ``θ + π`` and ``θ − π`` give the same bin).

    Returns:
        ``int`` for a scalar input, else an int64 array of the input's shape.
    """
    a = _finite_angles(theta_rad, "theta_rad")
    k = np.floor(np.mod(a, math.pi) / ANGLE_STEP_RAD + 0.5).astype(np.int64) % N_ANGLE_BINS
    return _out(k, a.ndim == 0)


def bin_to_angle(k: ArrayLike) -> float | np.ndarray:
    """Centre(s) of angle bin(s), ``k · 10°`` in radians, in ``[0, π)``.

    Args:
        k: scalar or array of integer bins in ``0 … 17``.

    Returns:
        ``float`` for a scalar input, else a float64 array of the input's shape.
    """
    kk = np.asarray(k)
    if kk.dtype == bool or not np.issubdtype(kk.dtype, np.integer):
        raise ConfigError(f"angle bins must be integers 0 … {N_ANGLE_BINS - 1}, got {kk.dtype} {kk.tolist()}")
    if kk.size and (kk.min() < 0 or kk.max() >= N_ANGLE_BINS):
        raise ConfigError(f"angle bins must be in 0 … {N_ANGLE_BINS - 1}, got {kk.tolist()}")
    return _out(kk.astype(np.float64) * ANGLE_STEP_RAD, kk.ndim == 0)


def angle_difference_rad(a_rad: ArrayLike, b_rad: ArrayLike) -> float | np.ndarray:
    """Smallest difference between grasp angles modulo ``π``, in ``[0, π/2]`` radians.

    179° and 1° differ by 2°; 0° and 90° by 90° (the largest possible). Broadcasts
    like numpy.

    Args:
        a_rad, b_rad: scalars or arrays of finite angles, radians.

    Returns:
        ``float`` when both inputs are scalars, else a float64 array.
    """
    a = _finite_angles(a_rad, "a_rad")
    b = _finite_angles(b_rad, "b_rad")
    d = np.mod(np.abs(a - b), math.pi)
    d = np.minimum(d, math.pi - d)
    return _out(np.clip(d, 0.0, math.pi / 2), d.ndim == 0)


@dataclass(frozen=True)
class GraspChoice:
    """The (patch, attitude) with the highest success score (§III-B, inference).

    Attributes:
        index: row of the chosen patch in ``scores`` / ``points_px``.
        angle_bin: its angle bin, ``0 … 17``.
        score: its score (likelihood of a successful grasp), as given.
        uv_px: ``(u, v)`` pixel of the grasp position (the patch centre).
        theta_rad: the bin's attitude, ``angle_bin · 10°`` in radians.
    """

    index: int
    angle_bin: int
    score: float
    uv_px: tuple[float, float]
    theta_rad: float


def ranked_grasps(scores: ArrayLike, points_px: ArrayLike, k: int) -> list[GraspChoice]:
    """The ``k`` best (patch, attitude) pairs by score, best first (ties in :func:`best_grasp`'s order);
    the first is :func:`best_grasp`'s. A planner walks down the list when the best is out of reach."""
    best_grasp(scores, points_px)  # checks the shapes and values
    s = np.asarray(scores, dtype=np.float64)
    p = np.asarray(points_px, dtype=np.float64)
    order = np.argsort(-s.reshape(-1), kind="stable")[:max(int(k), 1)]
    out = [GraspChoice(int(i), int(b), float(s[i, b]), (float(p[i, 0]), float(p[i, 1])), float(b * ANGLE_STEP_RAD))
           for i, b in (np.unravel_index(int(f), s.shape) for f in order)]
    return out


def best_grasp(scores: ArrayLike, points_px: ArrayLike) -> GraspChoice:
    """The grasp position and attitude with the highest network output over all patches and angles.

    Ties go to the first patch, then the smallest bin (``numpy.argmax`` order).

    Args:
        scores: ``(N, 18)`` finite scores (e.g. per-angle success probabilities), ``N >= 1``.
        points_px: ``(N, 2)`` ``(u, v)`` pixel of each patch centre.

    Returns:
        The :class:`GraspChoice`.
    """
    s = np.asarray(scores, dtype=np.float64)
    p = np.asarray(points_px, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != N_ANGLE_BINS or s.shape[0] < 1:
        raise ConfigError(f"scores must be (N, {N_ANGLE_BINS}) with N >= 1 (one row per patch, one column "
                          f"per 10° bin), got {s.shape}")
    if p.shape != (s.shape[0], 2):
        raise ConfigError(f"points_px must be (N, 2) (u, v) pixels with N = {s.shape[0]} rows like scores, "
                          f"got {p.shape}")
    if not np.all(np.isfinite(s)):
        raise ConfigError("scores contain NaN or inf: check the network output before choosing a grasp")
    i, k = np.unravel_index(int(np.argmax(s)), s.shape)
    return GraspChoice(int(i), int(k), float(s[i, k]), (float(p[i, 0]), float(p[i, 1])),
                       float(k * ANGLE_STEP_RAD))
