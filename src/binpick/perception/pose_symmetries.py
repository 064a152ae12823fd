"""The eight symmetries of a square patch and how each changes the patch's labels (seed 001 §4.2.1, §4.3).

The symmetries are the rotations by 0/90/180/270° and those combined with a
flip. The training augmentation (:mod:`binpick.synth.pose_augment`) and the
test-time averaging of the pose CNNs
(:meth:`binpick.perception.pose_estimate.PoseEstimator.predict_patches`) both
turn patches and labels with them.

Conventions
-----------
* A patch is an ``(N, N[, C])`` array, rows down. Pixel offsets from the patch
  centre are ``(u, v)``: u right (columns), v down (rows), as in
  :mod:`binpick.geometry.camera`.
* :class:`PatchSymmetry` ``(quarter_turns=k, hflip=f)`` is the image operation
  ``np.rot90(fliplr(patch) if f else patch, k)``: first mirror left-right, then
  rotate by ``k · 90°`` *counter-clockwise as displayed* (numpy's direction).
  On centre offsets it is the integer matrix ``A = R^k · F^f`` with
  ``R = [[0, 1], [-1, 0]]`` ((u, v) → (v, -u): right goes up) and
  ``F = diag(-1, 1)``. A vertical flip is ``(2, True)``.

Why the labels transform so (OpenCV camera: x right, y down, z forward)
-----------------------------------------------------------------------
Take the patch centred on the principal point with square pixels (the thesis's
augmentation assumes this; elsewhere it is the usual approximation). A pixel
offset ``(u, v)`` is the ray ``(u/f, v/f, 1)``, so moving image content by ``A``
is the same picture as the scene transformed by ``M = diag(A, 1)`` in the
camera frame: ``k = 1`` is a rotation of the scene about the optical axis,
``(X, Y, Z) → (Y, -X, Z)``; the flip is the mirror ``X → -X``, which maps a
rotationally symmetric part (a solid of revolution) onto a part of the same shape.

* The normal (eq 4.6: a difference of two points, a polar vector) maps like a
  point: ``n' = M n`` — k = 1 gives ``(n_x, n_y, n_z) → (n_y, -n_x, n_z)``;
  the flip ``n_x → -n_x``; ``n_z`` never changes.
* The depth does not change and a square box keeps its width, so ``k_d`` is
  unchanged. ``(x_bo, y_bo)`` is measured from the box's bottom-left corner
  with y *up* (:mod:`binpick.perception.pose_labels`): as an offset from the box
  centre, ``(a, b) = (x_bo - s/2, y_bo - s/2)`` is the pixel offset ``(u, v) = (a, -b)``,
  so ``(a', b') = S A S (a, b)`` with ``S = diag(1, -1)`` — k = 1 gives
  ``(a, b) → (-b, a)`` (counter-clockwise in the y-up box frame), the flip ``a → -a``.

Occlusion patches (A on the left, B on the right) allow only the symmetries that
keep the A–B axis horizontal (thesis: rotate 180°, flip upside-down, both = a
left-right flip). A symmetry with ``A[0, 0] = -1`` (180° rotation, left-right
flip) moves the left object to the right, so "left" ↔ "right"; one with
``A[0, 0] = +1`` (identity, upside-down flip) keeps each object on its side, so
the label stays. "same" never changes; which object lies on top is a depth fact
that no image-plane rotation or mirror alters.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from binpick.errors import ConfigError, ImageError, UnknownNameError
from binpick.perception.occlusion_pairs import OCCLUSION_LABELS

__all__ = [
    "PatchSymmetry", "SYMMETRIES", "OCCLUSION_SYMMETRIES", "symmetry_matrix", "compose_symmetries",
    "invert_symmetry", "apply_to_patch", "transform_normal", "transform_position", "transform_occlusion_label",
]

_R = np.array([[0, 1], [-1, 0]])
_F = np.diag([-1, 1])
_S = np.diag([1, -1])


@dataclass(frozen=True)
class PatchSymmetry:
    """``np.rot90(fliplr(patch) if hflip else patch, quarter_turns)``.

    Attributes:
        quarter_turns: 0–3, counter-clockwise as displayed (numpy's ``rot90`` direction).
        hflip: mirror left-right before rotating.
    """

    quarter_turns: int = 0
    hflip: bool = False

    def __post_init__(self) -> None:
        if self.quarter_turns not in (0, 1, 2, 3) or not isinstance(self.hflip, bool):
            raise ConfigError(f"PatchSymmetry needs quarter_turns in 0..3 and hflip a bool, got "
                              f"({self.quarter_turns!r}, {self.hflip!r})")


SYMMETRIES = tuple(PatchSymmetry(k, f) for f in (False, True) for k in range(4))
"""The eight symmetries of a square (thesis §4.2.1's 8-fold augmentation)."""
OCCLUSION_SYMMETRIES = (PatchSymmetry(0, False), PatchSymmetry(2, False), PatchSymmetry(2, True),
                        PatchSymmetry(0, True))
"""Identity, 180° rotation, upside-down flip, both (= left-right flip): thesis §4.3's 4-fold augmentation."""


def symmetry_matrix(g: PatchSymmetry) -> np.ndarray:
    """``(2, 2)`` int matrix ``A`` mapping a pixel offset ``(u, v)`` from the patch centre to its new offset."""
    return np.linalg.matrix_power(_R, g.quarter_turns) @ (_F if g.hflip else np.eye(2, dtype=int))


def _from_matrix(A: np.ndarray) -> PatchSymmetry:
    for g in SYMMETRIES:
        if np.array_equal(symmetry_matrix(g), A):
            return g
    raise AssertionError(f"{A.tolist()} is not a symmetry of the square")  # unreachable for products of A's


def compose_symmetries(g: PatchSymmetry, h: PatchSymmetry) -> PatchSymmetry:
    """``g ∘ h``: apply ``h`` first, then ``g``.

    ``apply_to_patch(g∘h, p) == apply_to_patch(g, apply_to_patch(h, p))``; matrices multiply as ``A_g A_h``.
    """
    return _from_matrix(symmetry_matrix(g) @ symmetry_matrix(h))


def invert_symmetry(g: PatchSymmetry) -> PatchSymmetry:
    """The symmetry that undoes ``g``."""
    return _from_matrix(np.round(np.linalg.inv(symmetry_matrix(g))).astype(int))


def apply_to_patch(g: PatchSymmetry, patch: np.ndarray) -> np.ndarray:
    """``(N, N[, C])`` patch transformed by ``g`` (contiguous copy); ``ImageError`` unless square."""
    if patch.ndim not in (2, 3) or patch.shape[0] != patch.shape[1]:
        raise ImageError(f"patch must be a square (N, N) or (N, N, C) array, got {patch.shape}: "
                         "crop the detection box to a square first")
    return np.ascontiguousarray(np.rot90(np.fliplr(patch) if g.hflip else patch, g.quarter_turns))


def transform_normal(g: PatchSymmetry, normal: Sequence[float] | np.ndarray) -> np.ndarray:
    """``(3,)`` normal (camera frame, OpenCV axes) of the patch transformed by ``g``: ``diag(A, 1) · n``."""
    n = np.asarray(normal, dtype=np.float64)
    if n.shape != (3,):
        raise ValueError(f"normal must have shape (3,), got {n.shape}")
    return np.concatenate([symmetry_matrix(g) @ n[:2], n[2:]])


def transform_position(g: PatchSymmetry, coefficients: Sequence[float] | np.ndarray,
                       box_size_px: float) -> np.ndarray:
    """Position coefficients ``(k_d, x_bo, y_bo)`` of the patch transformed by ``g``.

    Args:
        g: the symmetry.
        coefficients: ``(3,)`` ``k_d`` (m·px) and ``x_bo, y_bo`` (px, box frame with y up).
        box_size_px: side of the square detection box in the full image, pixels
            (the unit of ``x_bo, y_bo``; not the resized patch size).

    Returns:
        ``(3,)`` ``(k_d, x_bo', y_bo')``: ``k_d`` unchanged, the offset from the box
        centre mapped by ``S A S`` (module docstring).
    """
    c = np.asarray(coefficients, dtype=np.float64)
    if c.shape != (3,):
        raise ValueError(f"coefficients must have shape (3,) (k_d, x_bo, y_bo), got {c.shape}")
    if not box_size_px > 0:
        raise ValueError(f"box_size_px must be positive, got {box_size_px}")
    half = box_size_px / 2.0
    ab = _S @ symmetry_matrix(g) @ _S @ (c[1:] - half)
    return np.concatenate([c[:1], ab + half])


def transform_occlusion_label(g: PatchSymmetry, label: str) -> str:
    """Occlusion label of the patch transformed by ``g`` (module docstring: "left" ↔ "right" iff A[0,0] = -1).

    Raises:
        UnknownNameError: ``label`` is not one of
            :data:`~binpick.perception.occlusion_pairs.OCCLUSION_LABELS`.
        ConfigError: ``g`` is a 90° rotation (it would put A and B above each other).
    """
    if label not in OCCLUSION_LABELS:
        raise UnknownNameError("occlusion label", label, OCCLUSION_LABELS)
    A = symmetry_matrix(g)
    if A[0, 1] != 0:
        raise ConfigError(f"{g} turns the A–B axis vertical; occlusion patches allow only "
                          f"OCCLUSION_SYMMETRIES {OCCLUSION_SYMMETRIES}")
    if label == "same" or A[0, 0] == 1:
        return label
    return "right" if label == "left" else "left"
