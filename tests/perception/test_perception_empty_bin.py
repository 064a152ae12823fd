"""The empty-bin comparison on synthetic depth images of a flat floor seen from above."""

import numpy as np
import pytest

from binpick.cell.description import BinRegion
from binpick.geometry.camera import CameraIntrinsics
from binpick.perception.empty_bin import (
    EmptyBinConfig,
    EmptyReference,
    compare_with_reference,
    bin_mask,
    occupied_patches,
)

INTR = CameraIntrinsics(320, 240, 300.0, 300.0, 159.5, 119.5)
T_DOWN = np.array([[1.0, 0, 0, 0.45], [0, -1, 0, 0.0], [0, 0, -1, 1.01], [0, 0, 0, 1]])  # 1 m above the floor
BIN = BinRegion((0.45, 0.0), (0.30, 0.20), 0.01, 0.15)


def _floor(noise: float = 0.0, seed: int = 0) -> np.ndarray:
    return (np.full((240, 320), 1.0) + np.random.default_rng(seed).normal(0, noise, (240, 320))).astype(np.float32)


def test_the_mask_covers_the_bin_and_its_walls_only():
    m = bin_mask(INTR, T_DOWN, BIN, margin_m=0.0)
    # 0.30 × 0.20 m at 1 m with f = 300 px: about 90 × 60 px around the image centre
    ys, xs = np.nonzero(m)
    assert 85 <= xs.max() - xs.min() <= 95 and 55 <= ys.max() - ys.min() <= 65
    assert abs(xs.mean() - 159.5) < 2 and abs(ys.mean() - 119.5) < 2
    assert bin_mask(INTR, T_DOWN, BIN, margin_m=-0.02).sum() < m.sum() < bin_mask(INTR, T_DOWN, BIN, 0.02).sum()
    # the rim seen from 0.86 m: the same outline spans more pixels than at the floor
    assert bin_mask(INTR, T_DOWN, BIN, 0.0, z_m=BIN.rim_z_m).sum() > m.sum()


def test_an_object_above_the_floor_is_found_and_noise_is_not():
    ref, cfg = _floor(0.0015, 1), EmptyBinConfig()
    reference = EmptyReference("overhead", ref, INTR, T_DOWN)
    assert compare_with_reference(_floor(0.0015, 2), T_DOWN, reference, BIN, cfg)[0] is True
    depth = _floor(0.0015, 3)
    depth[110:125, 150:170] -= 0.02  # a 20 mm tall part, about 5 × 7 cm² seen from 1 m
    empty, why = compare_with_reference(depth, T_DOWN, reference, BIN, cfg)
    assert empty is False and "1 patch" in why
    mask = bin_mask(INTR, T_DOWN, BIN, cfg.rim_margin_m, BIN.rim_z_m)
    areas = occupied_patches(depth, ref, mask, INTR, cfg)
    assert areas[0] == pytest.approx(15 * 20 / 300.0 ** 2 * 0.98 ** 2, rel=0.2)


def test_thin_and_tiny_things_and_holes_do_not_count():
    ref = _floor()
    reference = EmptyReference("overhead", ref, INTR, T_DOWN)
    depth = _floor()
    depth[100:110, 150:160] -= 0.004  # a stain-like sheet, under min_height_m
    depth[120:122, 140:142] -= 0.03  # a 2 × 2 px speck, under min_area_m2
    depth[90:100, 130:200] = 0.0  # no depth there
    assert compare_with_reference(depth, T_DOWN, reference, BIN)[0] is True


def test_a_view_from_elsewhere_is_not_comparable():
    reference = EmptyReference("overhead", _floor(), INTR, T_DOWN)
    moved = T_DOWN.copy()
    moved[0, 3] += 0.05
    empty, why = compare_with_reference(_floor(), moved, reference, BIN)
    assert empty is None and "50 mm away" in why


def test_a_part_resting_on_a_wall_is_seen():
    ref = _floor()
    reference = EmptyReference("overhead", ref, INTR, T_DOWN)
    depth = _floor()
    # the wall top along +x at the rim (0.15 m): just outside the inside's outline in the image
    u0 = int(round(159.5 + 300.0 * 0.155 / 0.86))
    depth[110:125, u0:u0 + 6] -= 0.04
    assert compare_with_reference(depth, T_DOWN, reference, BIN)[0] is False


def test_raised_patches_are_the_things_above_the_empty_floor_largest_first():
    from binpick.perception.empty_bin import raised_patches

    empty = np.full((60, 80), 1.0)
    depth = empty.copy()
    depth[10:20, 10:20] = 0.95  # 5 cm up, 100 px
    depth[40:50, 40:60] = 0.97  # 3 cm up, 200 px
    depth[30:32, 70:72] = 0.90  # a 4-px speck
    depth[5, 5] = 0.0  # a hole
    mask = np.ones_like(empty, bool)
    px_m2 = 1e-5  # fx·fy = 1e5 px²: a pixel at 1 m covers 10 mm²
    patches = raised_patches(depth, empty, mask, 0.02, 1e5, 20 * px_m2)
    assert [int(p.sum()) for p, _a in patches] == [200, 100]
    assert raised_patches(depth, empty, mask, 0.04, 1e5, 20 * px_m2)[0][0].sum() == 100  # the 3 cm patch is too low
    assert len(raised_patches(depth, empty, mask, 0.02, 1e5, 150 * px_m2)) == 1  # 100 px at 0.95 m is too small
    mask[:, :30] = False
    assert len(raised_patches(depth, empty, mask, 0.02, 1e5, 20 * px_m2)) == 1
