"""Paper eq (1)–(12) against hand computations."""

import math

import numpy as np
import pytest

from binpick.errors import CalibrationError, ConfigError
from binpick.geometry.camera import CameraIntrinsics, distort_normalized
from binpick.synth.augment import flip_point, flip_theta_deg, tone_lut
from binpick.synth.config import SynthConfig, series1_config, series2_config
from binpick.synth.grid import grid_points_m, keep_indices, metres_to_pixels, pixels_to_mn, rotations_deg
from binpick.synth.resize import base_ratio, fit_k1_k2, intrinsics_for_size, radial_mu, resize_coefficient


def test_eta_with_mu_one_is_the_plain_size_ratio():
    # 0.05 x 0.02 m part imaged in 100 x 40 px; 0.5 x 0.4 m view in 640 x 512 px
    bx, by = base_ratio(0.05, 0.02, 0.5, 0.4, 100, 40, 640, 512)
    assert bx == pytest.approx(0.05 / 0.5 * 640 / 100)  # 0.64: part is 64 px wide in the background
    assert by == pytest.approx(0.02 / 0.4 * 512 / 40)  # 0.64
    assert resize_coefficient((bx, by), (1.0, 1.0)) == pytest.approx((bx, by))


def test_eta_x_as_printed_in_eq1():
    bx, _ = base_ratio(0.1, 0.05, 1.0, 0.5, 10, 5, 999, 777, eta_x_form="printed")
    assert bx == pytest.approx(0.1 / 1.0 * 0.5 / 0.05)  # = 1, whatever the pixel counts


def test_mu_eq8_eq9_by_hand():
    k1, k2, x, y = -0.2, 0.05, 0.3, -0.4
    r2 = x * x + y * y  # 0.25
    mx, my = radial_mu(x, y, k1, k2)
    assert float(mx) == pytest.approx(1 + 2 * k1 * 0.09 + 4 * k2 * 0.09 * r2 + k1 * r2 + k2 * r2**2)
    assert float(my) == pytest.approx(1 + 2 * k1 * 0.16 + 4 * k2 * 0.16 * r2 + k1 * r2 + k2 * r2**2)
    assert float(mx) == pytest.approx(1 - 0.036 + 0.0045 - 0.05 + 0.003125)
    assert radial_mu(0.0, 0.0, k1, k2) == (1.0, 1.0)


def test_mu_is_the_jacobian_diagonal_of_eq3_eq4():
    k1, k2, h = 0.12, -0.03, 1e-6
    for x, y in [(0.1, 0.2), (-0.35, 0.05), (0.4, -0.3)]:
        d = (0.12, -0.03, 0, 0, 0)
        fx = (distort_normalized(np.array([[x + h, y]]), d) - distort_normalized(np.array([[x - h, y]]), d))[0, 0] / (2 * h)
        gy = (distort_normalized(np.array([[x, y + h]]), d) - distort_normalized(np.array([[x, y - h]]), d))[0, 1] / (2 * h)
        mx, my = radial_mu(x, y, k1, k2)
        assert float(mx) == pytest.approx(fx, abs=1e-8) and float(my) == pytest.approx(gy, abs=1e-8)


def test_eq5_least_squares_recovers_k():
    g = np.stack(np.meshgrid(np.linspace(-0.4, 0.4, 10), np.linspace(-0.3, 0.3, 8)), -1).reshape(-1, 2)
    k1, k2 = fit_k1_k2(g, distort_normalized(g, (-0.21, 0.07, 0, 0, 0)))
    assert (k1, k2) == pytest.approx((-0.21, 0.07), abs=1e-10)


def test_grid_eq10_eq11_and_rotations_eq12():
    xs, ys = grid_points_m(4, 2, 0.8, 0.6)
    np.testing.assert_allclose(xs, [0.2, 0.4, 0.6, 0.8])  # i = 1..n_x, last on the edge
    np.testing.assert_allclose(ys, [0.3, 0.6])
    xs, _ = grid_points_m(4, 2, 0.8, 0.6, mode="centered")
    np.testing.assert_allclose(xs, [0.1, 0.3, 0.5, 0.7])
    np.testing.assert_allclose(rotations_deg(12), np.arange(1, 13) * 30.0)
    assert metres_to_pixels(0.4, 0.3, 0.8, 0.6, 256, 256) == (127.5, 127.5)
    assert pixels_to_mn(127.5, 127.5, 256, 256) == (0.5, 0.5)


def test_paper_counts_and_keep_fraction():
    s1, s2 = series1_config(), series2_config()
    n1 = s1.n_x * s1.n_y * s1.n_theta
    assert len(keep_indices(n1, s1.keep_fraction, 0)) == 2400
    assert len(keep_indices(s2.n_x * s2.n_y * s2.n_theta, s2.keep_fraction, 0)) == 600
    a, b = keep_indices(n1, 0.5, 1), keep_indices(n1, 0.5, 2)
    assert len(set(a.tolist())) == 2400 and not np.array_equal(a, b)
    np.testing.assert_array_equal(a, keep_indices(n1, 0.5, 1))


def test_flip_label_transforms():
    assert flip_point(10.0, 20.0, 64, 48, True, False) == (53.0, 20.0)
    assert flip_point(10.0, 20.0, 64, 48, False, True) == (10.0, 27.0)
    assert pixels_to_mn(*flip_point(10.0, 5.0, 64, 48, True, False), 64, 48)[0] == pytest.approx(1 - (10.5 / 64))
    assert flip_theta_deg(30.0, True, False) == 150.0
    assert flip_theta_deg(30.0, False, True) == 330.0
    assert flip_theta_deg(30.0, True, True) == 210.0


def test_tone_lut_identity_and_direction():
    np.testing.assert_array_equal(tone_lut(), np.arange(256))
    assert tone_lut(brightness=0.1)[100] > 100 and tone_lut(gamma=2.0)[128] < 128


def test_config_round_trip_and_errors():
    c = series1_config(extra_parts=(1, 2), seed=5)
    assert SynthConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ConfigError, match="keep_fraction"):
        SynthConfig(keep_fraction=0.0)
    with pytest.raises(ConfigError, match="unknown synthesis config keys"):
        SynthConfig.from_dict({"nx": 3})


def test_calibration_rescaled_and_aspect_mismatch():
    intr = CameraIntrinsics(640, 480, 500.0, 500.0, 319.5, 239.5, (0.1, 0, 0, 0, 0))
    half = intrinsics_for_size(intr, 320, 240)
    assert (half.fx, half.cx, half.cy) == (250.0, 159.5, 119.5)
    with pytest.raises(CalibrationError, match="aspect ratio"):
        intrinsics_for_size(intr, 320, 320)
    assert math.isclose(half.dist[0], 0.1)
