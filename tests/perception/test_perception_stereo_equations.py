"""Seed 000 eq (23)–(24): known geometry in, known depth out."""

import numpy as np
import pytest

from binpick.geometry.transforms import invert_T, make_T, rotation_about_axis, transform_points
from binpick.perception.stereo_equations import (depth_general, depth_parallel, is_parallel_pair, point_general,
                                                 point_parallel)

F = 600.0


def _project(P_cam: np.ndarray, f: float) -> tuple[float, float]:
    return f * P_cam[0] / P_cam[2], f * P_cam[1] / P_cam[2]


def test_parallel_pair_recovers_depth_and_position():
    B = 0.15
    P = np.array([0.03, -0.02, 0.40])  # left camera frame
    X_l, Y_l = _project(P, F)
    X_r, _ = _project(P - [B, 0, 0], F)  # the right camera sits B along the left's x axis
    assert depth_parallel(X_l, X_r, F, B) == pytest.approx(0.40, abs=1e-12)
    np.testing.assert_allclose(point_parallel(X_l, Y_l, X_r, F, B), P, atol=1e-12)


def test_known_value_of_eq24():
    # d = 300 px, f = 600 px, B = 0.15 m → z = 0.3 m
    assert depth_parallel(100.0, -200.0, 600.0, 0.15) == pytest.approx(0.3)


def test_non_positive_disparity_is_an_error():
    with pytest.raises(ValueError, match="disparity"):
        depth_parallel(10.0, 12.0, F, 0.15)


@pytest.mark.parametrize("angle_deg", [0.0, 3.0, 10.0])
def test_general_pair_recovers_point(angle_deg):
    # Right camera: 15 cm to the side, toed in about y, a little raised.
    T_left_right = make_T(rotation_about_axis(np.array([0.0, 1.0, 0.0]), np.radians(-angle_deg)),
                          np.array([0.15, 0.01, 0.005]))
    T_right_left = invert_T(T_left_right)
    P = np.array([0.05, 0.03, 0.45])
    X_l, Y_l = _project(P, F)
    X_r, Y_r = _project(transform_points(T_right_left, P[None])[0], 620.0)
    z = depth_general(X_l, Y_l, X_r, Y_r, F, 620.0, T_right_left[:3, :3], T_right_left[:3, 3])
    assert z == pytest.approx(0.45, abs=1e-9)
    np.testing.assert_allclose(point_general(X_l, Y_l, X_r, Y_r, F, 620.0, T_right_left[:3, :3],
                                             T_right_left[:3, 3]), P, atol=1e-9)


def test_general_reduces_to_parallel():
    B = 0.15
    P = np.array([-0.04, 0.02, 0.5])
    X_l, Y_l = _project(P, F)
    X_r, Y_r = _project(P - [B, 0, 0], F)
    R, t = np.eye(3), np.array([-B, 0.0, 0.0])
    assert is_parallel_pair(R, t)
    assert depth_general(X_l, Y_l, X_r, Y_r, F, F, R, t) == pytest.approx(depth_parallel(X_l, X_r, F, B))
    assert not is_parallel_pair(rotation_about_axis(np.array([0.0, 1.0, 0.0]), 0.05), t)
