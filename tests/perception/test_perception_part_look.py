"""The part's look: shapes compared after position, size and turn drop out."""

import cv2
import numpy as np
import pytest

from binpick.perception.blobs import fill_holes
from binpick.perception.part_look import LookConfig, PartLook, canonical_shape, looks_like_part, part_coloured, \
    part_silhouette, shape_references, shape_similarity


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
    look = PartLook((0.0024,), ((0.15, 0.32),), REFS)
    blue = np.array([[40, 90, 180]] * 10)
    assert looks_like_part(blue, 0.0024, look, mask=_rect(60, 40, 20))
    assert not looks_like_part(blue, 0.0024, look, mask=_disc(28))
    assert looks_like_part(blue, 0.0024, look)  # no mask: size and colour only


LOOK = PartLook((0.0024,), ((0.15, 0.32),), REFS)
BLUE, PINK, NAVY = (40, 90, 180), (200, 110, 190), (5, 15, 45)
M2_PER_PX2 = 0.25e-6  # 2 px per mm


def _paint(*layers):
    img = np.zeros((300, 300, 3), np.uint8)
    img[:] = NAVY
    for mask, colour in layers:
        img[mask] = colour
    return img


def test_part_coloured_drops_brightness_and_black():
    img = np.array([[BLUE, (20, 45, 90), PINK, (0, 0, 0)]], np.uint8)
    assert part_coloured(img, LOOK, 0.1).tolist() == [[True, True, False, False]]


def test_part_silhouette_takes_a_clean_blob_as_it_is():
    part = _rect(120, 80, 25)
    assert np.array_equal(part_silhouette(_paint((part, BLUE)), part, M2_PER_PX2, LOOK), part)


def test_part_silhouette_fills_a_hole_the_network_left():
    part = _rect(120, 80, 25)
    blob = part & ~_rect(50, 20, 25)  # the network missed the part's middle
    assert shape_similarity(blob, REFS) < LookConfig().min_shape_iou
    np.testing.assert_array_equal(part_silhouette(_paint((part, BLUE)), blob, M2_PER_PX2, LOOK), part)


def test_part_silhouette_cuts_the_part_from_a_stain_it_lies_on():
    part = _rect(120, 80, 10)
    stain = _disc(45) & ~part
    stain = np.roll(stain, (55, 40), (0, 1))  # a pink disc sticking out below the part's corner
    blob = part | stain
    assert shape_similarity(fill_holes(blob), REFS) < LookConfig().min_shape_iou
    img = _paint((stain, PINK), (part, BLUE))
    found = part_silhouette(img, blob, M2_PER_PX2, LOOK)
    assert found is not None and (found & part).sum() / (found | part).sum() > 0.95


def test_part_silhouette_passes_over_a_stain_of_the_part_colour():
    stain = _disc(55)  # the part's area, the part's colour, round
    assert part_silhouette(_paint((stain, BLUE)), stain, M2_PER_PX2, LOOK) is None


def test_part_silhouette_checks_shapes():
    with pytest.raises(ValueError, match="same height and width"):
        part_silhouette(np.zeros((10, 10, 3), np.uint8), np.zeros((12, 10), bool), M2_PER_PX2, LOOK)


def test_a_mixture_accepts_each_part_types_own_colour_and_not_their_mean():
    from binpick.perception.part_look import chromaticity

    red, green = np.array([[200, 40, 40]] * 10), np.array([[40, 190, 50]] * 10)
    mixture = PartLook((0.0024,), (chromaticity(red), chromaticity(green)))
    assert looks_like_part(red, 0.0024, mixture) and looks_like_part(green, 0.0024, mixture)
    averaged = PartLook((0.0024,), (chromaticity(np.vstack([red, green])),))  # one colour for both
    assert not looks_like_part(red, 0.0024, averaged) and not looks_like_part(green, 0.0024, averaged)
    img = np.zeros((4, 4, 3), np.uint8)
    img[0, 0], img[1, 1] = red[0], green[0]
    assert part_coloured(img, mixture, 0.05)[[0, 1], [0, 1]].all()
