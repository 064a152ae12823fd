"""Seed 003's 18 grasp-attitude bins of 10° (§III-B, §IV-B) and the best-grasp choice."""

import math

import numpy as np
import pytest

from binpick.errors import ConfigError
from binpick.perception.grasp_angles import (
    ANGLE_STEP_RAD,
    N_ANGLE_BINS,
    angle_difference_rad,
    angle_to_bin,
    best_grasp,
    bin_to_angle,
    wrap_grasp_angle_rad,
)

deg = math.radians


def test_eighteen_bins_of_ten_degrees():
    assert N_ANGLE_BINS == 18
    assert ANGLE_STEP_RAD == pytest.approx(deg(10))
    # centred bins: bin k holds [k·10° − 5°, k·10° + 5°)
    assert angle_to_bin(0.0) == 0
    assert angle_to_bin(deg(4.9)) == 0
    assert angle_to_bin(deg(5.1)) == 1
    assert angle_to_bin(deg(14.9)) == 1
    assert angle_to_bin(deg(90)) == 9
    assert angle_to_bin(deg(174.9)) == 17
    assert angle_to_bin(deg(175.1)) == 0  # wraps: [175°, 180°) belongs to bin 0
    assert isinstance(angle_to_bin(0.3), int)


def test_vectorised_and_shape_preserving():
    theta = np.array([[0.0, deg(10)], [deg(95.1), deg(179)]])
    k = angle_to_bin(theta)
    assert k.dtype == np.int64 and k.shape == (2, 2)
    np.testing.assert_array_equal(k, [[0, 1], [10, 0]])
    np.testing.assert_array_equal(angle_to_bin(np.arange(18) * ANGLE_STEP_RAD), np.arange(18))


def test_period_is_180_degrees_and_negative_angles():
    rng = np.random.default_rng(3)
    theta = rng.uniform(-10, 10, 1000)
    k = angle_to_bin(theta)
    np.testing.assert_array_equal(angle_to_bin(theta + math.pi), k)
    np.testing.assert_array_equal(angle_to_bin(theta - 3 * math.pi), k)
    assert np.all((k >= 0) & (k < 18))
    assert angle_to_bin(deg(-10)) == 17  # −10° ≡ 170°
    assert angle_to_bin(deg(-4)) == 0
    assert angle_to_bin(-1e-17) == 0  # mod π rounds to π: still bin 0
    assert angle_to_bin(deg(-90)) == angle_to_bin(deg(90)) == 9


def test_wrap_into_zero_pi():
    assert wrap_grasp_angle_rad(-deg(10)) == pytest.approx(deg(170))
    assert wrap_grasp_angle_rad(3 * math.pi + 0.25) == pytest.approx(0.25)
    assert wrap_grasp_angle_rad(-1e-17) == 0.0
    w = wrap_grasp_angle_rad(np.linspace(-20, 20, 101))
    assert np.all((w >= 0) & (w < math.pi))


def test_bin_centres_round_trip():
    k = np.arange(N_ANGLE_BINS)
    centres = bin_to_angle(k)
    np.testing.assert_allclose(centres, k * deg(10))
    np.testing.assert_array_equal(angle_to_bin(centres), k)
    assert bin_to_angle(9) == pytest.approx(math.pi / 2)
    assert isinstance(bin_to_angle(np.int64(3)), float)
    # every angle is within half a step of its bin's centre (modulo π)
    theta = np.random.default_rng(0).uniform(-5, 5, 2000)
    err = angle_difference_rad(theta, bin_to_angle(angle_to_bin(theta)))
    assert np.max(err) <= ANGLE_STEP_RAD / 2 + 1e-12


def test_bin_to_angle_rejects_bad_bins():
    for bad in (18, -1, np.array([0, 18])):
        with pytest.raises(ConfigError, match="0 … 17"):
            bin_to_angle(bad)
    with pytest.raises(ConfigError, match="integers"):
        bin_to_angle(2.0)
    with pytest.raises(ConfigError, match="integers"):
        bin_to_angle(True)


def test_angle_difference_wraps():
    assert angle_difference_rad(deg(179), deg(1)) == pytest.approx(deg(2))
    assert angle_difference_rad(deg(1), deg(179)) == pytest.approx(deg(2))
    assert angle_difference_rad(0.0, deg(90)) == pytest.approx(deg(90))
    assert angle_difference_rad(deg(10), deg(190)) == pytest.approx(0.0, abs=1e-12)
    assert angle_difference_rad(deg(-30), deg(30)) == pytest.approx(deg(60))
    assert angle_difference_rad(deg(-80), deg(80)) == pytest.approx(deg(20))
    rng = np.random.default_rng(1)
    a, b = rng.uniform(-20, 20, (2, 1000))
    d = angle_difference_rad(a, b)
    assert d.shape == (1000,) and np.all((d >= 0) & (d <= math.pi / 2))
    np.testing.assert_allclose(d, angle_difference_rad(b, a))
    np.testing.assert_allclose(angle_difference_rad(a, b + math.pi), d, atol=1e-9)


def test_non_finite_angles_are_refused():
    with pytest.raises(ConfigError, match="finite"):
        angle_to_bin(np.array([0.0, np.nan]))
    with pytest.raises(ConfigError, match="finite"):
        angle_difference_rad(np.inf, 0.0)


def test_best_grasp_picks_the_highest_score_over_patches_and_angles():
    rng = np.random.default_rng(5)
    scores = rng.uniform(0, 0.9, (200, 18))
    scores[137, 4] = 0.97
    points = rng.uniform(0, 640, (200, 2))
    g = best_grasp(scores, points)
    assert (g.index, g.angle_bin) == (137, 4)
    assert g.score == pytest.approx(0.97)
    assert g.uv_px == (points[137, 0], points[137, 1])
    assert g.theta_rad == pytest.approx(deg(40))
    # ties: first patch, then the smallest bin
    tie = np.zeros((3, 18))
    tie[1, [2, 7]] = 1.0
    tie[2, 0] = 1.0
    g = best_grasp(tie, np.zeros((3, 2)))
    assert (g.index, g.angle_bin) == (1, 2)


def test_best_grasp_errors():
    with pytest.raises(ConfigError, match=r"\(N, 18\)"):
        best_grasp(np.zeros((4, 17)), np.zeros((4, 2)))
    with pytest.raises(ConfigError, match=r"\(N, 18\)"):
        best_grasp(np.zeros((0, 18)), np.zeros((0, 2)))
    with pytest.raises(ConfigError, match="points_px"):
        best_grasp(np.zeros((4, 18)), np.zeros((3, 2)))
    bad = np.zeros((2, 18))
    bad[0, 0] = np.nan
    with pytest.raises(ConfigError, match="NaN"):
        best_grasp(bad, np.zeros((2, 2)))


def test_ranked_grasps_best_first_and_first_is_best_grasp():
    from binpick.perception.grasp_angles import best_grasp, ranked_grasps

    scores = np.zeros((3, 18))
    scores[2, 4], scores[0, 9], scores[1, 1] = 0.9, 0.8, 0.7
    points = np.array([[10.0, 1.0], [20.0, 2.0], [30.0, 3.0]])
    top = ranked_grasps(scores, points, 3)
    assert [(g.index, g.angle_bin) for g in top] == [(2, 4), (0, 9), (1, 1)]
    assert top[0] == best_grasp(scores, points) and top[1].uv_px == (10.0, 1.0)
    assert len(ranked_grasps(scores, points, 100)) == 54
