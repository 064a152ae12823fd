"""Distance transform + watershed post-processing (paper 5.1)."""

import cv2
import numpy as np
import pytest

from binpick.errors import ConfigError, UnknownNameError
from binpick.perception.instance_f1 import match_instances
from binpick.perception.watershed_instances import WatershedConfig, split_instances, typical_radius_px
from binpick.synth.border_labels import surface_border_mask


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
    # per class, per-component normalisation keeps the noise (a core of its own) unless min_area drops it
    _, comp = split_instances(m, [1, 2], None, WatershedConfig(mode="per_class", min_area_px=0))
    assert len(comp) == 3
    _, comp = split_instances(m, [1, 2], None, WatershedConfig(mode="per_class", min_area_px=30))
    assert len(comp) == 2
    # class-agnostic: the noise's peak is far below the image's typical part, so it is no marker at all
    _, agn = split_instances(m, [1, 2], None, WatershedConfig(min_area_px=0))
    assert len(agn) == 2


def test_empty_and_bad_inputs() -> None:
    labels, inst = split_instances(np.zeros((20, 30), np.int64), [1, 2], [3, 4], WatershedConfig())
    assert inst == [] and labels.shape == (20, 30) and not labels.any()
    with pytest.raises(UnknownNameError):
        WatershedConfig(normalise="global")
    with pytest.raises(UnknownNameError):
        WatershedConfig(mode="by_class")
    for bad in ({"threshold": 0.0}, {"threshold": 1.5}, {"min_core_px": 0}, {"min_area_px": -1},
                {"marker_ratio": 1.5}, {"min_area_ratio": -0.1}):
        with pytest.raises(ConfigError):
            WatershedConfig(**bad)
    with pytest.raises(ConfigError):
        split_instances(np.zeros((4, 4), np.float32), [1], None, WatershedConfig())
    with pytest.raises(ConfigError):
        split_instances(np.zeros((4, 4), np.uint8), [1, 2], [3], WatershedConfig())
    with pytest.raises(ConfigError):
        split_instances(np.zeros((4, 4), np.uint8), [1], [1], WatershedConfig())


def _bin_scene(scale: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, dict[int, int]]:
    """A bin of touching cubes and octagonal prisms drawn at ``scale`` × the pixels (the geometry itself
    scaled, not the image resized), labelled as ``bins import`` does (border band scaled alike), with
    specks and slivers of the network's kind: ``(class map, instance ids, id -> class)``."""
    rng = np.random.default_rng(seed)
    s = scale
    ids = np.zeros((120 * s, 160 * s), np.int32)
    parts = [(1, 30, 30, 14), (2, 62, 34, 17), (1, 95, 30, 12), (2, 128, 36, 15),
             (1, 35, 85, 16), (2, 72, 88, 14), (1, 108, 86, 13), (2, 140, 90, 12)]
    cls = {}
    for k, (c, x, y, r) in enumerate(parts, start=1):
        if c == 1:
            box = cv2.boxPoints(((x * s, y * s), (1.8 * r * s, 1.8 * r * s), float(rng.uniform(0, 90))))
            cv2.fillPoly(ids, [np.round(box).astype(np.int32)], k)
        else:
            cv2.fillPoly(ids, [_octagon(x * s, y * s, r * s)], k)
        cls[k] = c
    mask = surface_border_mask(ids, cls, 2, 2 * s).astype(np.int32)
    for _ in range(6):  # specks of surface a few pixels across, as a network leaves on the floor
        u, v = int(rng.integers(0, 160 * s - 4 * s)), int(rng.integers(110 * s, 120 * s - 3 * s))
        mask[v:v + 3 * s, u:u + 3 * s] = 1
    return mask, ids, cls


@pytest.mark.parametrize("seed", [0, 1])
def test_the_same_scene_at_three_times_the_pixels_gives_the_same_instances(seed):
    counts = []
    for scale in (1, 3):
        classes, ids, _ = _bin_scene(scale, seed)
        labels, inst = split_instances(classes, [1, 2], [3, 4], WatershedConfig())
        tp, fp, fn = match_instances(labels, ids)
        assert (tp, fp, fn) == (8, 0, 0), scale
        counts.append(len(inst))
    assert counts == [8, 8]
    # the cell's pixel limits do not scale: the 3x specks (9 x 9 px) pass min_area_px = 30 as parts
    classes, ids, _ = _bin_scene(3, seed)
    _, old = split_instances(classes, [1, 2], [3, 4], WatershedConfig(mode="per_class"))
    assert len(old) > 8


def test_typical_radius_follows_the_image():
    classes, _, _ = _bin_scene(1)
    surface = np.isin(classes, [1, 2])
    dist = cv2.distanceTransform(surface.astype(np.uint8), cv2.DIST_L2, 3)
    r1 = typical_radius_px(dist, surface)
    classes3, _, _ = _bin_scene(3)
    surface3 = np.isin(classes3, [1, 2])
    r3 = typical_radius_px(cv2.distanceTransform(surface3.astype(np.uint8), cv2.DIST_L2, 3), surface3)
    assert 8 < r1 < 16 and r3 == pytest.approx(3 * r1, rel=0.1)
    assert typical_radius_px(dist, np.zeros_like(surface)) == 0.0


def test_the_class_is_a_vote_over_the_instance():
    m = np.zeros((80, 120), np.uint8)
    m[10:60, 10:60] = 3  # a part: border band of class 1 ...
    m[14:56, 14:56] = 1  # ... its surface painted class 1 on the left quarter,
    m[14:56, 24:56] = 2  # class 2 on the rest (the network unsure of the kind)
    m[20:50, 80:110] = 4  # a second part, class 2's border all round ...
    m[24:46, 84:106] = 2  # ... and class 2 surface
    labels, inst = split_instances(m, [1, 2], [3, 4], WatershedConfig())
    assert len(inst) == 2 and [i.class_id for i in inst] == [2, 2]
    # 32·42 of 2500 pixels vote class 2, the band and 10·42 class 1
    assert inst[0].area_px == 50 * 50 and inst[0].class_share == pytest.approx(32 * 42 / 2500)
    assert inst[1].class_share == 1.0
    # per class, the one part falls apart along its colours
    _, per_class = split_instances(m, [1, 2], [3, 4], WatershedConfig(mode="per_class"))
    assert len(per_class) == 3


def test_touching_parts_of_two_classes_meet_in_the_middle_of_their_bands():
    ids = np.zeros((60, 100), np.int32)
    ids[10:50, 10:50] = 1
    ids[10:50, 50:90] = 2  # touching along column 50
    classes = surface_border_mask(ids, {1: 1, 2: 2}, 2, 4)
    labels, inst = split_instances(classes, [1, 2], [3, 4], WatershedConfig())
    assert [i.class_id for i in inst] == [1, 2]
    assert match_instances(labels, ids) == (2, 0, 0)
    # the watershed line between the fronts goes to a neighbour: the split is within a pixel of column 50
    assert (labels[10:50, 48] == 1).all() and (labels[10:50, 51] == 2).all()
