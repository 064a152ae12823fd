"""Seed 001's pose labels: the normal in the camera frame and the position coefficients."""

import math

import numpy as np
import pytest

from binpick.geometry.camera import CameraIntrinsics, project_points
from binpick.geometry.transforms import R_TOOL_DOWN, make_T, rotation_about_axis
from binpick.perception.pose_labels import (
    box_center_px,
    part_in_camera,
    part_normal_in_camera,
    position_coefficients,
    position_from_coefficients,
)

PINHOLE = CameraIntrinsics(640, 480, 500.0, 500.0, 319.5, 239.5)
DISTORTED = CameraIntrinsics(640, 480, 600.0, 602.0, 322.4, 236.9, (-0.28, 0.09, 0.0012, -0.0009, -0.015))
# camera 1 m above the base origin looking straight down (+z_cam = -z_base, +x_cam = +x_base)
T_BASE_CAMERA = make_T(R_TOOL_DOWN, np.array([0.0, 0.0, 1.0]))


def test_flat_part_under_a_downward_camera_has_normal_minus_z():
    T_base_part = make_T(np.eye(3), np.array([0.1, 0.2, 0.0]))
    np.testing.assert_allclose(part_normal_in_camera(T_BASE_CAMERA, T_base_part), [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(part_in_camera(T_BASE_CAMERA, T_base_part)[:3, 3], [0.1, -0.2, 1.0], atol=1e-15)


def test_tilted_part_by_known_angle():
    theta = math.radians(25)
    # tilted about base x: up = Rx(θ) e_z = (0, -sin θ, cos θ) in the base, camera y is base -y
    T_base_part = make_T(rotation_about_axis(np.array([1.0, 0, 0]), theta), np.zeros(3))
    n = part_normal_in_camera(T_BASE_CAMERA, T_base_part)
    np.testing.assert_allclose(n, [0.0, math.sin(theta), -math.cos(theta)], atol=1e-15)
    # tilted about base y by −θ: up = (−sin θ, 0, cos θ) → camera (−sin θ, 0, −cos θ)
    T_base_part = make_T(rotation_about_axis(np.array([0, 1.0, 0]), -theta), np.zeros(3))
    np.testing.assert_allclose(part_normal_in_camera(T_BASE_CAMERA, T_base_part),
                               [-math.sin(theta), 0.0, -math.cos(theta)], atol=1e-15)


def test_up_axis_parameter_and_camera_pose():
    # a part whose "up" is its own +y, turned so that +y_part = +z_base; the camera also tilted
    T_base_part = make_T(rotation_about_axis(np.array([1.0, 0, 0]), math.pi / 2), np.zeros(3))
    n = part_normal_in_camera(T_BASE_CAMERA, T_base_part, up_axis_part=(0, 3.0, 0))
    np.testing.assert_allclose(n, [0, 0, -1], atol=1e-15)
    tilt = math.radians(10)
    T_cam = make_T(R_TOOL_DOWN @ rotation_about_axis(np.array([0, 1.0, 0]), tilt), np.array([0, 0, 1.0]))
    n = part_normal_in_camera(T_cam, make_T(np.eye(3), np.zeros(3)))
    assert np.linalg.norm(n) == pytest.approx(1.0)
    assert math.acos(-n[2]) == pytest.approx(tilt)
    with pytest.raises(ValueError, match="non-zero"):
        part_normal_in_camera(T_cam, np.eye(4), up_axis_part=(0, 0, 0))


def test_position_coefficients_hand_worked():
    p = np.array([0.1, -0.05, 1.0])  # projects to (u, v) = (369.5, 214.5)
    box = (340, 190, 60, 50)  # edges u ∈ [339.5, 399.5], v ∈ [189.5, 239.5]; bottom-left (339.5, 239.5)
    np.testing.assert_allclose(position_coefficients(p, PINHOLE, box), [60.0, 30.0, 25.0], atol=1e-12)
    # eq 4.20 literally: x_bo = x f / d − x_ib, image coordinates from the principal point, y up
    x_ib, y_ib = (340 - 0.5) - PINHOLE.cx, -((190 + 50 - 0.5) - PINHOLE.cy)
    k_d, x_bo, y_bo = position_coefficients(p, PINHOLE, box)
    assert x_bo == pytest.approx(p[0] * 500 / p[2] - x_ib)
    assert y_bo == pytest.approx(-p[1] * 500 / p[2] - y_ib)
    np.testing.assert_allclose(position_from_coefficients([60.0, 30.0, 25.0], PINHOLE, box), p, atol=1e-15)
    # the same part twice as far in a box half as wide: same k_d (eq 4.13)
    k2 = position_coefficients(2 * p, PINHOLE, (350, 200, 30, 25))[0]
    assert k2 == pytest.approx(k_d)


@pytest.mark.parametrize("intr", [PINHOLE, DISTORTED], ids=["pinhole", "distorted"])
def test_label_inverse_round_trip(intr):
    rng = np.random.default_rng(7)
    for _ in range(50):
        p = rng.uniform([-0.3, -0.2, 0.4], [0.3, 0.2, 1.5])
        uv = project_points(p[None], intr)[0]
        w, h = rng.uniform(30, 120), rng.uniform(30, 120)
        box = (uv[0] + 0.5 - rng.uniform(0, w), uv[1] + 0.5 - rng.uniform(0, h), w, h)
        c = position_coefficients(p, intr, box)
        assert 0 <= c[1] <= box[2] and 0 <= c[2] <= box[3]  # inside the box: inside [0, w] × [0, h]
        np.testing.assert_allclose(position_from_coefficients(c, intr, box), p, atol=1e-9)


def test_box_centre_and_errors():
    np.testing.assert_allclose(box_center_px((0, 0, 64, 64)), [31.5, 31.5])
    box = (0, 0, 64, 64)
    with pytest.raises(ValueError, match="z > 0"):
        position_coefficients([0, 0, -1.0], PINHOLE, box)
    with pytest.raises(ValueError, match="k_d"):
        position_from_coefficients([0.0, 1, 1], PINHOLE, box)
    with pytest.raises(ValueError, match="w, h > 0"):
        position_coefficients([0, 0, 1.0], PINHOLE, (0, 0, 0, 10))
