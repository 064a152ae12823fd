"""Distance transform + watershed post-processing (paper 5.1)."""

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError, UnknownNameError
from binpick.perception.watershed_instances import WatershedConfig, split_instances


def _octagon(cx: float, cy: float, r: float) -> np.ndarray:
    a = np.arange(8) * np.pi / 4 + np.pi / 8
    return np.round(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])).astype(np.int32)


def test_touching_squares_split_in_two() -> None:
    m = np.zeros((80, 100), np.uint8)
    m[10:40, 10:40] = 1  # centre (24.5, 24.5)
    m[32:62, 40:70] = 1  # shares 8 rows of its left edge; centre (54.5, 46.5)
    labels, inst = split_instances(m, [1], None, WatershedConfig())
    assert len(inst) == 2 and labels.dtype == np.int32
    assert np.array_equal(labels > 0, m > 0)  # the watershed grows the cores back to the full mask
    np.testing.assert_allclose(inst[0].centre_px, (24.5, 24.5), atol=1.0)
    np.testing.assert_allclose(inst[1].centre_px, (54.5, 46.5), atol=1.0)
    for i in inst:
        assert abs(i.area_px - 900) < 20 and (labels == i.label).sum() == i.area_px
        assert i.class_id == 1


def test_border_band_separates_a_rectangle() -> None:
    m = np.zeros((50, 80), np.uint8)
    m[10:40, 10:70] = 3  # one 60 x 30 blob: border class everywhere ...
    m[12:38, 12:38] = 1  # ... but two surfaces
    m[12:38, 42:68] = 1
    labels, inst = split_instances(m, [1, 2], [3, 4], WatershedConfig())
    assert len(inst) == 2 and np.array_equal(labels > 0, m > 0)
    np.testing.assert_allclose(inst[0].centre_px, (24.5, 24.5), atol=1.0)
    np.testing.assert_allclose(inst[1].centre_px, (54.5, 24.5), atol=1.0)
    assert inst[0].bbox_xywh[:2] == (10, 10) and abs(inst[0].bbox_xywh[2] - 30) <= 1
    _, plain = split_instances(m, [1], None, WatershedConfig())  # without the border class
    assert [i.area_px for i in plain] == [26 * 26] * 2


def test_classes_and_noise() -> None:
    m = np.zeros((100, 140), np.uint8)
    m[20:60, 10:50] = 1  # cube, 40 x 40
    cv2.fillPoly(m, [_octagon(95, 50, 25)], 2)
    m[85:89, 60:64] = 1  # 4 x 4 noise: distance 2 of 20 < 0.4
    labels, inst = split_instances(m, [1, 2], None, WatershedConfig())
    assert [i.class_id for i in inst] == [1, 2]
    assert [i.label for i in inst] == [1, 2] and set(np.unique(labels)) == {0, 1, 2}
    np.testing.assert_allclose(inst[0].centre_px, (29.5, 39.5), atol=0.6)
    np.testing.assert_allclose(inst[1].centre_px, (95, 50), atol=1.0)
    np.testing.assert_allclose(inst[1].centroid_px, (95, 50), atol=1.0)
    assert not labels[85:89, 60:64].any()
    # per-component normalisation keeps the noise (a core of its own) unless min_area drops it
    _, comp = split_instances(m, [1, 2], None, WatershedConfig(normalise="component", min_area_px=0))
    assert len(comp) == 3
    _, comp = split_instances(m, [1, 2], None, WatershedConfig(normalise="component", min_area_px=30))
    assert len(comp) == 2


def test_empty_and_bad_inputs() -> None:
    labels, inst = split_instances(np.zeros((20, 30), np.int64), [1, 2], [3, 4], WatershedConfig())
    assert inst == [] and labels.shape == (20, 30) and not labels.any()
    with pytest.raises(UnknownNameError):
        WatershedConfig(normalise="global")
    for bad in ({"threshold": 0.0}, {"threshold": 1.5}, {"min_core_px": 0}, {"min_area_px": -1}):
        with pytest.raises(ConfigError):
            WatershedConfig(**bad)
    with pytest.raises(ConfigError):
        split_instances(np.zeros((4, 4), np.float32), [1], None, WatershedConfig())
    with pytest.raises(ConfigError):
        split_instances(np.zeros((4, 4), np.uint8), [1, 2], [3], WatershedConfig())
    with pytest.raises(ConfigError):
        split_instances(np.zeros((4, 4), np.uint8), [1], [1], WatershedConfig())
