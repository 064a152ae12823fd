"""Seed 003's three grasp-patch sampling methods (§IV-B, Fig. 7) and patch cropping."""

import math

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError, ImageError, UnknownNameError
from binpick.perception.grasp_patches import (
    allowed_pixels,
    crop_patches,
    sample_grasp_points,
)

H, W = 120, 160


def _rotated_bar(length: float = 100.0, thickness: float = 3.0, angle_deg: float = 30.0) -> np.ndarray:
    """A thin slanted bar (the paper's shaver handle case): its box is mostly background."""
    a = math.radians(angle_deg)
    d = np.array([math.cos(a), math.sin(a)]) * length / 2
    e = np.array([-math.sin(a), math.cos(a)]) * thickness / 2
    c = np.array([80.0, 60.0])
    quad = np.array([c - d - e, c - d + e, c + d + e, c + d - e])
    mask = np.zeros((H, W), np.uint8)
    cv2.fillPoly(mask, [np.round(quad).astype(np.int32)], 1)
    return mask


def _pixels(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    uv = np.floor(points + 0.5).astype(int)
    return uv[:, 0], uv[:, 1]


def test_image_samples_cover_the_image():
    p = sample_grasp_points("image", 5000, np.random.default_rng(0), (H, W, 3))
    assert p.shape == (5000, 2) and p.dtype == np.float64
    np.testing.assert_array_equal(p, np.round(p))  # pixel centres
    assert p[:, 0].min() == 0 and p[:, 0].max() == W - 1
    assert p[:, 1].min() == 0 and p[:, 1].max() == H - 1
    # uniform: each half of the image gets about half the points
    assert abs(np.mean(p[:, 0] < W / 2) - 0.5) < 0.03


def test_box_samples_lie_inside_the_box():
    box = (30, 20, 25, 10)  # columns 30 … 54, rows 20 … 29
    p = sample_grasp_points("box", 3000, np.random.default_rng(1), (H, W), box=box)
    u, v = _pixels(p)
    assert u.min() == 30 and u.max() == 54 and v.min() == 20 and v.max() == 29
    assert len(set(zip(u, v))) == 25 * 10  # every box pixel is reachable
    # float box: pixel centres in [x − 0.5, x + w − 0.5) — here u ∈ [10.2, 13.7) → 11, 12, 13
    p = sample_grasp_points("box", 500, np.random.default_rng(2), (H, W), box=(10.7, 5.0, 3.5, 1.0))
    assert set(p[:, 0]) == {11.0, 12.0, 13.0} and set(p[:, 1]) == {5.0}
    # a box that leaves the image is clipped to it
    p = sample_grasp_points("box", 500, np.random.default_rng(3), (H, W), box=(-10, 110, 20, 30))
    u, v = _pixels(p)
    assert u.min() >= 0 and u.max() <= 9 and v.min() >= 110 and v.max() <= H - 1


def test_contour_samples_lie_inside_a_thin_rotated_bar():
    mask = _rotated_bar()
    assert 0 < mask.sum() < 600
    p = sample_grasp_points("contour", 2000, np.random.default_rng(4), (H, W), mask=mask)
    u, v = _pixels(p)
    assert np.all(mask[v, u] == 1)
    # the bar's bounding box is mostly background, so "box" sampling leaves the bar
    x, y, bw, bh = cv2.boundingRect(mask)
    q = sample_grasp_points("box", 2000, np.random.default_rng(4), (H, W), box=(x, y, bw, bh))
    qu, qv = _pixels(q)
    assert np.mean(mask[qv, qu] == 1) < 0.3


def test_contour_margin_keeps_points_away_from_the_edge():
    mask = np.zeros((H, W), bool)
    cv2.circle(mask.view(np.uint8), (80, 60), 20, 1, -1)
    p = sample_grasp_points("contour", 2000, np.random.default_rng(5), (H, W), mask=mask, margin_px=5)
    r = np.hypot(p[:, 0] - 80, p[:, 1] - 60)
    assert r.max() <= 15.5
    with pytest.raises(ImageError, match="smaller margin_px"):
        sample_grasp_points("contour", 10, np.random.default_rng(0), (H, W), mask=_rotated_bar(), margin_px=4)


def test_contour_is_uniform_over_the_mask_pixels():
    mask = np.zeros((H, W), np.uint8)
    mask[10:12, 10:12] = 1  # 4 pixels
    mask[50, 100] = 7  # any non-zero value is inside
    p = sample_grasp_points("contour", 10_000, np.random.default_rng(6), (H, W), mask=mask)
    _, counts = np.unique(p, axis=0, return_counts=True)
    assert len(counts) == 5 and np.all(np.abs(counts / 10_000 - 0.2) < 0.02)


def test_same_seed_same_points():
    mask = _rotated_bar()
    for method, kw in (("image", {}), ("box", {"box": (5, 5, 50, 40)}), ("contour", {"mask": mask})):
        a = sample_grasp_points(method, 200, np.random.default_rng(42), (H, W), **kw)
        b = sample_grasp_points(method, 200, np.random.default_rng(42), (H, W), **kw)
        c = sample_grasp_points(method, 200, np.random.default_rng(43), (H, W), **kw)
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a, c)
        # samples are allowed_pixels indexed by one uniform draw
        allowed = allowed_pixels(method, (H, W), **kw)
        np.testing.assert_array_equal(a, allowed[np.random.default_rng(42).integers(0, len(allowed), 200)])


