"""Jaw grasps across depth segments, on synthetic point sets (base frame, z up, metres)."""

from __future__ import annotations

import numpy as np
import pytest

from binpick.errors import ConfigError
from binpick.perception.jaw_sites import JawSiteConfig, jaw_sites

FLOOR = 0.0


def _box(cx, cy, sx, sy, h, step=0.002, angle=0.0):
    """The top and the floor around a box ``sx`` × ``sy`` (turned by ``angle``), ``h`` tall: (part, scene)."""
    u, v = np.meshgrid(np.arange(-sx / 2, sx / 2 + 1e-9, step), np.arange(-sy / 2, sy / 2 + 1e-9, step))
    c, s = np.cos(angle), np.sin(angle)
    top = np.column_stack([cx + c * u.ravel() - s * v.ravel(), cy + s * u.ravel() + c * v.ravel(),
                           np.full(u.size, h)])
    gx, gy = np.meshgrid(np.arange(-0.15, 0.15, step), np.arange(-0.15, 0.15, step))
    floor = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    return top, floor


def test_a_bar_is_closed_across_its_narrow_side_with_the_jaws_just_wide_enough():
    top, floor = _box(0.0, 0.0, 0.10, 0.03, 0.02, angle=np.radians(30))
    sites = jaw_sites(top, np.vstack([top, floor]), FLOOR, 0.085, 0.022, 0.008)
    assert len(sites) == 1  # along the bar, 100 mm do not fit the 85 mm stroke
    s = sites[0]
    across = np.array([-np.sin(np.radians(30)), np.cos(np.radians(30)), 0.0])
    assert abs(float(s.closing_base @ across)) == pytest.approx(1.0, abs=1e-3)
    assert s.width_m == pytest.approx(0.03, abs=0.003) and s.opening_m == pytest.approx(s.width_m + 0.02)
    assert s.point_base_m[:2] == pytest.approx([0.0, 0.0], abs=0.002) and s.point_base_m[2] == pytest.approx(0.02)
    assert s.tip_z_m == pytest.approx(0.002)  # 25 mm below the top would be under the floor


def test_a_square_part_gives_both_ways_narrowest_first():
    top, floor = _box(0.0, 0.0, 0.05, 0.04, 0.05)
    sites = jaw_sites(top, np.vstack([top, floor]), FLOOR, 0.085, 0.022, 0.008)
    assert len(sites) == 2 and sites[0].opening_m < sites[1].opening_m
    assert sites[0].tip_z_m == pytest.approx(0.025)


def test_a_neighbour_where_a_finger_goes_blocks_that_grasp():
    top, floor = _box(0.0, 0.0, 0.10, 0.03, 0.02)
    wall, _ = _box(0.0, 0.03, 0.12, 0.012, 0.03)  # a taller part along the bar's side, where a finger goes
    assert jaw_sites(top, np.vstack([top, wall, floor]), FLOOR, 0.085, 0.022, 0.008) == []
    low, _ = _box(0.0, 0.03, 0.12, 0.012, 0.0)  # the same at floor height is no obstacle
    assert len(jaw_sites(top, np.vstack([top, low, floor]), FLOOR, 0.085, 0.022, 0.008)) == 1


def test_too_wide_or_too_few_points_give_no_grasp():
    top, floor = _box(0.0, 0.0, 0.12, 0.10, 0.02)
    assert jaw_sites(top, np.vstack([top, floor]), FLOOR, 0.085, 0.022, 0.008) == []
    assert jaw_sites(top[:5], top[:5], FLOOR, 0.085, 0.022, 0.008) == []
    with pytest.raises(ConfigError):
        JawSiteConfig(depth_m=0.0)
