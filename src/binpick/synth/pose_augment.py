"""Seed 001's label-preserving augmentations of square patches (§4.2.1, §4.3).

Each sample is turned and mirrored by the symmetries of
:mod:`binpick.perception.pose_symmetries` (its docstring gives the conventions
and why the labels transform as they do): the eight of a square for a pose
patch (normal, camera frame; position coefficients ``(k_d m·px, x_bo px, y_bo px)``),
the four that keep the A–B axis horizontal for an occlusion patch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from binpick.perception.pose_symmetries import (
    OCCLUSION_SYMMETRIES,
    SYMMETRIES,
    PatchSymmetry,
    apply_to_patch,
    transform_normal,
    transform_occlusion_label,
    transform_position,
)

__all__ = ["PoseSample", "augment_pose_sample", "augment_occlusion_sample"]


@dataclass(frozen=True, eq=False)
class PoseSample:
    """One augmented pose sample: ``patch`` ``(N, N[, C])``, ``normal`` ``(3,)`` camera frame,
    ``position`` ``(3,)`` ``(k_d m·px, x_bo px, y_bo px)``, and the ``symmetry`` that made it."""

    symmetry: PatchSymmetry
    patch: np.ndarray
    normal: np.ndarray
    position: np.ndarray


def augment_pose_sample(patch: np.ndarray, normal: Sequence[float] | np.ndarray,
                        coefficients: Sequence[float] | np.ndarray, box_size_px: float) -> list[PoseSample]:
    """The eight samples of thesis §4.2.1 (rotations by 0/90/180/270°, each also flipped), identity first."""
    return [PoseSample(g, apply_to_patch(g, patch), transform_normal(g, normal),
                       transform_position(g, coefficients, box_size_px)) for g in SYMMETRIES]


def augment_occlusion_sample(patch: np.ndarray, label: str) -> list[tuple[PatchSymmetry, np.ndarray, str]]:
    """The four samples of thesis §4.3 as ``(symmetry, patch, label)``, identity first."""
    return [(g, apply_to_patch(g, patch), transform_occlusion_label(g, label)) for g in OCCLUSION_SYMMETRIES]
