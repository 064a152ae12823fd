"""Surface / border class masks from instance maps."""

import numpy as np
import pytest

from binpick.errors import ConfigError
from binpick.synth.border_labels import class_names, surface_border_mask


def test_square_core_and_ring() -> None:
    inst = np.zeros((40, 40), np.int32)
    inst[10:30, 10:30] = 7
    m = surface_border_mask(inst, {7: 1}, n_classes=2, border_px=2)
    assert m.dtype == np.uint8 and m.shape == (40, 40)
    core = np.zeros_like(inst, bool)
    core[12:28, 12:28] = True
    assert np.array_equal(m == 1, core)  # 16 x 16 surface core
    ring = (inst == 7) & ~core
    assert np.array_equal(m == 3, ring)  # 2-px ring, border of class 1 = n + 1
    assert (m == 3).sum() == 400 - 256
    assert not m[inst == 0].any()


def test_touching_squares_both_get_a_band() -> None:
    inst = np.zeros((30, 50), np.int32)
    inst[5:25, 5:25] = 1
    inst[5:25, 25:45] = 2
    m = surface_border_mask(inst, {1: 1, 2: 2}, n_classes=2, border_px=2)
    assert np.all(m[10:20, 23:25] == 3)  # class 1 border on the shared edge
    assert np.all(m[10:20, 25:27] == 4)  # class 2 border on the shared edge
    assert np.all(m[10:20, 22] == 1) and np.all(m[10:20, 27] == 2)


def test_image_edge_is_not_an_outline() -> None:
    inst = np.zeros((20, 20), np.int32)
    inst[:, :10] = 1  # touches the top, bottom and left edges
    m = surface_border_mask(inst, {1: 1}, n_classes=1, border_px=3)
    assert np.all(m[:, :7] == 1)  # no band along the image edges
    assert np.all(m[:, 7:10] == 2)  # band along the real outline only
    assert not m[:, 10:].any()


def test_unmapped_ids_are_background_and_zero_border() -> None:
    inst = np.zeros((20, 20), np.int32)
    inst[2:8, 2:8] = 1
    inst[10:18, 10:18] = 5  # clutter: not in the dict
    m = surface_border_mask(inst, {1: 2, 9: 1}, n_classes=2, border_px=0)  # 9 absent: ignored
    assert np.array_equal(m, np.where(inst == 1, 2, 0).astype(np.uint8))


def test_class_names() -> None:
    assert class_names(["cube", "prism"]) == {
        1: "cube surface", 2: "prism surface", 3: "cube border", 4: "prism border"}
    for bad in ([], ["a", "a"], [""]):
        with pytest.raises(ConfigError):
            class_names(bad)


@pytest.mark.parametrize(
    ("inst", "mapping", "n", "b"),
    [
        (np.zeros((4, 4, 3), np.int32), {}, 1, 1),  # not (H, W)
        (np.zeros((4, 4), np.float32), {}, 1, 1),  # not integer ids
        (np.zeros((4, 4), np.int32), {1: 1}, 1, -1),  # negative border
        (np.zeros((4, 4), np.int32), {1: 3}, 2, 1),  # class out of range
        (np.zeros((4, 4), np.int32), {1: 0}, 2, 1),  # class 0 is background
        (np.zeros((4, 4), np.int32), {0: 1}, 2, 1),  # id 0 means none
        (np.zeros((4, 4), np.int32), {}, 0, 1),  # no classes
        (np.zeros((4, 4), np.int32), {}, 200, 1),  # does not fit uint8
    ],
)
def test_bad_inputs(inst: np.ndarray, mapping: dict[int, int], n: int, b: int) -> None:
    with pytest.raises(ConfigError):
        surface_border_mask(inst, mapping, n, b)
