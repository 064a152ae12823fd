"""The part's look: shapes compared after position, size and turn drop out."""

import cv2
import numpy as np
import pytest

from binpick.perception.part_look import LookConfig, PartLook, canonical_shape, looks_like_part, shape_references, \
    shape_similarity


def _rect(w, h, angle_deg=0.0, centre=(150.0, 140.0), size=300):
    m = np.zeros((size, size), np.uint8)
    cv2.fillPoly(m, [cv2.boxPoints((centre, (w, h), angle_deg)).astype(np.int32)], 1)
    return m > 0


def _disc(r, size=300):
    m = np.zeros((size, size), np.uint8)
    cv2.circle(m, (size // 2, size // 2), r, 1, -1)
    return m > 0


REFS = shape_references([_rect(120, 80), _rect(80, 70)])  # a 60 × 40 cuboid flat and on its end, at 2 px/mm


def test_canonical_shape_drops_position_and_size():
    a, b = canonical_shape(_rect(60, 40, centre=(80, 200))), canonical_shape(_rect(120, 80, centre=(150, 150)))
    assert (a & b).sum() / (a | b).sum() > 0.9
    assert canonical_shape(np.zeros((10, 10), bool)).sum() == 0


@pytest.mark.parametrize("mask", [_rect(60, 40, 33), _rect(30, 20, -70), _rect(40, 35, 12), _rect(64, 43, 100)])
def test_the_part_turned_and_scaled_matches(mask):
    assert shape_similarity(mask, REFS) >= LookConfig().min_shape_iou


@pytest.mark.parametrize("mask", [_disc(30), _rect(90, 20, 40)])
def test_other_shapes_do_not(mask):
    assert shape_similarity(mask, REFS) < LookConfig().min_shape_iou


def test_looks_like_part_compares_the_shape_when_given_a_mask():
    look = PartLook((0.0024,), (0.15, 0.32), REFS)
    blue = np.array([[40, 90, 180]] * 10)
    assert looks_like_part(blue, 0.0024, look, mask=_rect(60, 40, 20))
    assert not looks_like_part(blue, 0.0024, look, mask=_disc(28))
    assert looks_like_part(blue, 0.0024, look)  # no mask: size and colour only