def test_sampling_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(UnknownNameError, match="valid sampling methods: box, contour, image"):
        sample_grasp_points("mask", 10, rng, (H, W))
    with pytest.raises(ConfigError, match="needs box"):
        sample_grasp_points("box", 10, rng, (H, W))
    with pytest.raises(ConfigError, match="needs mask"):
        sample_grasp_points("contour", 10, rng, (H, W))
    with pytest.raises(ImageError, match="mask is empty"):
        sample_grasp_points("contour", 10, rng, (H, W), mask=np.zeros((H, W), bool))
    with pytest.raises(ImageError, match="image's resolution"):
        sample_grasp_points("contour", 10, rng, (H, W), mask=np.ones((H // 2, W // 2), bool))
    with pytest.raises(ImageError, match="no pixel centre"):
        sample_grasp_points("box", 10, rng, (H, W), box=(W + 5, 0, 10, 10))
    with pytest.raises(ConfigError, match="w, h > 0"):
        sample_grasp_points("box", 10, rng, (H, W), box=(0, 0, 0, 10))
    for n in (0, 10_001, 2.0, True):
        with pytest.raises(ConfigError, match="1 … 10000"):
            sample_grasp_points("image", n, rng, (H, W))
    sample_grasp_points("image", 10_000, rng, (H, W))
    with pytest.raises(ConfigError, match="default_rng"):
        sample_grasp_points("image", 10, 42, (H, W))
    with pytest.raises(ConfigError, match="margin_px"):
        sample_grasp_points("contour", 10, rng, (H, W), mask=np.ones((H, W)), margin_px=-1)
    with pytest.raises(ImageError, match="image_shape"):
        sample_grasp_points("image", 10, rng, (H,))


def test_patch_centre_is_the_image_pixel_at_the_point():
    rng = np.random.default_rng(7)
    image = rng.integers(0, 255, (H, W, 3), dtype=np.uint8)
    points = sample_grasp_points("image", 300, rng, image.shape)
    for size in (1, 15, 16):
        patches = crop_patches(image, points, size)
        assert patches.shape == (300, size, size, 3) and patches.dtype == np.uint8
        u, v = _pixels(points)
        np.testing.assert_array_equal(patches[:, size // 2, size // 2], image[v, u])
    # an interior patch is the plain slice; sub-pixel points round to the nearest pixel
    patch = crop_patches(image, np.array([[40.4, 29.6]]), 7)[0]
    np.testing.assert_array_equal(patch, image[27:34, 37:44])


def test_patches_replicate_the_border():
    image = np.arange(H * W, dtype=np.int32).reshape(H, W)  # grayscale → C = 1
    patch = crop_patches(image, np.array([[0.0, 0.0]]), 5)[0, :, :, 0]
    assert patch.shape == (5, 5)
    np.testing.assert_array_equal(patch[:3, :3], np.full((3, 3), image[0, 0]))  # replicated corner
    np.testing.assert_array_equal(patch[2:, 2:], image[0:3, 0:3])
    np.testing.assert_array_equal(patch[0, 2:], image[0, 0:3])  # rows above repeat row 0
    patch = crop_patches(image, np.array([[W - 1, H - 1]]), 5)[0, :, :, 0]
    np.testing.assert_array_equal(patch[2:, 2:], np.full((3, 3), image[-1, -1]))
    assert crop_patches(image, np.zeros((0, 2)), 5).shape == (0, 5, 5, 1)


def test_crop_errors():
    image = np.zeros((H, W, 3), np.uint8)
    with pytest.raises(ImageError, match="outside"):
        crop_patches(image, np.array([[W - 0.4, 3.0]]), 5)  # rounds to column W
    with pytest.raises(ImageError, match="outside"):
        crop_patches(image, np.array([[3.0, -0.6]]), 5)
    with pytest.raises(ConfigError, match="size_px"):
        crop_patches(image, np.zeros((1, 2)), 0)
    with pytest.raises(ConfigError, match=r"\(N, 2\)"):
        crop_patches(image, np.zeros((3,)), 5)
    with pytest.raises(ConfigError, match="finite"):
        crop_patches(image, np.array([[np.nan, 1.0]]), 5)
    with pytest.raises(ImageError, match="not empty"):
        crop_patches(np.zeros((0, 4)), np.zeros((1, 2)), 5)
