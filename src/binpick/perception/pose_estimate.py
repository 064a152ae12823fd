"""Seed 001 §4.2 at run time: a detection box and the two CNN outputs → the part's normal and position.

Pipeline per detection (thesis Fig. 4.1): cut the box out of the image
(:func:`crop_box_patch`, the same crop the training data used), run the normal
CNN and the position CNN on the 64×64 patch, and turn their outputs into the
part's pose with :func:`estimate_pose`.

Network outputs
---------------
* Normal CNN: ``(3,)`` the part normal (not necessarily unit; normalised here)
  in the *ray frame* of the box (:func:`box_ray_rotation`): the camera frame
  turned by the smallest rotation that takes the optical axis onto the viewing
  ray through the box centre. The thesis regresses the camera-frame normal of
  eq 4.6 directly, but the patch does not show where in the image it was cut,
  and a part seen off-axis looks like the same part seen on-axis with its
  normal turned by the ray's angle (15° on average, up to 29°, over the pose
  captures' views). On the 1,726-sample capture, the same network and
  schedule reached a mean validation error of 15.2° on the camera-frame target
  and 7.6° on the ray-frame one after 8 epochs (5.7° after 20); the
  camera-frame run's train loss was as high as its validation loss: the error
  is missing information, not overfitting. The ray frame
  is known from the box, so ``n_camera = R_camera_ray · n_ray`` is exact, and
  in it a rotation of the patch about its centre is a roll about the ray,
  which is what the 8-fold augmentation's label rule assumes
  (:mod:`binpick.perception.pose_symmetries`). The datasets keep the eq 4.6
  camera-frame label; the training loader turns it.
* Position CNN: ``(k_d, x_bo / w_b, y_bo / h_b)`` — ``k_d = d · w_b`` in m·px
  (eq 4.19) as in the thesis, but the box-frame pixel of the part origin
  ``(x_bo, y_bo)`` (eq 4.20, :mod:`binpick.perception.pose_labels`) *divided by
  the box size*. The thesis's ``x_bo, y_bo`` are image pixels, which a network
  that only sees the patch resized to 64×64 cannot know (the same patch comes
  from a 60-px box and from a 200-px one); the fraction of the box it can see.
  ``k_d`` needs no such change: it is ``w f / α`` (eq 4.13), a property of
  the patch. :data:`POSITION_OUTPUT` names the three values.

Frames and units: camera frame OpenCV (x right, y down, z forward), metres;
boxes ``(x, y, w, h)`` pixels in ``cv2.Rect`` meaning; the part "origin" is
the point the position labels were computed for (the pose captures use the
centre of the part's top face, where the suction cup goes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from binpick.errors import ImageError
from binpick.geometry.camera import CameraIntrinsics
from binpick.geometry.transforms import _check_T
from binpick.perception.pose_labels import as_box, position_from_coefficients

__all__ = [
    "POSITION_OUTPUT",
    "PoseEstimate",
    "PoseEstimator",
    "coefficients_from_target",
    "crop_box_patch",
    "estimate_pose",
    "intrinsics_from_label",
    "normal_angle_deg",
    "position_target",
    "square_box",
]

POSITION_OUTPUT = ("k_d_m_px", "x_bo_over_w", "y_bo_over_h")
"""What the position CNN predicts (module docstring)."""


def square_box(box: Sequence[float] | np.ndarray, scale: float = 1.0) -> np.ndarray:
    """``(4,)`` the square box with the same centre as ``box`` and side ``scale · max(w, h)`` (pixels).

    The pose CNNs' 8-fold augmentation and the HOG window assume square boxes.
    """
    x, y, w, h = as_box(box)
    if not scale > 0:
        raise ValueError(f"scale must be positive, got {scale}")
    s = scale * max(w, h)
    return np.array([x + (w - s) / 2.0, y + (h - s) / 2.0, s, s])


def crop_box_patch(image: np.ndarray, box: Sequence[float] | np.ndarray, size: int = 64
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The CNN input of one detection: the box rounded to whole pixels, cut out, resized to ``size``.

    Pixels outside the image repeat the border (a box may stick out of the image).
    Shrinking uses INTER_AREA, enlarging INTER_LINEAR (as the training loader resizes).

    Args:
        image: ``(H, W, C)`` or ``(H, W)`` image, uint8.
        box: ``(x, y, w, h)`` pixels.
        size: side of the square output, pixels (64 for the pose CNNs).

    Returns:
        ``(patch (size, size[, C]), box_used (4,) float64)``: ``box_used`` is the rounded box the
        patch shows; position labels and estimates must use it, not ``box``.
    """
    if image.ndim not in (2, 3) or image.shape[0] < 1 or image.shape[1] < 1:
        raise ImageError(f"image must be (H, W) or (H, W, C), got {image.shape}")
    if int(size) != size or size < 1:
        raise ValueError(f"size must be a positive integer number of pixels, got {size!r}")
    b = as_box(box)
    x, y = int(np.floor(b[0] + 0.5)), int(np.floor(b[1] + 0.5))
    w, h = max(1, int(np.floor(b[2] + 0.5))), max(1, int(np.floor(b[3] + 0.5)))
    H, W = image.shape[:2]
    pad = max(0, -x, -y, x + w - W, y + h - H)
    img = image
    if pad:
        img = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    crop = img[y + pad:y + pad + h, x + pad:x + pad + w]
    if crop.shape[:2] != (size, size):
        shrink = w >= size and h >= size
        crop = cv2.resize(crop, (int(size), int(size)), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    return np.ascontiguousarray(crop.reshape((int(size), int(size)) + image.shape[2:])), \
        np.array([x, y, w, h], dtype=np.float64)


def position_target(coefficients: Sequence[float] | np.ndarray, box: Sequence[float] | np.ndarray) -> np.ndarray:
    """Thesis coefficients ``(k_d, x_bo, y_bo)`` (m·px, px, px) → the position CNN's target
    ``(k_d, x_bo / w, y_bo / h)``."""
    c = np.asarray(coefficients, dtype=np.float64).reshape(3)
    _, _, w, h = as_box(box)
    return np.array([c[0], c[1] / w, c[2] / h])


def coefficients_from_target(target: Sequence[float] | np.ndarray, box: Sequence[float] | np.ndarray) -> np.ndarray:
    """Inverse of :func:`position_target`: ``(k_d, x_bo / w, y_bo / h)`` → ``(k_d, x_bo, y_bo)``."""
    t = np.asarray(target, dtype=np.float64).reshape(3)
    _, _, w, h = as_box(box)
    return np.array([t[0], t[1] * w, t[2] * h])


def box_ray_rotation(box: Sequence[float] | np.ndarray, intr: CameraIntrinsics) -> np.ndarray:
    """``(3, 3)`` ``R_camera_ray``: the smallest rotation turning the optical axis ``(0, 0, 1)`` onto the
    viewing ray through the box centre (lens distortion removed); its columns are the ray frame's axes
    in the camera frame (the identity for a box centred on the principal point)."""
    from binpick.geometry.camera import pixels_to_rays
    from binpick.geometry.transforms import rotation_about_axis

    x, y, w, h = as_box(box)
    r = pixels_to_rays(np.array([[x - 0.5 + w / 2.0, y - 0.5 + h / 2.0]]), intr)[0]
    r = r / np.linalg.norm(r)
    axis = np.array([-r[1], r[0], 0.0])  # (0, 0, 1) × r
    s = float(np.linalg.norm(axis))
    return np.eye(3) if s < 1e-12 else rotation_about_axis(axis / s, float(np.arctan2(s, r[2])))


def normal_angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(N,)`` angle in degrees between rows of ``(N, 3)`` vectors (each normalised first)."""
    a = np.asarray(a, np.float64).reshape(-1, 3)
    b = np.asarray(b, np.float64).reshape(-1, 3)
    na = a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-12)
    nb = b / np.maximum(np.linalg.norm(b, axis=1, keepdims=True), 1e-12)
    return np.degrees(np.arccos(np.clip(np.sum(na * nb, axis=1), -1.0, 1.0)))


@dataclass(frozen=True, eq=False)
class PoseEstimate:
    """The estimated pose of one detected part.

    Attributes:
        box: ``(4,)`` the (rounded) detection box the patch was cut from, pixels.
        coefficients: ``(3,)`` thesis position coefficients ``(k_d m·px, x_bo px, y_bo px)``.
        normal_camera: ``(3,)`` unit part normal, camera frame.
        p_camera_m: ``(3,)`` part origin, camera frame, metres.
        normal_base: ``(3,)`` unit part normal, base frame.
        p_base_m: ``(3,)`` part origin, base frame, metres.
    """

    box: np.ndarray
    coefficients: np.ndarray
    normal_camera: np.ndarray
    p_camera_m: np.ndarray
    normal_base: np.ndarray
    p_base_m: np.ndarray


def estimate_pose(normal_out: Sequence[float] | np.ndarray, position_out: Sequence[float] | np.ndarray,
                  box: Sequence[float] | np.ndarray, intr: CameraIntrinsics,
                  T_base_camera: np.ndarray) -> PoseEstimate:
    """A part's pose from the two CNN outputs for one detection box (eq 4.6, 4.14–4.17).

    Args:
        normal_out: ``(3,)`` normal CNN output (the box's ray frame, :func:`box_ray_rotation`; normalised here).
        position_out: ``(3,)`` position CNN output ``(k_d, x_bo / w, y_bo / h)`` (module docstring).
        box: ``(x, y, w, h)`` the box the patch was cut from (``crop_box_patch``'s ``box_used``).
        intr: intrinsics of the image the box is in (its distortion is removed).
        T_base_camera: ``(4, 4)`` camera pose in the base frame when the image was taken.

    Raises:
        ValueError: the normal output is zero, or ``k_d`` is not positive.
    """
    n = np.asarray(normal_out, np.float64).reshape(3)
    norm = np.linalg.norm(n)
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"the normal CNN output {n.tolist()} has no direction")
    b = as_box(box)
    n = box_ray_rotation(b, intr) @ (n / norm)
    coeff = coefficients_from_target(position_out, b)
    if not coeff[0] > 0:
        raise ValueError(f"the position CNN gave k_d = {coeff[0]:.4g} m·px, which puts the part behind the camera: "
                         "the model is untrained or the patch shows no part (check the detection)")
    p = position_from_coefficients(coeff, intr, b)
    T = _check_T(T_base_camera, "T_base_camera")
    return PoseEstimate(b, coeff, n, p, T[:3, :3] @ n, T[:3, :3] @ p + T[:3, 3])


class PoseEstimator:
    """The normal and position CNNs of seed 001, loaded for inference (onnxruntime).

    ``PoseEstimator.load(normal_dir, position_dir)``; ``estimate(image, boxes, intr, T_base_camera)``
    → one :class:`PoseEstimate` per box.
    """

    def __init__(self, normal: Any, position: Any, tta: bool = True) -> None:
        self.normal = normal
        self.position = position
        self.tta = tta
        shape = normal.input_shape or (3, 64, 64)
        self.patch_px = int(shape[1])

    @classmethod
    def load(cls, normal_dir: Path, position_dir: Path, threads: int = 1, tta: bool = True) -> PoseEstimator:
        from binpick.models.predictor import Predictor

        return cls(Predictor.load(Path(normal_dir), threads=threads), Predictor.load(Path(position_dir), threads=threads),
                   tta)

    def predict_patches(self, patches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(N, S, S, 3)`` uint8 patches → ``(normal (N, 3), position (N, 3))`` network outputs.

        With ``tta`` each patch also goes through the networks turned and mirrored by the eight
        symmetries the training augmentation used, each output is mapped back by the inverse label
        transform (:mod:`binpick.perception.pose_symmetries`) and the eight are averaged (normals as unit
        vectors): the estimate no longer depends on how the detector's box happened to frame the
        part, which alone moved single estimates by several degrees from one aligning view to the next.
        """
        from binpick.perception.pose_symmetries import SYMMETRIES, apply_to_patch

        groups = SYMMETRIES if self.tta else SYMMETRIES[:1]
        batch = [apply_to_patch(g, p) for g in groups for p in patches]
        x = self.normal.prepare(batch)
        xp = x if self.position.input_size == self.normal.input_size else self.position.prepare(batch)
        n_out = np.asarray(self.normal(x), np.float64).reshape(len(groups), len(patches), 3)
        p_out = np.asarray(self.position(xp), np.float64).reshape(len(groups), len(patches), 3)
        return _average_back(groups, n_out, p_out)

    def estimate(self, image: np.ndarray, boxes: np.ndarray | Sequence[Sequence[float]], intr: CameraIntrinsics,
                 T_base_camera: np.ndarray) -> list[PoseEstimate]:
        """Poses of the parts in ``boxes`` (``(N, 4)`` pixels) of ``image`` (``(H, W, 3)`` RGB uint8)."""
        boxes = np.asarray(boxes, np.float64).reshape(-1, 4)
        if not len(boxes):
            return []
        cut = [crop_box_patch(image, b, self.patch_px) for b in boxes]
        normals, positions = self.predict_patches(np.stack([c[0] for c in cut]))
        return [estimate_pose(n, p, c[1], intr, T_base_camera) for n, p, c in zip(normals, positions, cut)]


def _average_back(groups, normals: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(G, N, 3)`` outputs on transformed patches → ``(N, 3)`` each, mapped back and averaged."""
    from binpick.perception.pose_symmetries import invert_symmetry, transform_normal, transform_position

    n_acc, p_acc = np.zeros(normals.shape[1:]), np.zeros(positions.shape[1:])
    for g, n_g, p_g in zip(groups, normals, positions):
        inv = invert_symmetry(g)
        for i in range(n_g.shape[0]):
            n = transform_normal(inv, n_g[i])
            n_acc[i] += n / max(np.linalg.norm(n), 1e-12)
            p_acc[i] += transform_position(inv, p_g[i], 1.0)  # x, y are box fractions: a unit box
    return n_acc / len(groups), p_acc / len(groups)


def intrinsics_from_label(label: dict[str, Any]) -> CameraIntrinsics:
    """The :class:`CameraIntrinsics` stored in a pose-capture label line."""
    d = label["intrinsics"]
    return CameraIntrinsics(d["width"], d["height"], d["fx"], d["fy"], d["cx"], d["cy"], tuple(d["dist"]))
