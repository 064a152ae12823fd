"""Seed 001's patch augmentations: the label transforms agree with re-rendering the scene."""

import math

import numpy as np
import pytest

from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays
from binpick.perception.pose_labels import position_from_coefficients
from binpick.perception.pose_symmetries import (
    OCCLUSION_SYMMETRIES,
    SYMMETRIES,
    PatchSymmetry,
    apply_to_patch,
    transform_normal,
    transform_position,
)
from binpick.synth.pose_augment import augment_occlusion_sample, augment_pose_sample

N = 64  # the patch is the whole image of a camera whose principal point is its centre
INTR = CameraIntrinsics(N, N, 200.0, 200.0, (N - 1) / 2, (N - 1) / 2)
BOX = (0, 0, N, N)
TILT, AZIMUTH = math.radians(30), math.radians(35)
NORMAL = np.array([math.sin(TILT) * math.cos(AZIMUTH), math.sin(TILT) * math.sin(AZIMUTH), -math.cos(TILT)])
COEFFS = np.array([0.5 * N, 36.0, 27.0])  # depth 0.5 m; origin right of and below the box centre


def render(normal: np.ndarray, coeffs: np.ndarray) -> np.ndarray:
    """Ray-cast a disc (radius 5 cm, value 100) at the label's position with the label's normal,
    and a ball (radius 1.2 cm, value 255) 3 cm along the normal: the ball shows the tilt's direction."""
    p = position_from_coefficients(coeffs, INTR, BOX)
    jj, ii = np.meshgrid(np.arange(N, dtype=float), np.arange(N, dtype=float))
    rays = pixels_to_rays(np.column_stack([jj.ravel(), ii.ravel()]), INTR, undistort=False)
    hit = rays * ((normal @ p) / (rays @ normal))[:, None]
    disc = np.linalg.norm(hit - p, axis=1) <= 0.05
    q = p + 0.03 * normal
    unit = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    ball = np.linalg.norm(q - (unit @ q)[:, None] * unit, axis=1) <= 0.012
    img = np.where(ball, 255, np.where(disc, 100, 0)).astype(np.uint8)
    return img.reshape(N, N)


def test_rotated_and_flipped_patch_equals_rerendered_label():
    base = render(NORMAL, COEFFS)
    assert np.count_nonzero(base == 100) > 500 and np.count_nonzero(base == 255) > 50
    samples = augment_pose_sample(base, NORMAL, COEFFS, box_size_px=N)
    assert [s.symmetry for s in samples] == list(SYMMETRIES) and samples[0].symmetry == PatchSymmetry()
    for s in samples:
        np.testing.assert_array_equal(s.patch, render(s.normal, s.position), err_msg=str(s.symmetry))
        assert s.position[0] == COEFFS[0] and s.normal[2] == NORMAL[2]
    assert len({s.patch.tobytes() for s in samples}) == 8  # every element gives a different picture


def test_hand_worked_signs():
    g = PatchSymmetry(1, False)  # np.rot90: right → up
    np.testing.assert_array_equal(transform_normal(g, [1.0, 2.0, 3.0]), [2.0, -1.0, 3.0])
    np.testing.assert_array_equal(transform_normal(PatchSymmetry(0, True), [1.0, 2.0, 3.0]), [-1.0, 2.0, 3.0])
    # origin right of centre (a = +10, b = 0) ends above the centre: (a, b) = (0, +10), y up
    np.testing.assert_array_equal(transform_position(g, [5.0, 42.0, 32.0], 64), [5.0, 32.0, 42.0])
    # a wrongly signed rotation of the normal gives a different picture
    base = render(NORMAL, COEFFS)
    wrong = np.array([-NORMAL[1], NORMAL[0], NORMAL[2]])
    assert not np.array_equal(apply_to_patch(g, base), render(wrong, transform_position(g, COEFFS, N)))
    np.testing.assert_array_equal(apply_to_patch(PatchSymmetry(2, True), base), base[::-1])  # upside down


def _two_discs(left_on_top: bool | None) -> np.ndarray:
    """32×32 patch: discs at u = 10 and u = 21; the top one is 200, the lower one 100 where visible."""
    jj, ii = np.meshgrid(np.arange(32), np.arange(32))
    left = (jj - 10) ** 2 + (ii - 13) ** 2 <= 49
    right = (jj - 21) ** 2 + (ii - 18) ** 2 <= 49
    img = np.zeros((32, 32), np.uint8)
    if left_on_top is None:  # apart, neither on top
        img[(jj - 6) ** 2 + (ii - 13) ** 2 <= 16] = 150
        img[(jj - 25) ** 2 + (ii - 18) ** 2 <= 16] = 150
        return img
    top, low = (left, right) if left_on_top else (right, left)
    img[low], img[top] = 100, 200
    return img


def _label_of(img: np.ndarray) -> str:
    """The label read off the picture: the side of the top (200) disc's centroid."""
    if not np.any(img == 200):
        return "same"
    return "left" if np.nonzero(img == 200)[1].mean() < 15.5 else "right"


@pytest.mark.parametrize("left_on_top", [True, False, None])
def test_occlusion_labels_follow_the_picture(left_on_top):
    img = _two_discs(left_on_top)
    label = _label_of(img)
    assert label == {True: "left", False: "right", None: "same"}[left_on_top]
    out = augment_occlusion_sample(img, label)
    assert [g for g, _, _ in out] == list(OCCLUSION_SYMMETRIES)
    for g, patch, new_label in out:
        assert new_label == _label_of(patch), g
    assert [lab for _, _, lab in out] == ([label] * 4 if label == "same" else
                                          [label, _swap(label), label, _swap(label)])


def _swap(label: str) -> str:
    return {"left": "right", "right": "left"}[label]
