"""Seed 001 run-time pose: box crop, network outputs → normal and position in camera and base frames."""

import numpy as np
import pytest

from binpick.geometry.camera import CameraIntrinsics, pixels_to_rays
from binpick.geometry.transforms import make_T, rotation_about_axis
from binpick.perception.pose_estimate import (
    box_ray_rotation,
    coefficients_from_target,
    crop_box_patch,
    estimate_pose,
    normal_angle_deg,
    position_target,
    square_box,
)
from binpick.perception.pose_labels import position_coefficients

INTR = CameraIntrinsics(640, 480, 514.7, 514.7, 319.5, 239.5, (-0.1, 0.03, 0.0, 0.0, 0.0))


def test_square_box_keeps_the_centre():
    np.testing.assert_allclose(square_box([10, 20, 30, 50]), [0, 20, 50, 50])
    np.testing.assert_allclose(square_box([10, 20, 30, 50], 1.2), [-5, 15, 60, 60])


def test_crop_rounds_the_box_and_repeats_the_border_outside_the_image():
    img = np.arange(12 * 10 * 3, dtype=np.uint8).reshape(12, 10, 3)
    patch, used = crop_box_patch(img, [2.4, 3.6, 4.2, 3.8], size=4)
    np.testing.assert_array_equal(used, [2, 4, 4, 4])
    np.testing.assert_array_equal(patch, img[4:8, 2:6])
    patch, used = crop_box_patch(img, [-2, -1, 4, 4], size=4)
    np.testing.assert_array_equal(patch[0, 0], img[0, 0])
    np.testing.assert_array_equal(patch[3, 3], img[2, 1])
    assert crop_box_patch(img, [0, 0, 8, 8], size=4)[0].shape == (4, 4, 3)


def test_true_outputs_give_back_the_pose_in_both_frames():
    p = np.array([0.05, -0.03, 0.4])
    n = np.array([0.2, -0.1, -1.0]) / np.linalg.norm([0.2, -0.1, -1.0])
    box = [250.0, 130.0, 120.0, 120.0]
    target = position_target(position_coefficients(p, INTR, box), box)
    np.testing.assert_allclose(coefficients_from_target(target, box), position_coefficients(p, INTR, box))
    T = make_T(rotation_about_axis(np.array([1.0, 0.2, 0.0]), 2.9), np.array([0.45, 0.02, 0.7]))
    R = box_ray_rotation(box, INTR)  # the normal CNN predicts in the box's ray frame
    ray = R[:, 2]
    np.testing.assert_allclose(ray / ray[2], pixels_to_rays(np.array([[309.5, 189.5]]), INTR)[0], atol=1e-9)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    e = estimate_pose(3 * R.T @ n, target, box, INTR, T)
    np.testing.assert_allclose(e.p_camera_m, p, atol=1e-9)
    np.testing.assert_allclose(e.normal_camera, n, atol=1e-12)
    np.testing.assert_allclose(e.p_base_m, T[:3, :3] @ p + T[:3, 3], atol=1e-9)
    np.testing.assert_allclose(e.normal_base, T[:3, :3] @ n, atol=1e-12)
    with pytest.raises(ValueError, match="no direction"):
        estimate_pose([0, 0, 0], target, box, INTR, T)


def test_normal_angle():
    np.testing.assert_allclose(normal_angle_deg([[0, 0, 2], [1, 0, 0]], [[0, 1, 1], [-1, 0, 0]]), [45, 180])


def test_the_ray_frame_is_the_camera_frame_at_the_principal_point():
    np.testing.assert_allclose(box_ray_rotation([259.5, 179.5, 121, 121], INTR), np.eye(3), atol=1e-12)


def test_symmetry_averaging_maps_each_output_back():
    from binpick.perception.pose_estimate import _average_back
    from binpick.perception.pose_symmetries import SYMMETRIES, transform_normal, transform_position

    n_true = np.array([0.3, -0.2, 0.93])
    p_true = np.array([25.0, 0.62, 0.41])  # k_d, x_bo / w, y_bo / h
    # what an equivariant network answers on each transformed patch: the transformed labels
    normals = np.array([[transform_normal(g, n_true)] for g in SYMMETRIES])
    positions = np.array([[transform_position(g, p_true, 1.0)] for g in SYMMETRIES])
    n, p = _average_back(SYMMETRIES, normals, positions)
    np.testing.assert_allclose(n[0] / np.linalg.norm(n[0]), n_true / np.linalg.norm(n_true), atol=1e-12)
    np.testing.assert_allclose(p[0], p_true, atol=1e-12)
