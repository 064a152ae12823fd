"""Label-correct augmentation of grasp patches (seed 003 §III-B): the eight symmetries of a square.

A grasp sample is a square patch centred on the grasp position, the tried
attitude (angle bin ``k``, :mod:`binpick.perception.grasp_angles`) and whether
it succeeded. Turning or mirroring the patch about its centre keeps the centre
(the grasp position) and the outcome (the same jaws on the same object) and
turns the attitude with the picture, so the label follows by a bin permutation.

Conventions
-----------
The symmetries are :class:`binpick.perception.pose_symmetries.PatchSymmetry`
``(quarter_turns=q, hflip=f)``: ``np.rot90(fliplr(patch) if f else patch, q)``,
on pixel offsets ``(u, v)`` (u right, v down) the matrix ``A = R^q · F^f`` of
:func:`~binpick.perception.pose_symmetries.symmetry_matrix`. The grasp angle ``θ`` is
the jaw-closing direction ``d = (cos θ, sin θ)`` in ``(u, v)``, from ``+u``
towards ``+v``, modulo ``π`` (:mod:`binpick.perception.grasp_angles`). The
transformed patch shows the jaws along ``A d``, so ``θ' = atan2((A d)_v, (A d)_u)``
modulo π (:func:`transform_grasp_angle`). In closed form:

* horizontal flip (``u → −u``): ``θ → π − θ``; vertical flip (``v → −v``): ``θ → −θ``,
  the same modulo π;
* any quarter turn (``q = 1`` maps ``(u, v) → (v, −u)``): ``θ → θ − q·π/2``, and
  since ``±π/2`` are equal modulo π, ``θ → θ + q·π/2`` too; 180° keeps ``θ``.

So ``θ' = s·θ + q·π/2`` with ``s = −1`` for a mirror, and with the centred bins
of ``grasp_angles`` (bin ``k`` at ``k · 10°``) every symmetry permutes the bins
exactly (:func:`transform_grasp_bin`): ``k' = (s·k + 9·q) mod 18`` — a flip maps
``k → (18 − k) mod 18``, a quarter turn shifts by 9.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from binpick.errors import ConfigError
from binpick.perception.grasp_angles import N_ANGLE_BINS, wrap_grasp_angle_rad
from binpick.perception.pose_symmetries import SYMMETRIES, PatchSymmetry, apply_to_patch, symmetry_matrix

__all__ = [
    "GRASP_SYMMETRIES", "augment_grasp_sample", "grasp_bin_permutation", "transform_grasp_angle",
    "transform_grasp_bin",
]

GRASP_SYMMETRIES: tuple[PatchSymmetry, ...] = SYMMETRIES
"""All eight symmetries of a square keep a grasp patch's label (up to the bin permutation)."""

_QUARTER = N_ANGLE_BINS // 2  # bins per 90° (18 is even, so a quarter turn is whole bins)


def _check_bins(k: ArrayLike) -> np.ndarray:
    kk = np.asarray(k)
    if kk.dtype == bool or not np.issubdtype(kk.dtype, np.integer):
        raise ConfigError(f"angle bins must be integers 0 … {N_ANGLE_BINS - 1}, got {kk.dtype} {kk.tolist()}")
    if kk.size and (kk.min() < 0 or kk.max() >= N_ANGLE_BINS):
        raise ConfigError(f"angle bins must be in 0 … {N_ANGLE_BINS - 1}, got {kk.tolist()}")
    return kk.astype(np.int64)


def transform_grasp_angle(g: PatchSymmetry, theta_rad: ArrayLike) -> float | np.ndarray:
    """Grasp angle(s) seen in the patch transformed by ``g``, in ``[0, π)`` (module docstring).

    Args:
        g: the symmetry applied to the patch (as :func:`~binpick.perception.pose_symmetries.apply_to_patch`).
        theta_rad: scalar or array of angles, radians (any range).

    Returns:
        ``float`` for a scalar input, else a float64 array of the input's shape.
    """
    a = np.asarray(theta_rad, dtype=np.float64)
    A = symmetry_matrix(g).astype(np.float64)
    du = A[0, 0] * np.cos(a) + A[0, 1] * np.sin(a)
    dv = A[1, 0] * np.cos(a) + A[1, 1] * np.sin(a)
    return wrap_grasp_angle_rad(np.arctan2(dv, du))


def grasp_bin_permutation(g: PatchSymmetry) -> np.ndarray:
    """``(18,)`` int64 ``p`` with ``p[k]`` the bin that bin ``k`` becomes under ``g``: ``(s·k + 9·q) mod 18``."""
    s = -1 if g.hflip else 1
    return (s * np.arange(N_ANGLE_BINS, dtype=np.int64) + _QUARTER * g.quarter_turns) % N_ANGLE_BINS


def transform_grasp_bin(g: PatchSymmetry, k: ArrayLike) -> int | np.ndarray:
    """Angle bin(s) of the patch transformed by ``g``: a flip maps ``k → (18 − k) mod 18``, a quarter turn
    adds 9, 180° keeps ``k``.

    Args:
        g: the symmetry applied to the patch.
        k: scalar or array of integer bins ``0 … 17``.

    Returns:
        ``int`` for a scalar input, else an int64 array of the input's shape.
    """
    kk = _check_bins(k)
    out = grasp_bin_permutation(g)[kk]
    return int(out) if kk.ndim == 0 else out


def augment_grasp_sample(patch: np.ndarray, angle_bin: int) -> list[tuple[PatchSymmetry, np.ndarray, int]]:
    """The eight ``(symmetry, patch, angle_bin)`` of one grasp sample, identity first (the outcome is kept)."""
    return [(g, apply_to_patch(g, patch), transform_grasp_bin(g, int(angle_bin))) for g in GRASP_SYMMETRIES]

