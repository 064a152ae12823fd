"""Seed 001 §4.3: the closeness rule (eq 4.21) and the A-on-the-left pair patch."""

import math

import cv2
import numpy as np
import pytest

from binpick.perception.occlusion_pairs import close_pairs, pair_patch


def _box_at(cu: float, cv: float, w: float) -> tuple[float, float, float, float]:
    """Square box of side ``w`` centred on pixel ``(cu, cv)``."""
    return (cu + 0.5 - w / 2, cv + 0.5 - w / 2, w, w)


def test_closeness_at_the_boundary():
    # mean width 20 → threshold 1.4 · 20 = 28 px
    for d, close in [(28 - 1e-9, True), (28.0, False), (28 + 1e-9, False), (5.0, True)]:
        boxes = [_box_at(50, 50, 10), _box_at(50 + d * 0.6, 50 + d * 0.8, 30)]
        assert close_pairs(boxes) == ([(0, 1)] if close else []), d
    # exact arithmetic: a 9-12-15 triangle against 1.5 · 10
    boxes = [(0, 0, 10, 10), (9, 12, 10, 10)]
    assert close_pairs(boxes, factor=1.5) == [] and close_pairs(boxes, factor=1.5 + 1e-12) == [(0, 1)]


def test_close_pairs_on_a_row():
    boxes = np.array([_box_at(20 * k, 0, 16) for k in (0, 1, 2, 4)])  # centres 0, 20, 40, 80; threshold 22.4
    assert close_pairs(boxes) == [(0, 1), (1, 2)]
    assert close_pairs(boxes, factor=2.6) == [(0, 1), (0, 2), (1, 2), (2, 3)]  # 41.6 px
    assert close_pairs(np.zeros((0, 4))) == [] and close_pairs(boxes[:1]) == []


@pytest.mark.parametrize("angle_deg", range(0, 360, 15))
def test_a_lands_on_the_left_for_any_direction(angle_deg):
    img = np.zeros((240, 240), np.uint8)
    a = np.array([119.5, 119.5]) - 21 * np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    e = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    b = a + 42 * e  # touching discs of radius 25 (centres 42 px apart, width 50)
    mid = 0.5 * (a + b)
    cv2.circle(img, tuple(int(round(c)) for c in b * 16), 25 * 16, 100, -1, cv2.LINE_AA, 4)
    cv2.circle(img, tuple(int(round(c)) for c in a * 16), 25 * 16, 200, -1, cv2.LINE_AA, 4)
    marker = mid + 14 * np.array([-e[1], e[0]])  # on the patch's +v side: must show in the lower half
    cv2.circle(img, tuple(int(round(c)) for c in marker * 16), 3 * 16, 255, -1, cv2.LINE_AA, 4)
    box_a, box_b = _box_at(*a, 50), _box_at(*b, 50)
    assert close_pairs([box_a, box_b]) == [(0, 1)]
    patch = pair_patch(img, box_a, box_b)
    assert patch.shape == (32, 32) and patch.dtype == np.uint8
    left, right = patch[:, :12].astype(float), patch[:, 20:].astype(float)
    assert np.median(left) == pytest.approx(200, abs=2) and np.median(right) == pytest.approx(100, abs=2)
    rows = np.nonzero(patch > 230)[0]
    assert len(rows) > 0 and rows.min() > 16, "the patch is mirrored: the +v side is not down"
    # swapping A and B turns the patch by 180°
    np.testing.assert_allclose(pair_patch(img, box_b, box_a).astype(float), patch[::-1, ::-1].astype(float),
                               atol=3)


def test_pair_patch_options_and_errors():
    img = np.zeros((100, 100, 3), np.uint8)
    out = pair_patch(img, (10, 10, 20, 20), (30, 10, 20, 20), size=16, side_px=8)
    assert out.shape == (16, 16, 3)
    with pytest.raises(ValueError, match="same centre"):
        pair_patch(img, (10, 10, 20, 20), (10, 10, 20, 20))
