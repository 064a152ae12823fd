"""Stale bands: rows bit-identical to the previous frame, told apart only where the sensor has noise."""

import numpy as np
import pytest

from binpick.perception.stale_band import stale_band_rows


def noisy(scene, rng, sigma=2.0):
    return np.clip(scene + rng.normal(0, sigma, scene.shape), 0, 255).astype(np.uint8)


@pytest.fixture
def scene():
    rng = np.random.default_rng(0)
    return np.repeat(np.linspace(40, 200, 96)[None, :, None], 64, 0).repeat(3, 2) + rng.uniform(0, 20, (64, 96, 3))


@pytest.mark.parametrize("top, bottom", [(0, 13), (20, 52), (40, 64)])
def test_a_band_from_the_previous_shot_is_found(scene, top, bottom):
    rng = np.random.default_rng(1)
    prev, cur = noisy(scene, rng), noisy(scene, rng)
    cur[top:bottom] = prev[top:bottom]
    assert stale_band_rows(cur, prev) == (top, bottom)


def test_fresh_frames_and_noiseless_renders_are_not_flagged(scene):
    rng = np.random.default_rng(2)
    assert stale_band_rows(noisy(scene, rng), noisy(scene, rng)) is None
    still = scene.astype(np.uint8)
    moved = still.copy()
    moved[30:40] = 0  # a noiseless render where a part moved: everything else repeats exactly
    assert stale_band_rows(moved, still) is None
    assert stale_band_rows(still, still) is None  # the whole frame repeats: a still, noiseless scene
    assert stale_band_rows(still, None) is None
    assert stale_band_rows(still, still[:32]) is None


def test_a_band_too_thin_to_count_is_ignored(scene):
    rng = np.random.default_rng(3)
    prev, cur = noisy(scene, rng), noisy(scene, rng)
    cur[10:12] = prev[10:12]
    assert stale_band_rows(cur, prev) is None
