"""Seed 003 eq (1): the colour → depth pixel map of a Kinect-like sensor, its fit, and its exact form."""

import numpy as np
import pytest

from binpick.errors import ConfigError, ImageError, UnknownNameError
from binpick.geometry.camera import CameraIntrinsics, backproject, project_points
from binpick.geometry.color_depth_map import (
    ColorDepthMap,
    color_depth_map_from_intrinsics,
    depth_at_color_pixels,
    fit_color_depth_map,
)

# Kinect v2-like: 1920 x 1080 colour, 512 x 424 depth, one shared centre (the simulated truth)
COLOR = CameraIntrinsics(1920, 1080, 1060.0, 1058.0, 959.5, 539.5)
DEPTH = CameraIntrinsics(512, 424, 365.5, 365.2, 257.3, 206.1)
TRUTH = color_depth_map_from_intrinsics(COLOR, DEPTH)


def _correspondences(n: int, seed: int, noise_px: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Points of a slanted board seen by both cameras; depth pixels with ±noise_px uniform error."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform([-0.55, -0.3], [0.55, 0.3], (n, 2))  # metres, on the board, 0.8 … 1.0 m away
    P = np.column_stack([xy, 0.8 + 0.2 * (xy[:, 0] + 0.55) / 1.1])
    uv_c, uv_d = project_points(P, COLOR), project_points(P, DEPTH)
    return uv_c, uv_d + rng.uniform(-noise_px, noise_px, uv_d.shape)


def _grid() -> np.ndarray:
    """A grid over the whole colour image."""
    u, v = np.meshgrid(np.linspace(0, 1919, 25), np.linspace(0, 1079, 15))
    return np.column_stack([u.ravel(), v.ravel()])


def test_intrinsics_map_matches_projecting_with_both_cameras():
    assert TRUTH.l_x == pytest.approx(365.5 / 1060.0)
    assert TRUTH.b_x == pytest.approx(257.3 - 365.5 / 1060.0 * 959.5)
    rng = np.random.default_rng(0)
    P = rng.uniform([-1, -0.6, 0.5], [1, 0.6, 4.0], (500, 3))  # any depth: no parallax with one centre
    np.testing.assert_allclose(TRUTH.apply(project_points(P, COLOR)), project_points(P, DEPTH), atol=1e-9)
    # (3, 3) camera matrices give the same map
    assert color_depth_map_from_intrinsics(COLOR.K, DEPTH.K) == TRUTH


def test_fit_is_exact_on_ten_noise_free_correspondences():
    uv_c, uv_d = _correspondences(10, seed=1)
    for method in ("paper", "lstsq"):
        fit = fit_color_depth_map(uv_c, uv_d, method=method)
        np.testing.assert_allclose([fit.l_x, fit.l_y, fit.b_x, fit.b_y],
                                   [TRUTH.l_x, TRUTH.l_y, TRUTH.b_x, TRUTH.b_y], rtol=1e-12, atol=1e-9)
    # the minimum: two points that differ in u and in v
    fit = fit_color_depth_map(uv_c[:2], uv_d[:2])
    np.testing.assert_allclose(fit.apply(_grid()), TRUTH.apply(_grid()), atol=1e-8)


@pytest.mark.parametrize("method", ["paper", "lstsq"])
def test_fit_with_half_pixel_noise_is_within_half_a_pixel(method):
    # the paper's calibration: 10 points of a board that fills most of the colour frame, 0.9 m away
    x, y = np.meshgrid(np.linspace(-0.7, 0.7, 5), [-0.38, 0.38])
    P = np.column_stack([x.ravel(), y.ravel(), np.full(10, 0.9)])
    uv_c, uv_d = project_points(P, COLOR), project_points(P, DEPTH)
    (u0, v0), (u1, v1) = uv_c.min(0), uv_c.max(0)  # about (135, 93) … (1784, 986) colour px
    u, v = np.meshgrid(np.linspace(u0, u1, 30), np.linspace(v0, v1, 20))
    region = np.column_stack([u.ravel(), v.ravel()])  # where the calibration vouches for the map
    errs = []
    for seed in range(50):
        noisy = uv_d + np.random.default_rng(seed).uniform(-0.5, 0.5, uv_d.shape)
        fit = fit_color_depth_map(uv_c, noisy, method=method)
        errs.append(np.abs(fit.apply(region) - TRUTH.apply(region)).max())
    assert max(errs) < 0.5
    assert np.median(errs) < 0.3


def test_apply_and_inverse():
    m = ColorDepthMap(0.25, 0.5, 10.0, -4.0)
    np.testing.assert_allclose(m.apply([[0, 0], [100, 10]]), [[10, -4], [35, 1]])
    uv = _grid()
    np.testing.assert_allclose(m.inverse().apply(m.apply(uv)), uv, atol=1e-9)
    with pytest.raises(ConfigError, match=r"\(N, 2\)"):
        m.apply([1.0, 2.0])
    with pytest.raises(ConfigError, match="non-zero"):
        ColorDepthMap(0.0, 1.0, 0.0, 0.0)
    with pytest.raises(ConfigError, match="finite"):
        ColorDepthMap(1.0, 1.0, float("nan"), 0.0)


def test_fit_errors():
    uv_c, uv_d = _correspondences(10, seed=2)
    with pytest.raises(ConfigError, match=">= 2 correspondences"):
        fit_color_depth_map(uv_c[:1], uv_d[:1])
    same_u = uv_c.copy()
    same_u[:, 0] = 500.0
    with pytest.raises(ConfigError, match="differ in both u and v"):
        fit_color_depth_map(same_u, uv_d)
    with pytest.raises(ConfigError, match="same correspondences"):
        fit_color_depth_map(uv_c, uv_d[:9])
    with pytest.raises(UnknownNameError, match="valid fit methods: lstsq, paper"):
        fit_color_depth_map(uv_c, uv_d, method="ransac")
    with pytest.raises(ConfigError, match="scale 0"):
        fit_color_depth_map(uv_c, np.ones_like(uv_d))


def test_intrinsics_errors():
    distorted = CameraIntrinsics(1920, 1080, 1060.0, 1058.0, 959.5, 539.5, (0.1, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="without_distortion"):
        color_depth_map_from_intrinsics(distorted, DEPTH)
    color_depth_map_from_intrinsics(distorted.without_distortion(), DEPTH)
    skewed = DEPTH.K.copy()
    skewed[0, 1] = 0.5
    with pytest.raises(ConfigError, match="K_depth"):
        color_depth_map_from_intrinsics(COLOR, skewed)


def test_depth_at_color_pixels_then_eq_2():
    # a fronto-parallel wall 0.9 m away, seen by the depth camera
    depth = np.full((DEPTH.height, DEPTH.width), 0.9)
    depth[:, :10] = 0.0  # no measurement
    P = np.array([[0.1, -0.05, 0.9], [-0.2, 0.1, 0.9]])
    uv_c = project_points(P, COLOR)
    z = depth_at_color_pixels(depth, uv_c, TRUTH)
    np.testing.assert_allclose(z, [0.9, 0.9])
    np.testing.assert_allclose(backproject(uv_c, z, COLOR), P, atol=1e-12)  # eq (2) with the colour M_in
    # outside the depth image, or where it has no measurement: NaN
    z = depth_at_color_pixels(depth, np.array([[0.0, 500.0], [-500.0, 500.0]]), TRUTH)
    assert np.isnan(z).all()
    with pytest.raises(ImageError, match=r"\(H, W\)"):
        depth_at_color_pixels(depth[..., None], uv_c, TRUTH)
