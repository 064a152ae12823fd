"""Silhouettes: centroids, areas, orientation, nearest selection."""

import cv2
import numpy as np
import pytest

from binpick.perception.blobs import fill_holes, find_blobs, largest_component, nearest_blob


def test_two_rectangles():
    img = np.zeros((120, 160), np.float32)
    img[20:40, 10:70] = 1.0  # 60 × 20, horizontal
    cv2.fillConvexPoly(img, cv2.boxPoints(((120, 80), (50, 16), 45)).astype(np.int32), 1.0)
    blobs = find_blobs(img, min_area_px=50)
    assert len(blobs) == 2
    horiz = nearest_blob(blobs, np.array([40, 30]))
    np.testing.assert_allclose(horiz.centroid_px, [39.5, 29.5], atol=0.01)
    assert horiz.area_px == 1200 and horiz.has_orientation
    assert horiz.angle_rad == pytest.approx(0.0, abs=1e-6)
    diag = nearest_blob(blobs, np.array([120, 80]))
    assert abs(diag.angle_rad) == pytest.approx(np.pi / 4, abs=0.05)


def test_small_noise_and_round_shapes():
    img = np.zeros((100, 100), np.float32)
    img[5:8, 5:8] = 1.0  # 9 px: noise
    cv2.circle(img, (60, 60), 20, 1.0, -1)
    blobs = find_blobs(img, min_area_px=50)
    assert len(blobs) == 1 and not blobs[0].has_orientation
    assert nearest_blob([], np.zeros(2)) is None
    with pytest.raises(ValueError):
        find_blobs(np.zeros((4, 4, 3)))


def test_largest_component_and_fill_holes():
    m = np.zeros((50, 60), bool)
    m[5:25, 5:35] = True
    m[10:15, 10:20] = False  # a hole
    m[40:45, 40:45] = True  # a smaller piece
    big = largest_component(m)
    assert big.sum() == 20 * 30 - 50 and not big[40:45, 40:45].any()
    filled = fill_holes(big)
    assert filled.sum() == 600 and filled[10:15, 10:20].all()
    assert not largest_component(np.zeros((4, 4), bool)).any()
    edge = np.zeros((10, 10), bool)
    edge[:, :3] = True  # touching the border: nothing enclosed, nothing added
    assert np.array_equal(fill_holes(edge), edge)
